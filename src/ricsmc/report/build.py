"""The report phase: tables, figures, claims and ``report.html`` from files alone (no simulation).

``build_report(source, out_dir)`` reads what :func:`ricsmc.report.inputs.find_inputs` finds. For a study
folder (``logs/study.json``) it writes::

    out_dir/metrics.csv        one row per detailed run and axis: the full-rate metrics stored in each log
    out_dir/steps.csv          one row per reference step, axis and detailed run: overshoot, settling, ss error
    out_dir/claims.csv         the claims over seeds (ricsmc.report.claims.CLAIM_COLUMNS)
    out_dir/ensembles.csv      per ensemble: runs, failures, medians and p95 of the verdict metrics
    out_dir/loops.csv          loop margins per controller, elevation and axis (from loops.json)
    out_dir/fair_verdicts.csv  with vertex ensembles: per section, metric and axis the worst vertex of each law
                               beside its median over the random draws (ricsmc.report.claims.FAIR_COLUMNS)
    out_dir/vertices_{scenario}__{controller}.csv, .html   the vertex map of each vertex ensemble
    out_dir/*.png              per section and configuration: Figs. 8-12, the zoom of Fig. 12, sigma with its
                               band, error bands over seeds, Bode plots, the verdicts; the map's figures
    out_dir/report.html        all of it, the raw configuration collapsed

Any other folder of logs gets a generic report of every run, grouped by scenario, without claims
(``metrics.csv``, five figures per scenario, ``report.html``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..metrics import STEP_KEYS, compute_metrics
from ..sim.result import SimResult
from .claims import CLAIM_COLUMNS, FAIR_COLUMNS, evaluate_claims, fair_rows
from .generic import generic_report
from .inputs import PLAN_FILE, LogError, StudyPlan, find_inputs, load_ensemble
from .literature import csv_name, read_baselines
from .reading import (
    VERTEX_DIR,
    copy_map,
    error_bands,
    is_vertex_entry,
    load_vertex_ensemble,
    plan_root,
    read_loops,
    read_study,
    rel,
    sigma_bands,
)
from .study_figures import StudyData, section_figures
from .study_page import StudyPage, write_study_page
from .tables import ensemble_rows, loop_rows, step_rows
from .writers import write_csv, write_metrics_csv, write_vertex_maps

__all__ = ["build_report", "ReportOutput", "write_metrics_csv", "error_bands", "sigma_bands", "VERTEX_DIR",
           "is_vertex_entry", "load_vertex_ensemble"]  # fmt: skip


@dataclass
class ReportOutput:
    """What :func:`build_report` read and wrote."""

    out_dir: Path
    plan: StudyPlan | None
    logs: list[Path]
    results: dict[tuple[str, str], SimResult]  # (scenario, controller label) -> detailed run read from its log
    rows: list[dict[str, Any]]
    claims: list[dict[str, Any]]
    figures: list[dict[str, Any]]
    runs: list[dict[str, Any]]
    metrics_csv: Path
    claims_csv: Path | None
    report: Path
    zoom: dict[tuple[str, str], SimResult] = field(default_factory=dict, repr=False)
    ensembles: dict[tuple[str, str], Any] = field(default_factory=dict, repr=False)
    baselines: list[Any] = field(default_factory=list, repr=False)  # literature.BaselineSection per section
    vertices: dict[tuple[str, str], Any] = field(default_factory=dict, repr=False)  # vertex ensembles
    fair: list[dict[str, Any]] = field(default_factory=list)  # fair_verdicts.csv rows


@dataclass(frozen=True)
class _Study:
    """A study's inputs, every one read and checked before anything is written."""

    plan: StudyPlan
    root: Path  # the folder of study.json
    files: list[Path]
    results: dict[tuple[str, str, str], SimResult]  # (scenario, controller, kind) -> run
    paths: dict[tuple[str, str, str], Path]
    tables: dict[tuple[str, str], Any]  # seeded ensembles
    vertices: dict[tuple[str, str], Any]  # vertex ensembles
    loops: dict[str, Any] | None
    baselines: list[Any] | None
    map_json: Path | None


def _read(plan: StudyPlan, source: Any, files: list[Path]) -> _Study:
    root = plan_root(source)
    results, paths = read_study(plan, files)
    tables = {(e.scenario, e.controller): load_ensemble(root / e.table, e.scenario, e.controller, plan.seeds)
              for e in plan.ensembles if not is_vertex_entry(e)}  # fmt: skip
    vertices = {(e.scenario, e.controller): load_vertex_ensemble(root / e.table, e.scenario, e.controller)
                for e in plan.ensembles if is_vertex_entry(e)}  # fmt: skip
    loops = read_loops(root / plan.loops) if plan.loops else None
    baselines = read_baselines(root)  # None for a study without the literature baselines
    map_json = (root / plan.map_dir / "paper_map.json") if plan.map_dir else None
    return _Study(plan, root, files, results, paths, tables, vertices, loops, baselines, map_json)


def build_report(
    source: str | Path | Sequence[str | Path],
    out_dir: str | Path,
    progress: Callable[[str], Any] | None = None,
    log: Callable[[str], Any] | None = None,
) -> ReportOutput:
    """Rebuild the tables, the figures, the claims and ``report.html`` from files only.

    Parameters
    ----------
    source : a study folder (``logs/study.json``), a folder of Parquet logs, or a sequence of log files.
    out_dir : output folder (created); may be the study folder itself.
    progress : called with "figures written" and "report written".
    log : called with one line per step (for a study's ``run.log``).

    Raises
    ------
    LogError
        No logs found, a file that is not a ricsmc log or ensemble table, a log missing columns, a bad
        ``study.json``, or a file it lists that is missing.
    """
    note = log or (lambda _msg: None)
    notify = progress or (lambda _msg: None)
    plan, files = find_inputs(source)
    if plan is None:
        return generic_report(files, Path(out_dir), note, notify)
    st = _read(plan, source, files)
    bands = {(e.scenario, e.controller): error_bands(st.tables[(e.scenario, e.controller)], st.root / e.logs)
             for e in plan.ensembles if not is_vertex_entry(e)}  # fmt: skip
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    where = rel(st.root, out)
    note(f"report from {len(files)} logs, {len(st.tables)} ensembles and {len(st.vertices)} vertex ensembles in "
         f"{where} ({PLAN_FILE})")  # fmt: skip
    rows, runs, steps = _write_metrics(st, out, note)
    claims, fair = _write_claims(st, out, note)
    ens_rows = ensemble_rows(st.tables)
    write_csv(out / "ensembles.csv", ens_rows)
    loops = loop_rows(st.loops)
    if st.loops is not None:
        write_csv(out / "loops.csv", loops)
    vmaps = write_vertex_maps(st.vertices, out)
    if st.vertices:
        write_csv(out / "fair_verdicts.csv", [{k: r[k] for k in FAIR_COLUMNS} for r in fair], FAIR_COLUMNS)
        note(f"vertex maps written: {len(vmaps)}, fair_verdicts.csv ({len(fair)} rows)")
    data = StudyData(plan, st.results, st.tables, bands, st.loops, claims)
    figs: list[dict[str, Any]] = []
    for i, sec in enumerate(plan.sections):
        figs += section_figures(sec, "" if i == 0 else f"{sec.name}_", data, out)
    map_info = copy_map(st.map_json, out) if st.map_json is not None else None
    note(f"figures written: {len(figs)}")
    notify("figures written")
    scenarios: dict[str, Any] = {}
    for (s, _c, _k), r in st.results.items():
        scenarios.setdefault(s, r.scenario.to_dict())
    page = StudyPage(plan, out, where, _meta(), rows, steps, claims, figs, runs, ens_rows, loops, scenarios,
                     st.tables, map_info, st.baselines or (), vmaps, fair)  # fmt: skip
    report = write_study_page(out / "report.html", page)  # writes the baselines' CSVs as well
    if st.baselines:
        note(f"baselines written: {', '.join(csv_name(b.section) for b in st.baselines)}")
    note(f"report written: {report.name}")
    notify("report written")
    detail = {(s, c): r for (s, c, k), r in st.results.items() if k == "detail"}
    zoom = {(s, c): r for (s, c, k), r in st.results.items() if k == "zoom"}
    return ReportOutput(out, plan, files, detail, rows, claims, figs, runs, out / "metrics.csv",
                        out / "claims.csv", report, zoom, st.tables, st.baselines or [], st.vertices,
                        fair)  # fmt: skip


def _meta() -> dict[str, str]:
    from .._version import __version__

    return {"version": __version__, "created": time.strftime("%Y-%m-%d %H:%M:%S")}


def _write_metrics(st: _Study, out: Path, note: Callable[[str], Any]) -> tuple[list[dict[str, Any]], ...]:
    """metrics.csv and steps.csv of the detailed runs; (metrics rows, runs, step rows)."""
    rows: list[dict[str, Any]] = []
    runs: list[dict[str, Any]] = []
    for key, r in st.results.items():
        if key[2] == "detail":
            rows += compute_metrics(r)
        runs.append({"scenario": key[0], "controller": key[1], "kind": key[2], "status": r.status,
                     "message": r.message, "log": rel(st.paths[key], out)})  # fmt: skip
    metrics_csv = write_metrics_csv(out / "metrics.csv", rows)
    steps = step_rows(st.results)
    write_csv(out / "steps.csv", steps, ("scenario", "controller", "axis", "step", "t_step", "level", "size",
                                         *STEP_KEYS))  # fmt: skip
    note(f"metrics written: {metrics_csv.name} ({len(rows)} rows), steps.csv ({len(steps)} rows)")
    return rows, runs, steps


def _write_claims(st: _Study, out: Path, note: Callable[[str], Any]
                  ) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:  # fmt: skip
    """claims.csv: the claims over seeds and the fair verdicts at the vertices (rows, not yet written)."""
    plan = st.plan
    try:
        claims = evaluate_claims(st.tables, plan.sections, plan.margin_rel, vertices=st.vertices)
        fair = [r for sec in plan.sections for r in fair_rows(st.vertices, st.tables, sec, plan.margin_rel)]
    except ValueError as exc:
        raise LogError(f"{st.root / PLAN_FILE}: {exc}") from None
    write_csv(out / "claims.csv", [{k: c[k] for k in CLAIM_COLUMNS} for c in claims], CLAIM_COLUMNS)
    for c in claims:
        note(f"claim {c['verdict']}: [{c['configuration']}] {c['claim']} / {c['scenario']} {c['metric']} {c['axis']}")
    return claims, fair
