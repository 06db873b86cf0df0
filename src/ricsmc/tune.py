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
input at most a third of the reference's".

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
from typing import Any

import numpy as np

from ._config import ConfigError, to_dict
from .laws import get_law
from .laws._spec import Tunable
from .metrics import METRIC_KEYS
from .scenario import Scenario, load_scenario, scenario_from_dict

__all__ = ["TuneSettings", "TuneResult", "tune", "candidate_config", "decode"]

_IAE = METRIC_KEYS.index("iae")
_HF = METRIC_KEYS.index("hf_rms")
_STOP = METRIC_KEYS.index("stop_time")
_SLIDE = METRIC_KEYS.index("sliding_fraction")
_SS = METRIC_KEYS.index("ss_error")
SETTLE_LIMIT = math.radians(1.0)  # rad
SLIDE_TARGET = 0.9


@dataclass(frozen=True)
class TuneSettings:
    """The procedure: scenarios, seeds, cost weights, optimiser budget (stated in every tuning output)."""

    scenarios: tuple[str, ...] = ("paper-sim", "paper-ballast-robust")
    seeds: tuple[int, ...] = tuple(range(8))
    uncertainty: str = "random"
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

    def check(self) -> None:
        if not self.scenarios:
            raise ConfigError("tune: at least one scenario is needed")
        if not self.seeds:
            raise ConfigError("tune: at least one seed is needed")
        for name, v, lo, hi in (("budget", self.budget, 1, 100_000), ("popsize", self.popsize, 2, 1000)):
            if not lo <= v <= hi:
                raise ConfigError(f"tune: {name} must be in [{lo}, {hi}], got {v}")
        if not 0.0 < self.sigma0 <= 1.0:
            raise ConfigError(f"tune: sigma0 must be in (0, 1], got {self.sigma0}")
        for name in ("w_hf", "w_hf_cap", "hf_cap", "w_fail", "w_stop", "w_slide", "w_settle"):
            if not getattr(self, name) >= 0.0:
                raise ConfigError(f"tune: {name} must be >= 0, got {getattr(self, name)}")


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

    def to_json(self) -> str:
        return json.dumps(
            {"controller": self.controller, "kind": self.kind, "settings": dataclasses.asdict(self.settings),
             "start": self.start, "best": self.best, "cost_start": self.cost_start, "cost_best": self.cost_best,
             "wall_time": self.wall_time, "history": self.history}, indent=1)  # fmt: skip

    def preset_toml(self, name: str) -> str:
        """A ``[name]`` table for controllers.toml with the tuned values and their provenance."""
        s = self.settings
        lines = [
            f"# {name}: `ricsmc tune {self.controller}` over {', '.join(s.scenarios)} ({s.uncertainty} uncertainty,",
            f"# seeds {s.seeds[0]}..{s.seeds[-1]}), CMA-ES popsize {s.popsize}, budget {s.budget}, seed {s.seed};",
            f"# cost {self.cost_start:.4g} -> {self.cost_best:.4g} against {s.reference or 'the start'}",
            f"# (w_hf {s.w_hf:g}, w_hf_cap {s.w_hf_cap:g} above {s.hf_cap:.3g}, w_fail {s.w_fail:g},",
            f"# w_stop {s.w_stop:g} per seed fraction, w_slide {s.w_slide:g}, w_settle {s.w_settle:g}).",
            f"[{name}]",
        ]
        for k, v in self.best.items():
            lines.append(f"{k} = {json.dumps(v)}")
        return "\n".join(lines) + "\n"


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


def _evaluate_task(sc: Scenario, name: str, seeds: tuple[int, ...]) -> np.ndarray:
    """(len(seeds), 2, len(METRIC_KEYS)) metrics and (len(seeds),) ok flags of one scenario and candidate."""
    from .sim._ensemble_workers import Spec, run_chunk

    spec = Spec(sc, name, sc.n_periods, tuple(sc.uncertainty.parameters), None, None)
    recs = run_chunk(spec, tuple(enumerate(seeds)))
    m = np.stack([r.metrics for r in recs])
    ok = np.array([1.0 if r.status in ("ok", "degraded") else 0.0 for r in recs])  # finished runs
    return np.concatenate([m.reshape(len(seeds), -1), ok[:, None]], axis=1)


def tune(controller: str, settings: TuneSettings | None = None, *, scenario_overrides: dict[str, Any] | None = None,
         workers: int | None = None, progress: Callable[[str], None] | None = None) -> TuneResult:  # fmt: skip
    """Tune the gains of the scenarios' controller ``controller`` (see the module docstring).

    ``workers`` local processes (default: the cores; 1 runs in this process); ``progress`` receives one line
    per generation.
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
    pool = ProcessPoolExecutor(n_workers, mp_context=_context()) if n_workers > 1 else None
    t0 = time.perf_counter()
    seeds = tuple(int(s) for s in st.seeds)
    chunk = max(1, math.ceil(len(seeds) / max(1, n_workers)))
    seed_chunks = [seeds[i : i + chunk] for i in range(0, len(seeds), chunk)]

    def metrics_of(cfgs: list[dict[str, Any]]) -> list[list[np.ndarray]]:
        """Per candidate, per scenario: (seeds, 2 * K + 1) rows (metrics and the ok flag)."""
        tasks = []
        for ci, cfg in enumerate(cfgs):
            for si, sc in enumerate(scs):
                cand = _scenario_with(sc, "tune-candidate", cfg, st.uncertainty)
                for part in seed_chunks:
                    tasks.append((ci, si, cand, part))
        if pool is None:
            outs = [_evaluate_task(c, "tune-candidate", p) for _, _, c, p in tasks]
        else:
            futs = [pool.submit(_evaluate_task, c, "tune-candidate", p) for _, _, c, p in tasks]
            outs = [f.result() for f in futs]
        res: list[list[list[np.ndarray]]] = [[[] for _ in scs] for _ in cfgs]
        for (ci, si, _, _), o in zip(tasks, outs, strict=True):
            res[ci][si].append(o)
        return [[np.concatenate(parts) for parts in per] for per in res]

    k = len(METRIC_KEYS)

    def medians(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float, float, float]:
        m = rows[:, : 2 * k].reshape(-1, 2, k)
        with np.errstate(all="ignore"):
            iae = np.nanmedian(m[:, :, _IAE], axis=0)
            hf = np.nanmedian(m[:, :, _HF], axis=0)
            stop = float(np.mean(m[:, 0, _STOP] > 0.0))  # fraction of seeds with stop contact
            slide = m[:, :, _SLIDE]
            slide_short = float(np.sum(np.maximum(0.0, SLIDE_TARGET - np.nanmedian(slide, axis=0)))) if np.any(
                np.isfinite(slide)) else 0.0  # fmt: skip
            unsettled = float(np.sum(np.mean(~(m[:, :, _SS] <= SETTLE_LIMIT), axis=0)))
        fail = float(np.sum(rows[:, -1] < 0.5))
        return iae, hf, fail, stop, slide_short, unsettled

    if st.reference is None:
        ref_name, ref_cfg = controller, start
    else:
        ref_name, ref_cfg = st.reference, to_dict(scs[0].controller_config(st.reference))
    ref = [medians(r) for r in metrics_of([ref_cfg])[0]]
    for (iae0, hf0, *_), name in zip(ref, st.scenarios, strict=True):
        if not (np.all(np.isfinite(iae0)) and np.all(iae0 > 0) and np.all(np.isfinite(hf0)) and np.all(hf0 > 0)):
            raise ConfigError(f"tune: the reference configuration {ref_name!r} has no finite, positive IAE and hf "
                              f"metrics on {name} (did every run fail?)")  # fmt: skip
    start_rows = metrics_of([start])[0]

    def cost(per_scenario: list[np.ndarray]) -> float:
        j = 0.0
        for rows, (iae0, hf0, *_) in zip(per_scenario, ref, strict=True):
            iae, hf, fail, stop, slide_short, unsettled = medians(rows)
            if not (np.all(np.isfinite(iae)) and np.all(np.isfinite(hf))):
                return math.inf
            j += float(np.sum(iae / iae0) + st.w_hf * np.sum(hf / hf0))
            j += st.w_hf_cap * float(np.sum(np.maximum(0.0, hf / hf0 - st.hf_cap)))
            j += st.w_fail * fail + st.w_stop * stop
            j += st.w_slide * slide_short + st.w_settle * unsettled
        return j

    cost_start = cost(start_rows)
    history = [{"generation": 0, "cost": cost_start, "config": start}]
    best, cost_best = start, cost_start
    x0 = encode(_current(start, tunables), tunables)
    es = cma.CMAEvolutionStrategy(x0.tolist(), st.sigma0, {"popsize": st.popsize, "bounds": [0.0, 1.0],
                                  "seed": st.seed, "verbose": -9, "maxfevals": st.budget})  # fmt: skip
    gen = 0
    try:
        while not es.stop() and len(history) - 1 < st.budget:
            gen += 1
            zs = es.ask()
            zs = zs[: st.budget - (len(history) - 1)]
            cfgs = [candidate_config(start, tunables, decode(np.asarray(z), tunables)) for z in zs]
            costs = [cost(r) for r in metrics_of(cfgs)]
            for cfg, c in zip(cfgs, costs, strict=True):
                history.append({"generation": gen, "cost": c, "config": cfg})
                if c < cost_best:
                    best, cost_best = cfg, c
            if len(zs) == st.popsize:
                es.tell(zs, [c if math.isfinite(c) else 1e9 for c in costs])
            notify(f"generation {gen}: best {min(costs):.4g}, overall {cost_best:.4g} ({len(history) - 1} of "
                   f"{st.budget} evaluations)")  # fmt: skip
    finally:
        if pool is not None:
            pool.shutdown()
    return TuneResult(controller, law.kind, st, start, best, cost_start, cost_best, history,
                      time.perf_counter() - t0)  # fmt: skip


def write_outputs(res: TuneResult, out: str | Path) -> dict[str, Path]:
    """``tune.json`` (history and settings) and ``preset.toml`` (the tuned table) into ``out``."""
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    paths = {"json": d / "tune.json", "preset": d / "preset.toml"}
    paths["json"].write_text(res.to_json())
    paths["preset"].write_text(res.preset_toml(f"{res.controller}-tuned"))
    return paths
