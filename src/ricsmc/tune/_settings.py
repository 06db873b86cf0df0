"""The tuning procedure's settings (:class:`TuneSettings`), absolute targets (:class:`Targets`), their CLI
parsing and the metric columns the cost reads."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._config import ConfigError
from ..metrics import METRIC_KEYS

_IAE = METRIC_KEYS.index("iae")
_HF = METRIC_KEYS.index("hf_rms")
_STOP = METRIC_KEYS.index("stop_time")
_SLIDE = METRIC_KEYS.index("sliding_fraction")
_SS = METRIC_KEYS.index("ss_error")
SETTLE_LIMIT = math.radians(1.0)  # rad
SLIDE_TARGET = 0.9  # the median objective's sliding target
ROBUST_SLIDE_TARGET = 0.98  # the robust objectives' default (issue 14: >= 98 % in band on every vertex)
OBJECTIVES = ("median", "max", "quantile", "cvar")
TUNE_DESIGNS = ("vertices+random",)
MAX_DRAWS = 100_000
MAX_ROW_CHUNK = 32  # rows of a design per worker task
AXES = ("psi", "phi")


@dataclass(frozen=True)
class Targets:
    """Absolute targets of one run (a row): the largest IAE per axis [rad s], the largest hf RMS per input (u1 on
    the psi row, u2 on the phi row) [the profile's input unit], the smallest sliding fraction per axis, no stop
    contact. ``None``: no target on that metric."""

    iae: tuple[float, float] | None = None
    hf_rms: tuple[float, float] | None = None
    sliding_fraction: tuple[float, float] | None = None
    no_stop: bool = False

    def check(self) -> None:
        for name in ("iae", "hf_rms", "sliding_fraction"):
            v = getattr(self, name)
            if v is None:
                continue
            if len(v) != 2 or not all(isinstance(x, int | float) and math.isfinite(x) and x > 0 for x in v):
                raise ConfigError(f"tune: targets.{name} must be two positive limits (psi, phi), got {v!r}")
        if self.sliding_fraction is not None and max(self.sliding_fraction) > 1.0:
            raise ConfigError(f"tune: targets.sliding_fraction must be in (0, 1], got {self.sliding_fraction!r}")

    def penalty(self, iae: np.ndarray, hf: np.ndarray, slide: np.ndarray, stop: np.ndarray) -> np.ndarray:
        """sum of the hinges per row: max(0, value / limit - 1) for IAE and hf, max(0, 1 - value / limit) for the
        sliding fraction, ``stop`` (1 for a row with stop contact) if ``no_stop``; non-finite values count 0
        (a failed run pays w_fail). ``iae``, ``hf``, ``slide``: (n, 2); ``stop``: (n,)."""
        out = np.zeros(np.shape(stop), dtype=np.float64)
        with np.errstate(all="ignore"):
            for lim, v, hinge in ((self.iae, iae, 1), (self.hf_rms, hf, 1), (self.sliding_fraction, slide, -1)):
                if lim is None:
                    continue
                r = v / np.asarray(lim)
                h = np.maximum(0.0, r - 1.0) if hinge > 0 else np.maximum(0.0, 1.0 - r)
                out += np.sum(np.where(np.isfinite(h), h, 0.0), axis=-1)
        if self.no_stop:
            out += np.asarray(stop, dtype=np.float64)
        return out

    def met(self, m: np.ndarray, ok: np.ndarray) -> np.ndarray:
        """(n,) rows of metrics ``m`` (n, 2, K) that finished and meet every target (a law without a sliding band
        has no sliding fraction: that target does not apply to it)."""
        good = np.asarray(ok) > 0.5
        with np.errstate(all="ignore"):
            if self.iae is not None:
                good &= np.all(m[:, :, _IAE] <= np.asarray(self.iae), axis=1)
            if self.hf_rms is not None:
                good &= np.all(m[:, :, _HF] <= np.asarray(self.hf_rms), axis=1)
            if self.sliding_fraction is not None:
                s = m[:, :, _SLIDE]
                good &= np.all(np.isnan(s) | (s >= np.asarray(self.sliding_fraction)), axis=1)
            if self.no_stop:
                good &= m[:, 0, _STOP] == 0.0
        return good

    def describe(self) -> str:
        parts = []
        if self.iae is not None:
            parts.append(f"IAE psi/phi <= {self.iae[0]:g}/{self.iae[1]:g} rad s")
        if self.hf_rms is not None:
            parts.append(f"hf u1/u2 <= {self.hf_rms[0]:g}/{self.hf_rms[1]:g}")
        if self.sliding_fraction is not None:
            parts.append(f"sliding fraction psi/phi >= {self.sliding_fraction[0]:g}/{self.sliding_fraction[1]:g}")
        if self.no_stop:
            parts.append("no stop contact")
        return ", ".join(parts) or "none"


#: issue 14's targets on every vertex (CE 150, MU): >= 98 % in band, no stop, hf u1 <= 0.0023 and u2 <= 0.0004,
#: IAE psi <= 3.0 and phi <= 3.6 rad s
ISSUE14_TARGETS = Targets(iae=(3.0, 3.6), hf_rms=(0.0023, 0.0004), sliding_fraction=(0.98, 0.98), no_stop=True)
TARGET_PRESETS = {"issue14": ISSUE14_TARGETS}


@dataclass(frozen=True)
class TuneSettings:
    """The procedure: scenarios, seeds, cost weights, optimiser budget (stated in every tuning output)."""

    scenarios: tuple[str, ...] = ("paper-sim", "paper-ballast-robust")
    seeds: tuple[int, ...] = tuple(range(8))
    uncertainty: str = "random"  # the plants of the seeds when design is None
    w_hf: float = 1.0
    w_fail: float = 10.0
    w_hf_cap: float = 5.0
    hf_cap: float = 1.0 / 3.0
    w_stop: float = 10.0
    w_slide: float = 10.0
    w_settle: float = 2.0
    reference: str | None = "ric-ismc-retuned"  # controller whose medians normalise the cost (None: the start)
    budget: int = 120  # candidate evaluations after the start
    popsize: int = 10
    sigma0: float = 0.2  # initial step in the unit cube
    seed: int = 1
    # worst-case tuning (module docstring; docs/tuning.md "Worst-case tuning")
    objective: str = "median"  # median (the cost above) | max | quantile | cvar over the per-row costs
    quantile: float = 0.9  # objective quantile: the level q in (0, 1]
    cvar_alpha: float = 0.2  # objective cvar: the worst fraction alpha in (0, 1]
    design: str | None = None  # None: one random plant per seed; "vertices+random": vertices + draws x seeds
    design_parameters: tuple[str, ...] | None = None  # the box's parameters (None: the profile's vertex set)
    tune_fraction: float = 0.5  # fraction of the 2^n vertices in the tuning set (the others are held out)
    tune_draws: int = 8  # random interior draws in the tuning set (design vertices+random)
    split_seed: int = 0  # seed of the vertex split and of the draws (tuning: 2 split_seed, held out: + 1)
    holdout_draws: int = 0  # random interior draws of the held-out set
    holdout_seeds: tuple[int, ...] = (1000,)  # noise seeds of the held-out evaluation (disjoint from seeds)
    slide_target: float | None = None  # None: 0.9 (median objective), 0.98 (robust objectives)
    targets: Targets | None = None  # absolute targets entering as hinges (ISSUE14_TARGETS for issue 14)
    w_target: float = 10.0

    @property
    def robust(self) -> bool:
        """The objective aggregates per-row costs (max, quantile, CVaR), not medians."""
        return self.objective != "median"

    @property
    def evaluates_holdout(self) -> bool:
        """A held-out evaluation follows the search: with a design, or with held-out draws."""
        return self.design is not None or self.holdout_draws > 0

    @property
    def slide_target_value(self) -> float:
        if self.slide_target is not None:
            return float(self.slide_target)
        return ROBUST_SLIDE_TARGET if self.robust else SLIDE_TARGET

    def check(self) -> None:
        if not self.scenarios:
            raise ConfigError("tune: at least one scenario is needed")
        if not self.seeds:
            raise ConfigError("tune: at least one seed is needed")
        for name, v, lo, hi in (("budget", self.budget, 1, 100_000), ("popsize", self.popsize, 2, 1000),
                                ("tune_draws", self.tune_draws, 0, MAX_DRAWS),
                                ("holdout_draws", self.holdout_draws, 0, MAX_DRAWS)):  # fmt: skip
            if not lo <= v <= hi:
                raise ConfigError(f"tune: {name} must be in [{lo}, {hi}], got {v}")
        if not 0.0 < self.sigma0 <= 1.0:
            raise ConfigError(f"tune: sigma0 must be in (0, 1], got {self.sigma0}")
        for name in ("w_hf", "w_hf_cap", "hf_cap", "w_fail", "w_stop", "w_slide", "w_settle", "w_target"):
            if not getattr(self, name) >= 0.0:
                raise ConfigError(f"tune: {name} must be >= 0, got {getattr(self, name)}")
        if self.objective not in OBJECTIVES:
            raise ConfigError(f"tune: objective must be one of {', '.join(OBJECTIVES)}, got {self.objective!r}")
        if not 0.0 < self.quantile <= 1.0:
            raise ConfigError(f"tune: quantile must be in (0, 1], got {self.quantile}")
        if not 0.0 < self.cvar_alpha <= 1.0:
            raise ConfigError(f"tune: cvar_alpha must be in (0, 1], got {self.cvar_alpha}")
        if self.design is not None and self.design not in TUNE_DESIGNS:
            raise ConfigError(f"tune: design must be None or one of {', '.join(TUNE_DESIGNS)}, got {self.design!r}")
        if not 0.0 <= self.tune_fraction <= 1.0:
            raise ConfigError(f"tune: tune_fraction must be in [0, 1], got {self.tune_fraction}")
        if self.design is not None and self.tune_fraction == 0.0 and self.tune_draws == 0:
            raise ConfigError("tune: the tuning set is empty (tune_fraction 0 and tune_draws 0)")
        if self.split_seed < 0:
            raise ConfigError(f"tune: split_seed must be >= 0, got {self.split_seed}")
        if self.slide_target is not None and not 0.0 <= self.slide_target <= 1.0:
            raise ConfigError(f"tune: slide_target must be in [0, 1], got {self.slide_target}")
        if self.targets is not None:
            self.targets.check()
        if self.evaluates_holdout:
            if not self.holdout_seeds or min(self.holdout_seeds) < 0:
                raise ConfigError(f"tune: holdout_seeds must name at least one seed >= 0, got {self.holdout_seeds}")
            both = sorted(set(self.seeds) & set(self.holdout_seeds))
            if both:
                shown = ", ".join(str(s) for s in both[:10]) + (", ..." if len(both) > 10 else "")
                raise ConfigError(f"tune: holdout_seeds must be disjoint from the tuning seeds; both hold {shown}")


def objective_text(s: TuneSettings) -> str:
    """One line naming the objective, e.g. ``max over the rows (plant x noise seed) of the per-row cost``."""
    if s.objective == "median":
        head = "the medians over the tuning rows (the median cost)"
    else:
        agg = {"max": "max", "quantile": f"{s.quantile:g}-quantile",
               "cvar": f"CVaR {s.cvar_alpha:g} (mean of the worst {s.cvar_alpha:.0%})"}[s.objective]  # fmt: skip
        head = f"{agg} over the rows (plant x noise seed) of the per-row cost, summed over scenarios"
    extra = f"slide target {s.slide_target_value:g}"
    if s.targets is not None:
        extra += f", targets ({s.targets.describe()}) with w_target {s.w_target:g}"
    return f"{head}; {extra}"


# ------------------------------------------------------------------------------------------ parsing (CLI)
def parse_objective(raw: str) -> dict[str, Any]:
    """``median``, ``max``, ``quantile:Q`` (Q in (0, 1]) or ``cvar:A`` (A in (0, 1]) as TuneSettings fields."""
    name, _, arg = raw.strip().partition(":")
    name = name.strip().lower()
    if name in ("median", "max") and not arg:
        return {"objective": name}
    if name in ("quantile", "cvar"):
        try:
            v = float(arg) if arg else (0.9 if name == "quantile" else 0.2)
        except ValueError:
            v = math.nan
        if not 0.0 < v <= 1.0:
            raise ConfigError(f"--objective {name}:X needs X in (0, 1], got {raw!r}")
        return {"objective": name, ("quantile" if name == "quantile" else "cvar_alpha"): v}
    raise ConfigError(f"--objective must be median, max, quantile:Q or cvar:A (Q, A in (0, 1]), got {raw!r}")


def parse_targets(raw: str) -> Targets | None:
    """``issue14``, ``none`` or items ``iae=PSI/PHI``, ``hf=U1/U2``, ``slide=PSI/PHI``, ``stop`` joined by commas."""
    text = raw.strip().lower()
    if text == "none":
        return None
    if text in TARGET_PRESETS:
        return TARGET_PRESETS[text]
    kw: dict[str, Any] = {}
    keys = {"iae": "iae", "hf": "hf_rms", "slide": "sliding_fraction"}
    for item in (p.strip() for p in text.split(",") if p.strip()):
        key, sep, val = item.partition("=")
        if key == "stop" and not sep:
            kw["no_stop"] = True
            continue
        if key not in keys or not sep:
            raise ConfigError(f"--targets must be issue14, none or items iae=PSI/PHI, hf=U1/U2, slide=PSI/PHI, stop; "
                              f"got {raw!r}")  # fmt: skip
        try:
            a, b = (float(x) for x in val.split("/"))
        except ValueError:
            raise ConfigError(f"--targets {key}= needs two limits A/B, got {val!r}") from None
        kw[keys[key]] = (a, b)
    if not kw:
        raise ConfigError(f"--targets names no target, got {raw!r}")
    t = Targets(**kw)
    try:
        t.check()
    except ConfigError as exc:
        raise ConfigError(f"--targets: {str(exc).removeprefix('tune: ')}") from None
    return t
