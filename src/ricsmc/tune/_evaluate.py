"""Running candidates: each configuration on the rows (plant x seed) of every scenario, in this process or
on a pool of local processes; per run its metrics and whether it finished."""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from ..scenario import Scenario, UncertaintyConfig, scenario_from_dict
from ._sets import Rows
from ._settings import MAX_ROW_CHUNK

CANDIDATE = "tune-candidate"  # the controller name a candidate runs under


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
    from ..sim._ensemble_workers import Spec, run_chunk

    spec = Spec(sc, name, sc.n_periods, tuple(sc.uncertainty.parameters) if params is None else params, None, None,
                draws)  # fmt: skip
    recs = run_chunk(spec, tuple(enumerate(seeds)))
    m = np.stack([r.metrics for r in recs])
    ok = np.array([1.0 if r.status in ("ok", "degraded") else 0.0 for r in recs])  # finished runs
    return np.concatenate([m.reshape(len(seeds), -1), ok[:, None]], axis=1)


class Evaluator:
    """``evaluator(cfgs, rowsets)``: per candidate, per scenario, a (rows, 2 * K + 1) array (the metrics and the
    ok flag) of the runs ``rowsets[s]`` of scenario s; on ``n_workers`` local processes (in this process for 1).
    :meth:`close` shuts the pool down."""

    def __init__(self, scs: Sequence[Scenario], uncertainty: str, n_workers: int) -> None:
        from ..sim._ensemble_workers import _context

        self.scs = tuple(scs)
        self.uncertainty = uncertainty
        self.n_workers = n_workers
        self.pool = ProcessPoolExecutor(n_workers, mp_context=_context()) if n_workers > 1 else None

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown()

    def _tasks(self, cfgs: Sequence[dict[str, Any]], rowsets: Sequence[Rows]) -> list[tuple[Any, ...]]:
        """(candidate, scenario, scenario with the candidate, seeds, draws, parameters) per chunk of rows."""
        tasks = []
        for ci, cfg in enumerate(cfgs):
            for si, sc in enumerate(self.scs):
                cand = _scenario_with(sc, CANDIDATE, cfg, self.uncertainty)
                r = rowsets[si]
                chunk = max(1, math.ceil(len(r.seeds) / max(1, self.n_workers)))
                if r.draws is not None:
                    chunk = min(chunk, MAX_ROW_CHUNK)
                for a in range(0, len(r.seeds), chunk):
                    part = None if r.draws is None else r.draws[a : a + chunk]
                    tasks.append((ci, si, cand, r.seeds[a : a + chunk], part, r.params))
        return tasks

    def __call__(self, cfgs: Sequence[dict[str, Any]], rowsets: Sequence[Rows]) -> list[list[np.ndarray]]:
        tasks = self._tasks(cfgs, rowsets)
        if self.pool is None:
            outs = [_evaluate_task(c, CANDIDATE, p, d, pp) for _, _, c, p, d, pp in tasks]
        else:
            futs = [self.pool.submit(_evaluate_task, c, CANDIDATE, p, d, pp) for _, _, c, p, d, pp in tasks]
            outs = [f.result() for f in futs]
        res: list[list[list[np.ndarray]]] = [[[] for _ in self.scs] for _ in cfgs]
        for (ci, si, *_), o in zip(tasks, outs, strict=True):
            res[ci][si].append(o)
        return [[np.concatenate(parts) for parts in per] for per in res]
