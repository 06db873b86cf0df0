"""``loops.json``: loop margins and Bode data of every controller of the study (``loop_analysis``)."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..report.inputs import StudyPlan
from ..scenario import Scenario

LOOPS_FILE = "loops.json"
LOOPS_FORMAT = "ricsmc.loops/1"


def _json_num(v: float) -> float | str:
    return float(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))


def _loop_entry(task: tuple[str, Scenario, str, float, list[float]]) -> dict[str, Any]:
    """One entry of ``loops.json``: :func:`~ricsmc.analysis.loop.loop_analysis` of a controller at an elevation,
    margins and Bode data per axis, or the error that stopped it (a Python law step, a point that does not trim)."""
    from ..analysis.loop import loop_analysis

    section, sc, c, psi, w = task
    e: dict[str, Any] = {"section": section, "scenario": sc.name, "controller": c, "psi_deg": psi, "phi_deg": 0.0,
                         "error": None}  # fmt: skip
    try:
        la = loop_analysis(sc, c, math.radians(psi))
    except Exception as exc:
        e["error"] = f"{type(exc).__name__}: {exc}"
        return e
    e["stable"] = bool(la.stable)
    e["closed_loop_radius"] = _json_num(la.closed_loop_radius)
    e["margins"] = [{k: _json_num(v) for k, v in m.items()} for m in la.margins]
    bode = []
    for axis in (0, 1):
        mag, ph = la.bode(axis, np.asarray(w))
        bode.append({"mag": [_json_num(v) for v in mag], "phase_deg": [_json_num(v) for v in ph]})
    e["bode"] = bode
    return e


def _loops(plan: StudyPlan, scenarios: Mapping[str, Scenario], path: Path, workers: int | None,
           log: Callable[[str], None]) -> Path:  # fmt: skip
    """``loops.json``: :func:`_loop_entry` of every controller of every section at its ``loop_psi_deg`` (the
    nominal plant of the section's sim scenario), on ``workers`` processes (in this process for 1)."""
    from ..sim._ensemble_workers import _context, local_cores

    omegas: dict[str, list[float]] = {}
    tasks = []
    for sec in plan.sections:
        sc = scenarios[sec.sim]
        omegas[sec.name] = [float(v) for v in np.geomspace(0.1, 0.95 * math.pi / sc.Ts, 240)]
        tasks += [(sec.name, sc, c, float(psi), omegas[sec.name]) for c in sec.controllers for psi in sec.loop_psi_deg]
    n = min(len(tasks), local_cores() if workers is None else workers)
    if n <= 1:
        entries = [_loop_entry(t) for t in tasks]
    else:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(n, mp_context=_context()) as pool:
            entries = list(pool.map(_loop_entry, tasks))
    for e in entries:
        if e["error"]:
            log(f"loops {e['section']} {e['controller']} at {e['psi_deg']:g} deg: {e['error']}")
    doc = {"format": LOOPS_FORMAT, "omega": omegas, "entries": entries,
           "note": "loop_analysis: nominal plant, switching term left out (lambda2 = 0), loop broken at the "
                   "plant input of each axis with the other loop closed"}  # fmt: skip
    path.write_text(json.dumps(doc) + "\n", encoding="utf-8")
    return path
