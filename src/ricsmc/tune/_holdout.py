"""The held-out evaluation: the start and the best candidate on every vertex and the held-out draws, with the
held-out seeds, summarised per scenario, set and configuration (``TuneResult.holdout``)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._evaluate import Evaluator
from ._objective import _metrics
from ._problem import Problem
from ._sets import Rows, _design_rows
from ._settings import _HF, _IAE, _SLIDE, _STOP, AXES, Targets


@dataclass(frozen=True, eq=False)
class _CheckRows:
    """The held-out evaluation's rows of one scenario: every vertex, then the held-out draws, each once per
    held-out seed; the masks of the held-out rows and of the vertex rows among them."""

    rows: Rows
    held: np.ndarray
    vertices: np.ndarray


def holdout(p: Problem, best: dict[str, Any], evaluate: Evaluator, notify: Callable[[str], None]) -> dict[str, Any]:
    """Run start and best on every vertex and the held-out draws with the held-out seeds; summarise the held-out
    rows (held-out vertices and draws) and the all-vertex rows per scenario and configuration."""
    st = p.st
    assert p.sets is not None
    hseeds = tuple(int(s) for s in st.holdout_seeds)
    checks = []
    for sc, cs in zip(p.scs, p.sets, strict=True):
        deltas, labels, held = cs.check_plants()
        checks.append(_CheckRows(_design_rows(sc, deltas, labels, cs.params, hseeds), np.repeat(held, len(hseeds)),
                                 np.repeat(np.arange(len(labels)) < len(cs.vertices), len(hseeds))))  # fmt: skip
    cfgs = [p.start] if best == p.start else [p.start, best]
    n_runs = len(cfgs) * sum(len(c.rows.seeds) for c in checks)
    notify(f"held-out evaluation: {n_runs} runs ({len(cfgs)} configuration(s); every vertex and "
           f"{st.holdout_draws} held-out draws on seeds {_seeded_text(hseeds)})")  # fmt: skip
    outs = evaluate(cfgs, [c.rows for c in checks])
    results = []
    names = ("start", "best") if len(cfgs) == 2 else ("start",)
    for cname, per in zip(names, outs, strict=True):
        for name, rows, c in zip(st.scenarios, per, checks, strict=True):
            m, ok = _metrics(rows), rows[:, -1]
            for set_name, mask in (("held-out", c.held), ("all vertices", c.vertices)):
                idx = np.flatnonzero(mask)
                summ = _summary(m[idx], ok[idx], [c.rows.labels[i] for i in idx], st.targets)
                results.append({"scenario": name, "set": set_name, "config": cname, **summ})
    return _holdout_doc(p, hseeds, results)


def _holdout_doc(p: Problem, hseeds: tuple[int, ...], results: list[dict[str, Any]]) -> dict[str, Any]:
    """``TuneResult.holdout``: the sets (their plants, seeds and a sentence each), the targets and ``results``."""
    st = p.st
    assert p.sets is not None
    cs0 = p.sets[0]
    tune_text, held_text = _set_texts(p, hseeds)
    return {
        "parameters": list(cs0.params),
        "level": {name: cs.level for name, cs in zip(st.scenarios, p.sets, strict=True)},
        "input_unit": p.scs[0].profile.input_unit,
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


def _set_texts(p: Problem, hseeds: tuple[int, ...]) -> tuple[str, str]:
    """The sentences naming the tuning set and the held-out set (of the first scenario's sets)."""
    st = p.st
    assert p.sets is not None
    cs0 = p.sets[0]
    n_v = len(cs0.vertices)
    if st.design is None:
        tune_text = (f"one random draw ({st.uncertainty} mode) per tuning seed {_seeded_text(st.seeds)}, no vertex "
                     f"({len(st.seeds)} rows per scenario)")  # fmt: skip
    else:
        tune_text = (f"{len(cs0.tune_vertices)} of {n_v} vertices of ({', '.join(cs0.params)}) at +-{cs0.level:g} "
                     f"(split seed {st.split_seed}) + {_count(len(cs0.tune_draws), 'random draw')} (draw seed "
                     f"{2 * st.split_seed}), x seeds {_seeded_text(st.seeds)} ({len(p.tune_rows[0].seeds)} rows per "
                     f"scenario)")  # fmt: skip
    held_text = (f"{_count(len(cs0.held_vertices), 'vertex')} + {_count(len(cs0.holdout_draws), 'random draw')} "
                 f"(draw seed "
                 f"{2 * st.split_seed + 1}), x seeds {_seeded_text(hseeds)}; 'all vertices': the {n_v} vertices on "
                 f"the same seeds")  # fmt: skip
    return tune_text, held_text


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
