"""The optimiser loop: CMA-ES in the unit cube over a law's tunable gains, the best candidate ever evaluated
(the start included) kept; then, with a held-out set, the held-out evaluation."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ._evaluate import Evaluator
from ._holdout import holdout
from ._objective import Cost
from ._output import TuneResult
from ._problem import Problem, problem_of
from ._settings import TuneSettings
from ._space import _current, candidate_config, decode, encode


def tune(controller: str, settings: TuneSettings | None = None, *, scenario_overrides: dict[str, Any] | None = None,
         workers: int | None = None, progress: Callable[[str], None] | None = None) -> TuneResult:  # fmt: skip
    """Tune the gains of the scenarios' controller ``controller`` (see the docstring of :mod:`ricsmc.tune`).

    ``workers`` local processes (default: the cores; 1 runs in this process); ``progress`` receives one line
    per generation. With ``settings.evaluates_holdout`` the start and the best candidate are then run on the
    held-out set and on every vertex (``TuneResult.holdout``).
    """
    p, n_workers = problem_of(controller, settings or TuneSettings(), scenario_overrides, workers)
    notify = progress or (lambda _m: None)
    evaluate = Evaluator(p.scs, p.st.uncertainty, n_workers)
    t0 = time.perf_counter()
    try:
        cost = Cost.of_reference(p.st, p.ref_name, evaluate([p.ref_cfg], p.tune_rows)[0])
        cost_start = cost(evaluate([p.start], p.tune_rows)[0])
        history, best, cost_best = _search(p, evaluate, cost, cost_start, notify)
        held = holdout(p, best, evaluate, notify) if p.sets is not None else None
    finally:
        evaluate.close()
    return TuneResult(p.controller, p.kind, p.st, p.start, best, cost_start, cost_best, history,
                      time.perf_counter() - t0, held)  # fmt: skip


def _search(p: Problem, evaluate: Evaluator, cost: Cost, cost_start: float,
            notify: Callable[[str], None]) -> tuple[list[dict[str, Any]], dict[str, Any], float]:  # fmt: skip
    """CMA-ES from the start (cost ``cost_start``) with the settings' population, budget and seed: the history
    (one row per candidate, the start first), the best configuration and its cost."""
    import cma

    st = p.st
    history: list[dict[str, Any]] = [{"generation": 0, "cost": cost_start, "config": p.start}]
    best, cost_best = p.start, cost_start
    x0 = encode(_current(p.start, p.tunables), p.tunables)
    es = cma.CMAEvolutionStrategy(x0.tolist(), st.sigma0, {"popsize": st.popsize, "bounds": [0.0, 1.0],
                                  "seed": st.seed, "verbose": -9, "maxfevals": st.budget})  # fmt: skip
    gen = 0
    while not es.stop() and len(history) - 1 < st.budget:
        gen += 1
        zs = es.ask()
        zs = zs[: st.budget - (len(history) - 1)]
        cfgs = [candidate_config(p.start, p.tunables, decode(np.asarray(z), p.tunables)) for z in zs]
        costs = [cost(r) for r in evaluate(cfgs, p.tune_rows)]
        for cfg, c in zip(cfgs, costs, strict=True):
            history.append({"generation": gen, "cost": c, "config": cfg})
            if c < cost_best:
                best, cost_best = cfg, c
        if len(zs) == st.popsize:
            es.tell(zs, [c if math.isfinite(c) else 1e9 for c in costs])
        notify(f"generation {gen}: best {min(costs):.4g}, overall {cost_best:.4g} ({len(history) - 1} of "
               f"{st.budget} evaluations)")  # fmt: skip
    return history, best, cost_best
