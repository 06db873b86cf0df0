"""What the report reads besides the plan (:mod:`ricsmc.report.inputs`): the runs of a study or of a folder of
logs, the vertex ensembles, the loop analysis, the map, and what the figures draw from the logs (error bands
over seeds, the sliding band of a law)."""

from __future__ import annotations

import json
import math
import os
import shutil
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..sim.result import SimResult
from .inputs import PLAN_FILE, EnsembleEntry, LogError, StudyPlan, load_log, read_ensemble_of

__all__ = ["VERTEX_DIR", "is_vertex_entry", "load_vertex_ensemble", "read_study", "read_generic", "error_bands",
           "sigma_bands", "read_loops", "copy_map", "plan_root", "rel"]  # fmt: skip

#: folder (relative to study.json) of the vertex ensembles; a plan entry whose table lies there is one
VERTEX_DIR = "vertices"

StudyRuns = dict[tuple[str, str, str], SimResult]  # (scenario, controller, kind) -> run
GenericRuns = dict[tuple[str, str], SimResult]  # (scenario, controller label) -> run


def rel(path: Path, out: Path) -> str:
    """``path`` relative to ``out``, with forward slashes."""
    return Path(os.path.relpath(path, out)).as_posix()


def plan_root(source: Any) -> Path:
    """The folder holding the plan: ``source/logs`` when the plan lies there, else ``source``."""
    root = Path(source)
    return root / "logs" if (root / "logs" / PLAN_FILE).is_file() else root


def read_study(plan: StudyPlan, files: list[Path]) -> tuple[StudyRuns, dict[tuple[str, str, str], Path]]:
    """Every run of the plan, keyed (scenario, controller, kind), each checked to be the run the plan lists."""
    results: StudyRuns = {}
    paths: dict[tuple[str, str, str], Path] = {}
    for entry, path in zip(plan.runs, files, strict=True):
        r = load_log(path)
        if (r.scenario.name, r.controller) != (entry.scenario, entry.controller):
            raise LogError(f"{path}: holds run {r.scenario.name} / {r.controller}, but {PLAN_FILE} lists it for "
                           f"{entry.scenario} / {entry.controller}")  # fmt: skip
        key = (entry.scenario, entry.controller, entry.kind)
        results[key], paths[key] = r, path
    return results, paths


def is_vertex_entry(entry: EnsembleEntry) -> bool:
    """True for a plan entry of a vertex ensemble (its table under :data:`VERTEX_DIR`)."""
    return entry.table.startswith(f"{VERTEX_DIR}/")


def load_vertex_ensemble(path: Path, scenario: str, controller: str) -> Any:
    """The vertex ensemble of a table, checked against the plan's entry (:class:`LogError` otherwise): an
    ensemble of ``scenario`` / ``controller`` with the design ``vertices`` (column ``design_row``)."""
    ens = read_ensemble_of(path, scenario, controller)
    if ens.design != "vertices" or "design_row" not in ens.columns:
        raise LogError(f"{path}: not a vertex ensemble (design {ens.design or 'none'!r}); {PLAN_FILE} lists it "
                       f"under {VERTEX_DIR}/")  # fmt: skip
    return ens


def read_generic(files: list[Path]) -> tuple[GenericRuns, dict[tuple[str, str], Path]]:
    """Results keyed (scenario, controller label), grouped by scenario in file order, a repeated controller
    labelled with its file name."""
    results: GenericRuns = {}
    paths: dict[tuple[str, str], Path] = {}
    loaded = [(path, load_log(path)) for path in files]
    for scenario in dict.fromkeys(r.scenario.name for _, r in loaded):
        for path, r in loaded:
            if r.scenario.name == scenario:
                label = r.controller if (scenario, r.controller) not in results else f"{r.controller} ({path.name})"
                results[(scenario, label)], paths[(scenario, label)] = r, path
    return results, paths


def error_bands(ens: Any, folder: Path, q: Sequence[float] = (5.0, 50.0, 95.0)) -> dict[str, Any]:
    """Percentiles ``q`` over the seeds of the tracking error per axis, from the ensemble's coarse logs.

    Reads the columns t, psi, psi_ref, phi, phi_ref of each run's log in ``folder`` (file name from the
    table's ``log`` column). A run stops contributing where its log ends (a diverged run). Returns ``t``,
    ``n`` (logs read) and per axis a (len(q), len(t)) array [rad].
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    logs = [str(v) for v in ens.columns["log"][::2] if str(v)]
    series: list[dict[str, np.ndarray]] = []
    for name in logs:
        path = folder / Path(name).name
        try:
            tab = pq.read_table(path, columns=["t", "psi", "psi_ref", "phi", "phi_ref"])
        except (pa.ArrowException, OSError, KeyError) as exc:
            raise LogError(f"{path}: not a readable ensemble run log ({str(exc).splitlines()[0]})") from None
        c = {k: tab.column(k).to_numpy() for k in tab.column_names}
        series.append({"t": c["t"], "psi": c["psi"] - c["psi_ref"], "phi": c["phi"] - c["phi_ref"]})
    if not series:
        return {"t": np.zeros(0), "n": 0, "psi": np.zeros((len(q), 0)), "phi": np.zeros((len(q), 0))}
    t = max((s["t"] for s in series), key=len)
    out: dict[str, Any] = {"t": t, "n": len(series)}
    for axis in ("psi", "phi"):
        m = np.full((len(series), t.size), np.nan)
        for i, s in enumerate(series):
            m[i, : s[axis].size] = s[axis][: t.size]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # columns where every run has stopped
            out[axis] = np.nanpercentile(m, q, axis=0)
    return out


def sigma_bands(r: SimResult) -> list[float]:
    """The sliding band of each axis of a run's law, as its design stated it in the log (``law_info``'s
    ``sigma_band``: the boundary layer, or 5 lambda2 Ts with sgn); NaN for a law without one."""
    band = r.law_info.get("sigma_band")
    if band is None or len(band) != 2:
        return [math.nan, math.nan]
    return [float(v) for v in band]


def read_loops(path: Path) -> dict[str, Any]:
    """The loop analysis ``loops.json`` (format ``ricsmc.loops/1``), every entry checked for its fields."""
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise LogError(f"{path}: not a readable loop analysis ({str(exc).splitlines()[0]})") from None
    if not isinstance(d, dict) or d.get("format") != "ricsmc.loops/1" or not isinstance(d.get("entries"), list):
        raise LogError(f"{path}: not a loop analysis (format 'ricsmc.loops/1' with a list 'entries' expected)")
    for i, e in enumerate(d["entries"]):
        need = ("section", "scenario", "controller", "psi_deg") + (() if e.get("error") else ("margins", "bode",
                                                                                          "stable"))  # fmt: skip
        lacking = [k for k in need if k not in e]
        if lacking:
            raise LogError(f"{path}: entries[{i}] lacks {', '.join(lacking)}")
    return d


def copy_map(map_json: Path, out: Path) -> dict[str, Any]:
    """The map section (title, paragraph) and its figures copied next to the report."""
    from .inputs import read_map

    info = read_map(map_json)  # present: checked by find_inputs
    files = []
    for name in info["figures"]:
        src = map_json.parent / name
        if not src.is_file():
            raise LogError(f"{src}: figure of the map listed in {map_json} is missing")
        dst = out / f"map_{name}"
        if src.resolve() != dst.resolve():
            shutil.copyfile(src, dst)
        files.append(dst.name)
    return {**info, "files": files}
