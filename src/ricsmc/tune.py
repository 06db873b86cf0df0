"""``tune``: search a law's gains over seeded draws of the uncertainty box with CMA-ES (``cma``).

Cost of a candidate c, over scenarios s, axes i and the tuning seeds (the same seeds for every candidate, so
candidates are compared on the same plants: common random numbers)::

    J(c) = sum_{s,i} [ med(IAE_si(c)) / IAE0_si  +  w_hf med(hf_si(c)) / hf0_si
                       + w_hf_cap max(0, med(hf_si(c)) / hf0_si - hf_cap) ]
           + w_fail * (runs that did not finish) + w_stop * sum_s (fraction of seeds with stop contact)_s
           + w_slide * sum_{s,i} max(0, 0.9 - med(sliding fraction_si))     (laws with a sliding band)
           + w_settle * sum_{s,i} mean(ss_error_si > 1 deg)                  (segments not settled within 1 deg)

where med is the median over seeds and IAE0, hf0 the medians of a *reference* configuration on the same seeds
(default the ``ric-ismc-retuned`` preset, so that every law is tuned against the same yardstick; with
``reference=None`` the starting configuration), IAE the integral of |e| [rad s] and hf the RMS of the inputs
above 5 Hz [MU] (:mod:`ricsmc.metrics`). The hf_cap hinge (default 1/3) encodes the target "high-frequency
input at most a third of the reference's". This is ``objective = "median"`` (the default).

Worst-case tuning (``objective = "max" | "quantile" | "cvar"``): the cost is computed per *row* r of the tuning
set (one plant, a vertex or a draw, with one noise seed), normalised by the reference on the same row::

    c_r = sum_i [ IAE_ri / IAE0_ri + w_hf hf_ri / hf0_ri + w_hf_cap max(0, hf_ri / hf0_ri - hf_cap) ]
          + w_stop [stop contact in r] + w_slide sum_i max(0, slide_target - slide_ri)
          + w_settle sum_i [ss_error_ri > 1 deg] + w_target * (target hinges of r)
    c_r = w_fail + max(c_r, max of c over the finished rows)        (r did not finish; inf if no row finished)
    J(c) = sum_s A({c_r : r in the tuning rows of s})

with A the maximum, the empirical q-quantile (the smallest c_r with at least a fraction q of the rows at or
below it) or CVaR_alpha (the mean of the worst fraction alpha of the rows, the boundary row weighted
fractionally). ``design = "vertices+random"`` makes the tuning set a seeded subset of the box's vertices plus
``tune_draws`` interior draws, each run with every tuning seed; the other vertices, ``holdout_draws`` other
draws and the ``holdout_seeds`` (disjoint from the tuning seeds) form the held-out set on which the start and
the best candidate are judged after the search (:func:`case_sets`, docs/tuning.md "Worst-case tuning").

The search runs in the unit cube, each tunable gain mapped to its declared bounds (log scale where declared:
:class:`ricsmc.laws.Tunable`), by CMA-ES with the given population and budget of candidate evaluations,
seeded. The best candidate ever evaluated (the start included) is returned, so the result is never worse than
the start on the tuning seeds. Every law gets the same procedure: the same scenarios, seeds, cost and budget
(``ricsmc tune`` records them in its output).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ._config import ConfigError, to_dict
from .laws import get_law
from .laws._spec import Tunable
from .metrics import METRIC_KEYS
from .scenario import Scenario, UncertaintyConfig, load_scenario, scenario_from_dict

__all__ = ["TuneSettings", "TuneResult", "Targets", "ISSUE14_TARGETS", "tune", "candidate_config", "decode",
           "aggregate", "row_costs", "split_vertices", "case_sets", "parse_objective", "parse_targets",
           "holdout_markdown", "write_outputs"]  # fmt: skip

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


@dataclass
class TuneResult:
    """Best configuration, its cost and the history of every evaluation."""

    controller: str
    kind: str
    settings: TuneSettings
    start: dict[str, Any]
    best: dict[str, Any]
    cost_start: float
    cost_best: float
    history: list[dict[str, Any]] = field(default_factory=list)  # one row per candidate
    wall_time: float = 0.0
    holdout: dict[str, Any] | None = None  # the held-out evaluation of start and best (settings.evaluates_holdout)

    def to_json(self) -> str:
        d = {"controller": self.controller, "kind": self.kind, "settings": dataclasses.asdict(self.settings),
             "start": self.start, "best": self.best, "cost_start": self.cost_start, "cost_best": self.cost_best,
             "wall_time": self.wall_time, "history": self.history}  # fmt: skip
        if self.holdout is not None:
            d["holdout"] = self.holdout
        return json.dumps(d, indent=1)

    def preset_toml(self, name: str) -> str:
        """A ``[name]`` table for controllers.toml with the tuned values and their provenance."""
        s = self.settings
        what = f"{s.uncertainty} uncertainty" if s.design is None else f"design {s.design}"
        lines = [
            f"# {name}: `ricsmc tune {self.controller}` over {', '.join(s.scenarios)} ({what},",
            f"# seeds {s.seeds[0]}..{s.seeds[-1]}), CMA-ES popsize {s.popsize}, budget {s.budget}, seed {s.seed};",
            f"# cost {self.cost_start:.4g} -> {self.cost_best:.4g} against {s.reference or 'the start'}",
            f"# (w_hf {s.w_hf:g}, w_hf_cap {s.w_hf_cap:g} above {s.hf_cap:.3g}, w_fail {s.w_fail:g},",
            f"# w_stop {s.w_stop:g} per seed fraction, w_slide {s.w_slide:g}, w_settle {s.w_settle:g}).",
        ]
        if s.robust or s.design is not None or s.targets is not None or s.slide_target is not None:
            lines.append(f"# objective: {objective_text(s)}.")
        if self.holdout is not None:
            lines.append(f"# tuning set: {self.holdout['tuning']['text']}.")
            lines.append(f"# held out: {self.holdout['held_out']['text']}.")
            for r in self.holdout["results"]:
                if r["config"] == "best" or not any(
                    q["config"] == "best" and q["scenario"] == r["scenario"] for q in self.holdout["results"]
                ):
                    lines.append(f"#   {r['scenario']}, {r['set']}: {_result_text(r)}.")
        lines.append(f"[{name}]")
        for k, v in self.best.items():
            lines.append(f"{k} = {json.dumps(v)}")
        return "\n".join(lines) + "\n"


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


# ---------------------------------------------------------------------------------------------- aggregators
def aggregate(costs: Sequence[float] | np.ndarray, objective: str, quantile: float = 0.9,
              cvar_alpha: float = 0.2) -> float:  # fmt: skip
    """The robust objective over per-row costs: ``max``; ``quantile``: the empirical q-quantile (the smallest
    cost with at least a fraction q of the rows at or below it, an order statistic: no interpolation, q = 1 is
    the max); ``cvar``: the mean of the worst fraction alpha of the rows (alpha n rows, the boundary row
    weighted by the fractional part; alpha n < 1 gives the max, alpha = 1 the mean); ``median`` the median."""
    c = np.asarray(costs, dtype=np.float64).ravel()
    if c.size == 0:
        raise ConfigError("tune: an objective over no rows")
    if np.any(np.isnan(c)):
        return math.inf
    if objective == "max":
        return float(np.max(c))
    if objective == "median":
        return float(np.median(c))
    if objective == "quantile":
        if not 0.0 < quantile <= 1.0:
            raise ConfigError(f"tune: quantile must be in (0, 1], got {quantile}")
        return float(np.quantile(c, quantile, method="inverted_cdf"))
    if objective == "cvar":
        if not 0.0 < cvar_alpha <= 1.0:
            raise ConfigError(f"tune: cvar_alpha must be in (0, 1], got {cvar_alpha}")
        k = cvar_alpha * c.size
        if abs(k - round(k)) < 1e-9:
            k = float(round(k))
        worst = np.sort(c)[::-1]
        w = np.clip(k - np.arange(c.size), 0.0, 1.0)
        used = w > 0.0
        return float(np.sum(w[used] * worst[used]) / k)
    raise ConfigError(f"tune: objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")


def row_costs(m: np.ndarray, ok: np.ndarray, iae0: np.ndarray, hf0: np.ndarray, st: TuneSettings) -> np.ndarray:
    """(n,) per-row costs c_r (module docstring) of metrics ``m`` (n, 2, K) with finished flags ``ok`` (n,),
    normalised by ``iae0``, ``hf0`` (n, 2): the reference on the same rows.

    A row that did not finish (or has no finite IAE and hf) costs w_fail more than the larger of its own finite
    terms and the costliest finished row, so a failure is never cheaper than any finished run; with no finished
    row at all every row costs inf (as the median cost of a candidate whose medians are not finite)."""
    with np.errstate(all="ignore"):
        iae, hf = m[:, :, _IAE], m[:, :, _HF]
        failed = (np.asarray(ok) < 0.5) | ~np.all(np.isfinite(iae) & np.isfinite(hf), axis=1)
        ri, rh = iae / iae0, hf / hf0
        terms = ri + st.w_hf * rh + st.w_hf_cap * np.maximum(0.0, rh - st.hf_cap)
        c = np.sum(np.where(np.isfinite(terms), terms, 0.0), axis=1)
        stop = (m[:, 0, _STOP] > 0.0).astype(np.float64)
        short = np.maximum(0.0, st.slide_target_value - m[:, :, _SLIDE])
        c += st.w_stop * stop + st.w_slide * np.sum(np.where(np.isfinite(short), short, 0.0), axis=1)
        c += st.w_settle * np.sum(~(m[:, :, _SS] <= SETTLE_LIMIT), axis=1)
        if st.targets is not None:
            c += st.w_target * st.targets.penalty(iae, hf, m[:, :, _SLIDE], stop)
    if np.any(failed):
        worst_finished = float(np.max(c[~failed])) if np.any(~failed) else math.inf
        c = np.where(failed, st.w_fail + np.maximum(c, worst_finished), c)
    return c


def _row_normalisers(rows: np.ndarray, ref_name: str, what: str) -> tuple[np.ndarray, np.ndarray]:
    """(n, 2) IAE and hf of the reference per row; a row where the reference has no finite, positive value takes
    the reference's median over the rows that have one."""
    k = len(METRIC_KEYS)
    m = rows[:, : 2 * k].reshape(-1, 2, k)
    out = []
    for idx, name in ((_IAE, "IAE"), (_HF, "hf")):
        v = m[:, :, idx].copy()
        for i, axis in enumerate(AXES):
            good = np.isfinite(v[:, i]) & (v[:, i] > 0)
            if not np.any(good):
                raise ConfigError(f"tune: the reference configuration {ref_name!r} has no finite, positive {name} of "
                                  f"{axis} on any row of {what} (did every run fail?)")  # fmt: skip
            v[~good, i] = np.median(v[good, i])
        out.append(v)
    return out[0], out[1]


# ----------------------------------------------------------------------------------- tuning and held-out sets
def split_vertices(n_vertices: int, fraction: float, seed: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """(tuning, held-out) vertex indices, each sorted: the first round(fraction n) of a permutation seeded by
    ``seed`` tune, the rest are held out."""
    perm = np.random.default_rng([int(seed), 0x5B17]).permutation(n_vertices)
    n_tune = min(n_vertices, max(0, math.floor(fraction * n_vertices + 0.5)))
    return tuple(sorted(int(v) for v in perm[:n_tune])), tuple(sorted(int(v) for v in perm[n_tune:]))


@dataclass(frozen=True)
class CaseSets:
    """The plants of the tuning and held-out sets of one scenario (deltas over ``params``, true = nominal (1 + d))."""

    params: tuple[str, ...]
    level: float
    signs: np.ndarray  # (2^n, n) of +-1: row v = vertex v (designs.vertex_signs)
    vertices: np.ndarray  # (2^n, n): the deltas of every vertex, level * signs
    tune_vertices: tuple[int, ...]
    held_vertices: tuple[int, ...]
    tune_draws: np.ndarray  # (tune_draws, n), drawn with seed 2 split_seed (design vertices+random; else none)
    holdout_draws: np.ndarray  # (holdout_draws, n), drawn with seed 2 split_seed + 1

    def vertex_label(self, v: int) -> str:
        from .sim.designs import vertex_label

        return f"v{v} {vertex_label(self.signs[v], self.params)}"

    def tuning_plants(self) -> tuple[np.ndarray, tuple[str, ...]]:
        labels = tuple(self.vertex_label(v) for v in self.tune_vertices) + tuple(
            f"tuning draw {j}" for j in range(len(self.tune_draws)))  # fmt: skip
        deltas = np.concatenate([self.vertices[list(self.tune_vertices)], self.tune_draws])
        return deltas.reshape(-1, len(self.params)), labels

    def check_plants(self) -> tuple[np.ndarray, tuple[str, ...], np.ndarray]:
        """Every vertex, then the held-out draws; and the mask of the held-out plants among them."""
        n_v = len(self.vertices)
        labels = tuple(self.vertex_label(v) for v in range(n_v)) + tuple(
            f"held-out draw {j}" for j in range(len(self.holdout_draws)))  # fmt: skip
        held = np.zeros(len(labels), dtype=bool)
        held[list(self.held_vertices)] = True
        held[n_v:] = True
        return np.concatenate([self.vertices, self.holdout_draws]).reshape(-1, len(self.params)), labels, held


def case_sets(st: TuneSettings, sc: Scenario) -> CaseSets:
    """The tuning and held-out plants of scenario ``sc``: its box over ``st.design_parameters`` (default the
    profile's vertex parameters) at the scenario's level; the vertices split by :func:`split_vertices` (with no
    design every vertex is held out: the tuner saw random draws only)."""
    from .sim.designs import design_deltas, design_parameters, vertex_signs

    params = design_parameters(sc, "vertices", st.design_parameters)
    level = sc.uncertainty.level
    signs = vertex_signs(len(params))
    verts = design_deltas("vertices", params, level)
    fraction = st.tune_fraction if st.design is not None else 0.0
    tune_v, held_v = split_vertices(len(verts), fraction, st.split_seed)
    n_td = st.tune_draws if st.design is not None else 0
    empty = np.zeros((0, len(params)))
    td = design_deltas("random", params, level, n_td, 2 * st.split_seed) if n_td else empty
    hd = design_deltas("random", params, level, st.holdout_draws, 2 * st.split_seed + 1) if st.holdout_draws else empty
    if not tune_v and not len(td) and st.design is not None:
        raise ConfigError("tune: the tuning set is empty (tune_fraction rounds to no vertex and tune_draws is 0)")
    if not held_v and not len(hd):
        raise ConfigError(f"tune: the held-out set is empty (tune_fraction {st.tune_fraction:g} leaves no vertex of "
                          f"{len(verts)} out and holdout_draws is 0)")  # fmt: skip
    return CaseSets(params, level, signs, verts, tune_v, held_v, td, hd)


class Rows(NamedTuple):
    """The runs of one scenario: per run its uncertainty (None: the scenario's, drawn by seed), seed and label."""

    draws: tuple[UncertaintyConfig, ...] | None
    seeds: tuple[int, ...]
    labels: tuple[str, ...]
    params: tuple[str, ...] | None


def _design_rows(sc: Scenario, deltas: np.ndarray, labels: Sequence[str], params: tuple[str, ...],
                 seeds: Sequence[int]) -> Rows:  # fmt: skip
    """Every plant once per seed, plants outer (as simulate_many's designs)."""
    from .sim.designs import design_uncertainties

    unc = design_uncertainties(sc, deltas, params)
    draws = tuple(u for u in unc for _ in seeds)
    rseeds = tuple(int(s) for _ in unc for s in seeds)
    rlabels = tuple(f"{lab} / seed {s}" for lab in labels for s in seeds)
    return Rows(draws, rseeds, rlabels, params)


def _seeded_text(seeds: Sequence[int]) -> str:
    s = list(seeds)
    if len(s) > 2 and s == list(range(s[0], s[0] + len(s))):
        return f"{s[0]}..{s[-1]}"
    return ", ".join(str(v) for v in s)


def _count(n: int, word: str) -> str:
    plural = {"vertex": "vertices"}.get(word, word + "s")
    return f"{n} {word if n == 1 else plural}"


def _f(x: float) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def _summary(m: np.ndarray, ok: np.ndarray, labels: Sequence[str], targets: Targets | None) -> dict[str, Any]:
    """Worst and median per metric and axis over rows ``m`` (n, 2, K), with the worst row's label."""
    out: dict[str, Any] = {"rows": int(len(m)), "failed": int(np.sum(np.asarray(ok) < 0.5)),
                           "stop_rows": int(np.sum(m[:, 0, _STOP] > 0.0)),
                           "meet_targets": None if targets is None else int(np.sum(targets.met(m, ok))),
                           "metrics": {}}  # fmt: skip
    for key, idx, worst_is_max in (("iae", _IAE, True), ("hf_rms", _HF, True), ("sliding_fraction", _SLIDE, False)):
        per: dict[str, Any] = {}
        for i, axis in enumerate(AXES):
            v = m[:, i, idx]
            fin = np.flatnonzero(np.isfinite(v))
            if not len(fin):
                per[axis] = {"worst": None, "median": None, "worst_row": None}
                continue
            j = int(fin[np.argmax(v[fin])] if worst_is_max else fin[np.argmin(v[fin])])
            per[axis] = {"worst": _f(v[j]), "median": _f(float(np.median(v[fin]))), "worst_row": labels[j]}
        out["metrics"][key] = per
    st_ = m[:, 0, _STOP]
    fin = np.flatnonzero(np.isfinite(st_))
    if len(fin):
        j = int(fin[np.argmax(st_[fin])])
        out["metrics"]["stop_time"] = {"worst": _f(st_[j]), "median": _f(float(np.median(st_[fin]))),
                                       "worst_row": labels[j]}  # fmt: skip
    else:
        out["metrics"]["stop_time"] = {"worst": None, "median": None, "worst_row": None}
    return out


def _g(x: float | None, fmt: str = ".4g") -> str:
    return "-" if x is None else format(x, fmt)


def _result_text(r: dict[str, Any]) -> str:
    mm = r["metrics"]
    text = (f"worst IAE psi/phi {_g(mm['iae']['psi']['worst'], '.3g')}/{_g(mm['iae']['phi']['worst'], '.3g')} rad s, "
            f"worst hf u1/u2 {_g(mm['hf_rms']['psi']['worst'], '.3g')}/{_g(mm['hf_rms']['phi']['worst'], '.3g')}, "
            f"stop contact on {r['stop_rows']} and failed {r['failed']} of {r['rows']} rows")  # fmt: skip
    if r["meet_targets"] is not None:
        text += f", targets met on {r['meet_targets']} of {r['rows']}"
    return text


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


# --------------------------------------------------------------------------------------------- the search
def decode(z: np.ndarray, tunables: Sequence[Tunable]) -> list[float]:
    """Gains from unit-cube coordinates ``z`` (clipped to [0, 1]): lo + z (hi - lo), or geometric on a log scale."""
    out = []
    for zi, t in zip(np.clip(z, 0.0, 1.0), tunables, strict=True):
        out.append(
            math.exp(math.log(t.lo) + zi * (math.log(t.hi) - math.log(t.lo))) if t.log else t.lo + zi * (t.hi - t.lo)
        )
    return out


def encode(values: Sequence[float], tunables: Sequence[Tunable]) -> np.ndarray:
    """Unit-cube coordinates of gains (the inverse of :func:`decode`, clipped to the bounds)."""
    z = []
    for v, t in zip(values, tunables, strict=True):
        v = min(max(float(v), t.lo), t.hi)
        z.append(
            (math.log(v) - math.log(t.lo)) / (math.log(t.hi) - math.log(t.lo)) if t.log else (v - t.lo) / (t.hi - t.lo)
        )
    return np.asarray(z)


def candidate_config(base: dict[str, Any], tunables: Sequence[Tunable], values: Sequence[float]) -> dict[str, Any]:
    """``base`` (a config dict) with the tunable elements set to ``values`` (rounded to 4 significant digits)."""
    cfg = json.loads(json.dumps(base))
    for t, v in zip(tunables, values, strict=True):
        v = float(f"{v:.4g}")
        if t.index is None:
            cfg[t.key] = v
        else:
            cfg[t.key][t.index] = v
    return cfg


def _current(cfg: dict[str, Any], tunables: Sequence[Tunable]) -> list[float]:
    return [float(cfg[t.key] if t.index is None else cfg[t.key][t.index]) for t in tunables]


def _scenario_with(sc: Scenario, name: str, cfg: dict[str, Any], uncertainty: str) -> Scenario:
    data = sc.to_dict()
    data["controllers"] = {**data["controllers"], name: cfg}
    if uncertainty in ("random", "worst", "none"):
        data["uncertainty"] = {**data["uncertainty"], "mode": uncertainty}
    return scenario_from_dict(data)


def _evaluate_task(sc: Scenario, name: str, seeds: tuple[int, ...],
                   draws: tuple[UncertaintyConfig, ...] | None = None,
                   params: tuple[str, ...] | None = None) -> np.ndarray:  # fmt: skip
    """(len(seeds), 2 * len(METRIC_KEYS) + 1): the metrics and the ok flag of each run of one scenario and
    candidate; run j has seed ``seeds[j]`` and, if given, the uncertainty ``draws[j]`` (a design row)."""
    from .sim._ensemble_workers import Spec, run_chunk

    spec = Spec(sc, name, sc.n_periods, tuple(sc.uncertainty.parameters) if params is None else params, None, None,
                draws)  # fmt: skip
    recs = run_chunk(spec, tuple(enumerate(seeds)))
    m = np.stack([r.metrics for r in recs])
    ok = np.array([1.0 if r.status in ("ok", "degraded") else 0.0 for r in recs])  # finished runs
    return np.concatenate([m.reshape(len(seeds), -1), ok[:, None]], axis=1)


def tune(controller: str, settings: TuneSettings | None = None, *, scenario_overrides: dict[str, Any] | None = None,
         workers: int | None = None, progress: Callable[[str], None] | None = None) -> TuneResult:  # fmt: skip
    """Tune the gains of the scenarios' controller ``controller`` (see the module docstring).

    ``workers`` local processes (default: the cores; 1 runs in this process); ``progress`` receives one line
    per generation. With ``settings.evaluates_holdout`` the start and the best candidate are then run on the
    held-out set and on every vertex (``TuneResult.holdout``).
    """
    import cma

    from .sim._ensemble_workers import _context, local_cores

    st = settings or TuneSettings()
    st.check()
    scs = [load_scenario(s, scenario_overrides) for s in st.scenarios]
    profiles = sorted({sc.plant.profile for sc in scs})
    if len(profiles) > 1:
        which = ", ".join(f"{n}: {sc.plant.profile}" for n, sc in zip(st.scenarios, scs, strict=True))
        raise ConfigError(f"scenarios: one gain set cannot be tuned over plant profiles {', '.join(profiles)} "
                          f"together ({which})")  # fmt: skip
    base_cfg = scs[0].controller_config(controller)
    law = get_law(base_cfg.kind, f"controllers.{controller}.kind")
    if not law.tunable:
        raise ConfigError(f"law {law.kind!r} declares no tunable gains")
    tunables = law.tunable
    start = to_dict(base_cfg)
    notify = progress or (lambda _m: None)
    n_workers = local_cores() if workers is None else int(workers)
    if n_workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    seeds = tuple(int(s) for s in st.seeds)
    sets = [case_sets(st, sc) for sc in scs] if st.evaluates_holdout else None
    if st.design is None:
        tune_rows = [Rows(None, seeds, tuple(f"seed {s}" for s in seeds), None) for _ in scs]
    else:
        assert sets is not None
        tune_rows = [_design_rows(sc, *cs.tuning_plants(), cs.params, seeds) for sc, cs in zip(scs, sets, strict=True)]
    if st.reference is None:
        ref_name, ref_cfg = controller, start
    else:
        ref_name, ref_cfg = st.reference, to_dict(scs[0].controller_config(st.reference))
    pool = ProcessPoolExecutor(n_workers, mp_context=_context()) if n_workers > 1 else None
    t0 = time.perf_counter()

    def metrics_of(cfgs: list[dict[str, Any]], rowsets: list[Rows]) -> list[list[np.ndarray]]:
        """Per candidate, per scenario: (rows, 2 * K + 1) arrays (metrics and the ok flag)."""
        tasks = []
        for ci, cfg in enumerate(cfgs):
            for si, sc in enumerate(scs):
                cand = _scenario_with(sc, "tune-candidate", cfg, st.uncertainty)
                r = rowsets[si]
                chunk = max(1, math.ceil(len(r.seeds) / max(1, n_workers)))
                if r.draws is not None:
                    chunk = min(chunk, MAX_ROW_CHUNK)
                for a in range(0, len(r.seeds), chunk):
                    part = None if r.draws is None else r.draws[a : a + chunk]
                    tasks.append((ci, si, cand, r.seeds[a : a + chunk], part, r.params))
        if pool is None:
            outs = [_evaluate_task(c, "tune-candidate", p, d, pp) for _, _, c, p, d, pp in tasks]
        else:
            futs = [pool.submit(_evaluate_task, c, "tune-candidate", p, d, pp) for _, _, c, p, d, pp in tasks]
            outs = [f.result() for f in futs]
        res: list[list[list[np.ndarray]]] = [[[] for _ in scs] for _ in cfgs]
        for (ci, si, *_), o in zip(tasks, outs, strict=True):
            res[ci][si].append(o)
        return [[np.concatenate(parts) for parts in per] for per in res]

    k = len(METRIC_KEYS)
    slide_target = st.slide_target_value

    def medians(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float, float, float]:
        m = rows[:, : 2 * k].reshape(-1, 2, k)
        with np.errstate(all="ignore"):
            iae = np.nanmedian(m[:, :, _IAE], axis=0)
            hf = np.nanmedian(m[:, :, _HF], axis=0)
            stop = float(np.mean(m[:, 0, _STOP] > 0.0))  # fraction of seeds with stop contact
            slide = m[:, :, _SLIDE]
            slide_short = float(np.sum(np.maximum(0.0, slide_target - np.nanmedian(slide, axis=0)))) if np.any(
                np.isfinite(slide)) else 0.0  # fmt: skip
            unsettled = float(np.sum(np.mean(~(m[:, :, _SS] <= SETTLE_LIMIT), axis=0)))
        fail = float(np.sum(rows[:, -1] < 0.5))
        return iae, hf, fail, stop, slide_short, unsettled

    def target_hinge(rows: np.ndarray) -> float:
        """The target hinges on the medians (median objective; the stop term: the fraction of rows with contact)."""
        assert st.targets is not None
        m = rows[:, : 2 * k].reshape(-1, 2, k)
        with np.errstate(all="ignore"):
            med = [np.nanmedian(m[:, :, idx], axis=0)[None, :] if np.any(np.isfinite(m[:, :, idx])) else
                   np.full((1, 2), np.nan) for idx in (_IAE, _HF, _SLIDE)]  # fmt: skip
        stop = np.array([np.mean(m[:, 0, _STOP] > 0.0)])
        return float(st.targets.penalty(med[0], med[1], med[2], stop)[0])

    try:
        ref_rows = metrics_of([ref_cfg], tune_rows)[0]
        if st.robust:
            norms = [_row_normalisers(r, ref_name, name) for r, name in zip(ref_rows, st.scenarios, strict=True)]
        else:
            ref = [medians(r) for r in ref_rows]
            for (iae0, hf0, *_), name in zip(ref, st.scenarios, strict=True):
                if not (np.all(np.isfinite(iae0)) and np.all(iae0 > 0) and np.all(np.isfinite(hf0))
                        and np.all(hf0 > 0)):  # fmt: skip
                    raise ConfigError(f"tune: the reference configuration {ref_name!r} has no finite, positive IAE "
                                      f"and hf metrics on {name} (did every run fail?)")  # fmt: skip
        start_rows = metrics_of([start], tune_rows)[0]

        def cost(per_scenario: list[np.ndarray]) -> float:
            j = 0.0
            if st.robust:
                for rows, (iae0, hf0) in zip(per_scenario, norms, strict=True):
                    c = row_costs(rows[:, : 2 * k].reshape(-1, 2, k), rows[:, -1], iae0, hf0, st)
                    j += aggregate(c, st.objective, st.quantile, st.cvar_alpha)
                return j
            for rows, (iae0, hf0, *_) in zip(per_scenario, ref, strict=True):
                iae, hf, fail, stop, slide_short, unsettled = medians(rows)
                if not (np.all(np.isfinite(iae)) and np.all(np.isfinite(hf))):
                    return math.inf
                j += float(np.sum(iae / iae0) + st.w_hf * np.sum(hf / hf0))
                j += st.w_hf_cap * float(np.sum(np.maximum(0.0, hf / hf0 - st.hf_cap)))
                j += st.w_fail * fail + st.w_stop * stop
                j += st.w_slide * slide_short + st.w_settle * unsettled
                if st.targets is not None:
                    j += st.w_target * target_hinge(rows)
            return j

        cost_start = cost(start_rows)
        history = [{"generation": 0, "cost": cost_start, "config": start}]
        best, cost_best = start, cost_start
        x0 = encode(_current(start, tunables), tunables)
        es = cma.CMAEvolutionStrategy(x0.tolist(), st.sigma0, {"popsize": st.popsize, "bounds": [0.0, 1.0],
                                      "seed": st.seed, "verbose": -9, "maxfevals": st.budget})  # fmt: skip
        gen = 0
        while not es.stop() and len(history) - 1 < st.budget:
            gen += 1
            zs = es.ask()
            zs = zs[: st.budget - (len(history) - 1)]
            cfgs = [candidate_config(start, tunables, decode(np.asarray(z), tunables)) for z in zs]
            costs = [cost(r) for r in metrics_of(cfgs, tune_rows)]
            for cfg, c in zip(cfgs, costs, strict=True):
                history.append({"generation": gen, "cost": c, "config": cfg})
                if c < cost_best:
                    best, cost_best = cfg, c
            if len(zs) == st.popsize:
                es.tell(zs, [c if math.isfinite(c) else 1e9 for c in costs])
            notify(f"generation {gen}: best {min(costs):.4g}, overall {cost_best:.4g} ({len(history) - 1} of "
                   f"{st.budget} evaluations)")  # fmt: skip
        holdout = None
        if sets is not None:
            holdout = _holdout(st, scs, sets, tune_rows, start, best, metrics_of, notify)
    finally:
        if pool is not None:
            pool.shutdown()
    return TuneResult(controller, law.kind, st, start, best, cost_start, cost_best, history,
                      time.perf_counter() - t0, holdout)  # fmt: skip


def _holdout(st: TuneSettings, scs: list[Scenario], sets: list[CaseSets], tune_rows: list[Rows],
             start: dict[str, Any], best: dict[str, Any],
             metrics_of: Callable[[list[dict[str, Any]], list[Rows]], list[list[np.ndarray]]],
             notify: Callable[[str], None]) -> dict[str, Any]:  # fmt: skip
    """Run start and best on every vertex and the held-out draws with the held-out seeds; summarise the held-out
    rows (held-out vertices and draws) and the all-vertex rows per scenario and configuration."""
    hseeds = tuple(int(s) for s in st.holdout_seeds)
    check_rows, held_masks, vert_masks = [], [], []
    for sc, cs in zip(scs, sets, strict=True):
        deltas, labels, held = cs.check_plants()
        check_rows.append(_design_rows(sc, deltas, labels, cs.params, hseeds))
        held_masks.append(np.repeat(held, len(hseeds)))
        vert_masks.append(np.repeat(np.arange(len(labels)) < len(cs.vertices), len(hseeds)))
    cfgs = [start] if best == start else [start, best]
    n_runs = len(cfgs) * sum(len(r.seeds) for r in check_rows)
    notify(f"held-out evaluation: {n_runs} runs ({len(cfgs)} configuration(s); every vertex and "
           f"{st.holdout_draws} held-out draws on seeds {_seeded_text(hseeds)})")  # fmt: skip
    outs = metrics_of(cfgs, check_rows)
    k = len(METRIC_KEYS)
    results = []
    names = ("start", "best") if len(cfgs) == 2 else ("start",)
    for cname, per in zip(names, outs, strict=True):
        for name, rows, r, held, vert in zip(st.scenarios, per, check_rows, held_masks, vert_masks, strict=True):
            m, ok = rows[:, : 2 * k].reshape(-1, 2, k), rows[:, -1]
            for set_name, mask in (("held-out", held), ("all vertices", vert)):
                idx = np.flatnonzero(mask)
                summ = _summary(m[idx], ok[idx], [r.labels[i] for i in idx], st.targets)
                results.append({"scenario": name, "set": set_name, "config": cname, **summ})
    cs0 = sets[0]
    n_v = len(cs0.vertices)
    if st.design is None:
        tune_text = (f"one random draw ({st.uncertainty} mode) per tuning seed {_seeded_text(st.seeds)}, no vertex "
                     f"({len(st.seeds)} rows per scenario)")  # fmt: skip
    else:
        tune_text = (f"{len(cs0.tune_vertices)} of {n_v} vertices of ({', '.join(cs0.params)}) at +-{cs0.level:g} "
                     f"(split seed {st.split_seed}) + {_count(len(cs0.tune_draws), 'random draw')} (draw seed "
                     f"{2 * st.split_seed}), x seeds {_seeded_text(st.seeds)} ({len(tune_rows[0].seeds)} rows per "
                     f"scenario)")  # fmt: skip
    held_text = (f"{_count(len(cs0.held_vertices), 'vertex')} + {_count(len(cs0.holdout_draws), 'random draw')} "
                 f"(draw seed "
                 f"{2 * st.split_seed + 1}), x seeds {_seeded_text(hseeds)}; 'all vertices': the {n_v} vertices on "
                 f"the same seeds")  # fmt: skip
    return {
        "parameters": list(cs0.params),
        "level": {name: cs.level for name, cs in zip(st.scenarios, sets, strict=True)},
        "input_unit": scs[0].profile.input_unit,
        "tuning": {
            "vertices": list(cs0.tune_vertices),
            "draws": len(cs0.tune_draws),
            "seeds": list(st.seeds),
            "draw_seed": 2 * st.split_seed,
            "text": tune_text,
        },
        "held_out": {
            "vertices": list(cs0.held_vertices),
            "draws": len(cs0.holdout_draws),
            "seeds": list(hseeds),
            "draw_seed": 2 * st.split_seed + 1,
            "text": held_text,
        },
        "targets": None if st.targets is None else st.targets.describe(),
        "results": results,
    }


def holdout_markdown(res: TuneResult) -> str:
    """The held-out evaluation as a Markdown table (``holdout.md``)."""
    h = res.holdout
    if h is None:
        return ""
    s = res.settings
    u = h["input_unit"]
    lines = [
        f"# Held-out evaluation: `ricsmc tune {res.controller}`",
        "",
        f"- objective: {objective_text(s)}",
        f"- tuning set: {h['tuning']['text']}",
        f"- held-out set: {h['held_out']['text']}",
        f"- targets: {h['targets'] or 'none stated'}",
        f"- cost on the tuning set: {res.cost_start:.4g} (start) -> {res.cost_best:.4g} (best)",
        "",
        "Worst: the largest IAE, hf and stop time, the smallest sliding fraction over the set's rows "
        "(plant x noise seed); median over the finite rows.",
        "",
        f"| scenario | set | config | rows | failed | stop rows | worst IAE psi / phi [rad s] | median IAE psi / phi "
        f"| worst hf u1 / u2 [{u}] | median hf u1 / u2 | worst sliding fraction psi / phi | worst stop time [s] "
        f"| meeting targets |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in h["results"]:
        mm = r["metrics"]

        def pair(key: str, which: str, fmt: str = ".3g", mm: dict[str, Any] = mm) -> str:
            return f"{_g(mm[key]['psi'][which], fmt)} / {_g(mm[key]['phi'][which], fmt)}"

        meet = "-" if r["meet_targets"] is None else f"{r['meet_targets']} of {r['rows']}"
        lines.append(f"| {r['scenario']} | {r['set']} | {r['config']} | {r['rows']} | {r['failed']} | "
                     f"{r['stop_rows']} | {pair('iae', 'worst')} | {pair('iae', 'median')} | "
                     f"{pair('hf_rms', 'worst')} | {pair('hf_rms', 'median')} | {pair('sliding_fraction', 'worst')} | "
                     f"{_g(mm['stop_time']['worst'], '.3g')} | {meet} |")  # fmt: skip
    lines += ["", "Worst rows (the configuration tuned last, per scenario and set):", ""]
    last = "best" if any(r["config"] == "best" for r in h["results"]) else "start"
    for r in h["results"]:
        if r["config"] != last:
            continue
        mm = r["metrics"]
        items = [f"IAE {a}: {mm['iae'][a]['worst_row'] or '-'}" for a in AXES]
        items += [f"hf {u_}: {mm['hf_rms'][a]['worst_row'] or '-'}" for u_, a in zip(("u1", "u2"), AXES, strict=True)]
        items.append(f"stop: {mm['stop_time']['worst_row'] if r['stop_rows'] else 'none'}")
        lines.append(f"- {r['scenario']}, {r['set']}: " + "; ".join(str(i) for i in items))
    return "\n".join(lines) + "\n"


def write_outputs(res: TuneResult, out: str | Path) -> dict[str, Path]:
    """``tune.json`` (history, settings, held-out evaluation), ``preset.toml`` (the tuned table) and, with a
    held-out evaluation, ``holdout.md`` into ``out``."""
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    paths = {"json": d / "tune.json", "preset": d / "preset.toml"}
    paths["json"].write_text(res.to_json())
    paths["preset"].write_text(res.preset_toml(f"{res.controller}-tuned"))
    if res.holdout is not None:
        paths["holdout"] = d / "holdout.md"
        paths["holdout"].write_text(holdout_markdown(res))
    return paths
