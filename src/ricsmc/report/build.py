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

import csv
import json
import math
import os
import re
import shutil
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ..metrics import METRIC_COLUMNS, STEP_KEYS, compute_metrics
from ..plants import DEFAULT_PROFILE
from ..sim.result import SimResult
from . import figures as F
from . import html as H
from .claims import (
    CLAIM_COLUMNS,
    FAIR_COLUMNS,
    ROBUST_TARGET,
    SETTLE_DEG,
    evaluate_claims,
    fair_rows,
    fair_summary,
    vertex_configs,
)
from .inputs import (
    PLAN_FILE,
    EnsembleEntry,
    LogError,
    Section,
    StudyPlan,
    find_inputs,
    load_ensemble,
    load_log,
    read_ensemble_of,
)
from .literature import baselines_blocks, csv_name, read_baselines

__all__ = ["build_report", "ReportOutput", "write_metrics_csv", "error_bands", "sigma_bands", "VERTEX_DIR",
           "is_vertex_entry", "load_vertex_ensemble"]  # fmt: skip

#: folder (relative to study.json) of the vertex ensembles; a plan entry whose table lies there is one
VERTEX_DIR = "vertices"
_ABSOLUTE = ("robust", "robust_vertices")  # claim keys of the absolute claim (on draws, at the vertices)
_VERTEX_HOW = (
    "<li>The absolute claim is judged at the vertices of the uncertainty box as well: the fraction of vertices on "
    "which the law tracks (the same rule, per vertex), yes only when the RIC-ISMC tracks on every vertex; the "
    "worst vertex of each law is named.</li><li>Robustness over the uncertainty box: every vertex of the box (the "
    "profile's vertex parameters at ±level) ran once per law of the compared pair on each section's sim scenario. "
    "Robust performance is judged at the worst case: per target, how many vertices meet it and the worst vertex; "
    "the fair verdicts put each law's worst vertex beside its median over the random draws, say which law is the "
    "more robust one at the worst vertex (margin as the comparisons, on the DOB-SMC's worst value), and whether "
    "the median verdict agrees.</li>"
)

_GENERIC: tuple[tuple[str, str, Callable[..., Path], str | None], ...] = (
    ("elevation", "Elevation psi (user frame, deg) of every run against the reference, with the stops.", F.fig_angles,
     "psi"),
    ("azimuth", "Azimuth phi (deg) of every run against the reference, with the stops.", F.fig_angles, "phi"),
    ("elevation_error", "Elevation tracking error (deg) of every run.", F.fig_errors, "psi"),
    ("azimuth_error", "Azimuth tracking error (deg) of every run.", F.fig_errors, "phi"),
    ("inputs", "Inputs u1, u2, u3 (MU) of every run with the input limits (dotted).", F.fig_inputs, None),
)  # fmt: skip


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


def _fmt(v: Any) -> str:
    return repr(float(v)) if isinstance(v, float) else str(v)


def _write_csv(path: Path, rows: Sequence[Mapping[str, Any]], first: Sequence[str] = ()) -> Path:
    """Write rows: ``first`` columns, then other keys in order of appearance; floats by repr."""
    cols = list(first)
    for r in rows:
        cols += [k for k in r if k not in cols]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([_fmt(r.get(c, "")) for c in cols])
    return path


def write_metrics_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> Path:
    """Write metrics rows: ``METRIC_COLUMNS`` first, then other keys in order of appearance; floats by repr."""
    return _write_csv(path, rows, METRIC_COLUMNS)


def _rel(path: Path, out: Path) -> str:
    return Path(os.path.relpath(path, out)).as_posix()


# ------------------------------------------------------------------------------------------------ reading
def _read_study(plan: StudyPlan, root: Path, files: list[Path]
                ) -> tuple[dict[tuple[str, str, str], SimResult], dict[tuple[str, str, str], Path]]:  # fmt: skip
    results: dict[tuple[str, str, str], SimResult] = {}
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


def _read_generic(files: list[Path]) -> tuple[dict[tuple[str, str], SimResult], dict[tuple[str, str], Path]]:
    """Results keyed (scenario, controller label), grouped by scenario in file order, a repeated controller
    labelled with its file name."""
    results: dict[tuple[str, str], SimResult] = {}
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


# ------------------------------------------------------------------------------------------------ tables
def _step_rows(results: Mapping[tuple[str, str, str], SimResult]) -> list[dict[str, Any]]:
    rows = []
    for (_s, _c, kind), r in results.items():
        if kind == "detail":
            rows += [dict(row) for row in r.step_metrics]
    return rows


def _steps_table(steps: Sequence[Mapping[str, Any]], scenario: str, pair: Sequence[str]) -> str:
    """Per step of ``scenario``: time, level, and per controller overshoot [%], settling [s], ss error [deg]."""
    by = {(s["controller"], s["axis"], s["step"]): s for s in steps if s["scenario"] == scenario}
    keys = sorted({(a, k) for (c, a, k) in by if c in pair}, key=lambda x: (x[0] != "psi", x[1]))
    head = ["axis", "step", "t [s]", "level [deg]", "size [deg]"]
    for c in pair:
        head += [f"{c} OS [%]", f"{c} settle [s]", f"{c} ss [deg]"]
    body = []
    for axis, k in keys:
        ref = next((by[(c, axis, k)] for c in pair if (c, axis, k) in by), None)
        if ref is None or not math.isfinite(float(ref.get("size", math.nan))):
            continue  # a step of zero size (the start) has no response figures
        cells: list[Any] = [axis, k, float(ref["t_step"]), math.degrees(ref["level"]), math.degrees(ref["size"])]
        for c in pair:
            s = by.get((c, axis, k), {})
            cells += [float(s.get("overshoot", math.nan)), float(s.get("settling_time", math.nan)),
                      math.degrees(float(s.get("ss_error", math.nan)))]  # fmt: skip
        body.append(cells)
    return H.table(head, body)


def _ensemble_rows(tables: Mapping[tuple[str, str], Any]) -> list[dict[str, Any]]:
    rows = []
    for (s, c), ens in tables.items():
        row: dict[str, Any] = {"scenario": s, "controller": c, "n_runs": ens.n_runs,
                               "not_finished": int(np.count_nonzero(~ens.finished)),
                               "degraded": int(np.count_nonzero(ens.statuses == "degraded")),
                               "wall_time": float(ens.wall_time)}  # fmt: skip
        for axis in ("psi", "phi"):
            for metric in ("iae", "max_abs_error", "hf_rms", "after_ballast.iae"):
                if metric not in ens.columns:
                    continue
                v = np.asarray(ens.column(metric, axis), dtype=np.float64)[ens.finished]
                v = v[np.isfinite(v)]
                med, p95 = (float(np.percentile(v, q)) if v.size else math.nan for q in (50, 95))
                row[f"{metric}.{axis}.median"], row[f"{metric}.{axis}.p95"] = med, p95
        rows.append(row)
    return rows


def _loop_rows(loops: Mapping[str, Any] | None) -> list[dict[str, Any]]:
    rows = []
    for e in (loops or {}).get("entries", []):
        base = {"section": e["section"], "scenario": e["scenario"], "controller": e["controller"],
                "psi_deg": float(e["psi_deg"])}  # fmt: skip
        if e.get("error"):
            rows.append({**base, "axis": "", "error": e["error"]})
            continue
        for axis, m in zip(("psi", "phi"), e["margins"], strict=True):
            rows.append({**base, "axis": axis, **{k: float(v) for k, v in m.items()},
                         "closed_loop_radius": float(e["closed_loop_radius"]), "stable": bool(e["stable"]),
                         "error": ""})  # fmt: skip
    return rows


def _loops_table(rows: Sequence[Mapping[str, Any]], controllers: Sequence[str]) -> str:
    head = ["controller", "psi [deg]", "axis", "PM [deg]", "GM [dB]", "crossover [rad/s]", "phase crossover [rad/s]",
            "closed loop"]  # fmt: skip
    body = []
    for r in rows:
        if r["controller"] not in controllers:
            continue
        if r.get("error"):
            body.append([r["controller"], r["psi_deg"], "", _text_cell(r["error"]), "", "", "", ""])
            continue
        gm = float(r["gain_margin"])
        gm_db = 20 * math.log10(gm) if gm > 0 and math.isfinite(gm) else (math.inf if gm == math.inf else math.nan)
        stable = bool(r["stable"])
        body.append([r["controller"], r["psi_deg"], r["axis"], float(r["phase_margin_deg"]), gm_db,
                     float(r["crossover_rad_s"]), float(r["phase_crossover_rad_s"]),
                     H.Cell(f"{'stable' if stable else 'unstable'} (|z| max {float(r['closed_loop_radius']):.6f})",
                            "text " + ("yes" if stable else "no"))])  # fmt: skip
    return H.table(head, body)


def _text_cell(text: str) -> H.Cell:
    """A left-aligned text cell."""
    return H.Cell(H.esc(text), "text")


def _verdict_counts(rows: Sequence[Mapping[str, Any]]) -> str:
    counts: dict[str, int] = {}
    for r in rows:
        counts[str(r["verdict"])] = counts.get(str(r["verdict"]), 0) + 1
    return ", ".join(f"{v} {counts[v]}" for v in ("yes", "no", "tie", "inconclusive") if v in counts) or "none"


# ------------------------------------------------------------------------------------------------ figures
_CAPTIONS = {
    "fig08": "Elevation (user-frame angle, deg) of both controllers against the smoothed reference at the "
    "scenario's seed (named worst case of the uncertainty, wind), with the mechanical stops (dash-dot) (cf. "
    "paper Fig. 8).",
    "fig09": "Azimuth (deg) of both controllers against the smoothed reference, with the stops (cf. paper Fig. 9).",
    "fig10": "Elevation tracking error (deg) in the ballast test on the uncertain plant at the scenario's seed; "
    "the dashed line marks the ballast move (cf. paper Fig. 10; verdicts use the window after it).",
    "fig11": "Azimuth tracking error (deg) in the ballast test; the azimuth sees the ballast through the main "
    "rotor's reaction torque (cf. paper Fig. 11).",
    "fig12": "Inputs u1, u2, u3 (MU), one column per controller on the same scale, the Table I limits dotted, the "
    "ballast move dashed, the zoom window shaded (cf. paper Fig. 12; logged every few periods with a min/max "
    "envelope, so a chattering input fills a band).",
    "fig12z": "Full-rate inputs u1, u2 (MU) in the zoom window around the ballast move, one column per "
    "controller on the same scale per row: the chattering the paper's Fig. 12 shows, sample by sample.",
    "sigma": "Sliding variable sigma (rad/s) per axis and controller with its sliding band shaded (the boundary "
    "layer, or 5 lambda2 Ts with sgn: the band of the sliding_fraction metric) and the fraction of periods "
    "inside it (2 s after each step excluded).",
    "bands": "Tracking error over the seeded runs (random 30 % uncertainty): median and p5-p95 band per "
    "controller, from the runs' logs at a coarse rate; a run that stopped early leaves the band where it stopped.",
    "bode": "Return ratio L of each loop broken at the plant input (the other loop closed), nominal plant, the "
    "switching term left out, at several elevations (line styles).",
    "verdicts": "Every comparative claim of this configuration: median paired difference RIC-ISMC − DOB-SMC "
    "over the seeds and its 95 % bootstrap interval, in % of the DOB-SMC's median; left of zero the RIC-ISMC is "
    "lower (better); grey: the margin.",
}


def _fig(figs: list[dict[str, Any]], out: Path, fname: str, title: str, caption: str, section: str, cfg: str,
         draw: Callable[[Path, str], Any]) -> None:  # fmt: skip
    draw(out / fname, title)
    figs.append({"file": fname, "title": title, "caption": caption, "section": section, "configuration": cfg})


def _section_figures(
    sec: Section, prefix: str, plan: StudyPlan, results: Mapping[tuple[str, str, str], SimResult],
    tables: Mapping[tuple[str, str], Any], bands: Mapping[tuple[str, str], Any], loops: Mapping[str, Any] | None,
    claims: Sequence[Mapping[str, Any]], out: Path,
) -> list[dict[str, Any]]:  # fmt: skip
    """The figures of one section, per configuration; each ``draw(path, title)`` writes one PNG."""
    figs: list[dict[str, Any]] = []
    for cfg, pair in sec.configs.items():
        sim = {c: results[(sec.sim, c, "detail")] for c in pair}

        def add(fname: str, title: str, key: str, draw: Callable[[Path, str], Any], cfg: str = cfg) -> None:
            _fig(figs, out, f"{prefix}{fname}_{cfg}.png", f"{title}, {cfg}", _CAPTIONS[key], sec.name, cfg, draw)

        add("fig08_elevation", f"Elevation, {sec.sim}", "fig08", partial(F.fig_angles, sim, "psi"))
        add("fig09_azimuth", f"Azimuth, {sec.sim}", "fig09", partial(F.fig_angles, sim, "phi"))
        if sec.ballast is not None:
            bal = {c: results[(sec.ballast, c, "detail")] for c in pair}
            b = sec.ballast
            add("fig10_elevation_error", f"Elevation error, {b}", "fig10",
                partial(F.fig_errors, bal, "psi"))  # fmt: skip
            add("fig11_azimuth_error", f"Azimuth error, {b}", "fig11",
                partial(F.fig_errors, bal, "phi"))  # fmt: skip
            add("fig12_inputs", f"Inputs, {b}", "fig12",
                partial(F.fig_inputs_side, bal, zoom=sec.zoom))  # fmt: skip
            if sec.zoom is not None:
                zoom = {c: results[(b, c, "zoom")] for c in pair}
                z0, z1 = sec.zoom
                add("fig12_zoom", f"Inputs at the full rate, {b}, {z0:g}-{z1:g} s", "fig12z",
                    partial(F.fig_inputs_zoom, zoom))  # fmt: skip
        src = sec.ballast or sec.sim
        runs = {c: results[(src, c, "detail")] for c in pair}
        band = {c: sigma_bands(r) for c, r in runs.items()}
        sliding = {c: [float(m["sliding_fraction"]) for m in r.metrics] for c, r in runs.items()}
        add("sigma", f"Sliding variables and their bands, {src}", "sigma",
            partial(F.fig_sigma_bands, runs, band, sliding=sliding))  # fmt: skip
        for s in sec.ensembles:
            data = {c: bands[(s, c)] for c in pair}
            move = _move_of(tables[(s, pair[0])])
            add(f"bands_{s}", f"Error over {len(plan.seeds)} seeds, {s}", "bands",
                partial(F.fig_percentiles, data, move=move))  # fmt: skip
        if loops is not None:
            entries = [e for e in loops.get("entries", []) if e["section"] == sec.name and e["controller"] in pair]
            omega = loops.get("omega", {}).get(sec.name, [])
            add("bode", f"Loops at psi = {', '.join(f'{v:g}' for v in sec.loop_psi_deg)} deg", "bode",
                partial(F.fig_bode, entries, omega))  # fmt: skip
        rows = [r for r in claims if r["section"] == sec.name and r["configuration"] == cfg
                and r["key"] not in _ABSOLUTE]  # fmt: skip
        add("verdicts", f"Verdicts over {len(plan.seeds)} seeds", "verdicts",
            partial(F.fig_verdicts, rows))  # fmt: skip
    return figs


def _move_of(ens: Any) -> float | None:
    sc = ens.scenario
    b = getattr(sc, "ballast", None)
    if b is None or not sc.profile.has_ballast or not 0.0 <= b.move_time < sc.duration:
        return None
    return float(b.move_time)


def _generic_figures(results: Mapping[tuple[str, str], SimResult], out: Path) -> list[dict[str, Any]]:
    """Five figures per scenario, every run of the scenario in each."""
    figs: list[dict[str, Any]] = []
    for scenario in dict.fromkeys(s for s, _ in results):
        runs = {label: r for (s, label), r in results.items() if s == scenario}
        stem = re.sub(r"[^\w.-]", "_", scenario)
        for what, caption, fn, axis in _GENERIC:
            fname = f"{stem}_{what}.png"
            title = f"{what.replace('_', ' ').capitalize()}, {scenario}"
            if axis is None:
                fn(runs, out / fname, title)
            else:
                fn(runs, axis, out / fname, title)
            figs.append({"file": fname, "title": title, "caption": caption})
    return figs


# ------------------------------------------------------------------------------------------------ the page
def _study_page(
    plan: StudyPlan, out: Path, rows: Sequence[Mapping[str, Any]], steps: Sequence[Mapping[str, Any]],
    claims: Sequence[Mapping[str, Any]], figs: Sequence[Mapping[str, Any]], runs: Sequence[Mapping[str, Any]],
    ens_rows: Sequence[Mapping[str, Any]], loop_rows: Sequence[Mapping[str, Any]], map_info: Mapping[str, Any] | None,
    scenarios: Mapping[str, Any], where: str, tables: Mapping[tuple[str, str], Any], extra: Sequence[str] = (),
    vertices: Mapping[tuple[str, str], Any] | None = None, fair: Sequence[Mapping[str, Any]] = (),
) -> list[str]:  # fmt: skip
    n = len(plan.seeds)
    levels = " / ".join(f"±{100 * v:g} %" for v in sorted({e.scenario.uncertainty.level for e in tables.values()}))
    seeds = f"{plan.seeds[0]}..{plan.seeds[-1]}" if n > 1 else str(plan.seeds[0]) if n else "none"
    verdicts = [r["verdict"] for r in claims]
    blocks = _headline(plan, claims, fair)
    blocks += [
        "<h2>How to read this report</h2><ul>"
        f"<li>Every verdict is computed over {n} seeded runs per scenario and controller (seeds {seeds}, the same "
        f"seeds for both controllers of a configuration: the runs are paired; random parametric uncertainty of "
        f"{levels} drawn per seed, the scenarios' wind and encoder noise), never from one run"
        + ("; the verdicts at the vertices over every vertex of the box (below)" if vertices else "")
        + ".</li>"
        f"<li>Comparative claims: median of the paired differences RIC-ISMC − DOB-SMC per axis, its 95 % bootstrap "
        f"interval and a margin of {100 * plan.margin_rel:g} % of the DOB-SMC's median (plus one encoder count for "
        "angle metrics): <b>yes</b> = the whole interval below −margin (RIC-ISMC lower), <b>no</b> = above +margin, "
        "<b>tie</b> = inside ±margin, <b>inconclusive</b> = straddles a margin (more seeds would decide). A run "
        "that did not finish counts as +inf (worse than any finished run), so do NaN metrics; the 'failed' count "
        "says how many pairs had one. Each axis is judged on its own.</li>"
        "<li>The ballast claims use the window after the ballast move (columns after_ballast.*), on the "
        "uncertain plant (paper-ballast-robust), not the controllers' own nominal model.</li>"
        f"<li>Absolute claim ('excellent tracking over the entire range, robust stability'), per controller and "
        f"axis: fraction of seeds finishing without stop contact and with every step segment settled within "
        f"{SETTLE_DEG:g} deg, Wilson 95 % interval; yes when the interval lies at or above {100 * ROBUST_TARGET:g} %, "
        "no when below. The stop flag is one per run (the kernel does not tell the axes apart).</li>"
        + (_VERTEX_HOW if vertices else "")
        + f"<li>Logs: detailed runs every {plan.log_every} periods, zoom logs at the full rate, ensemble logs at "
        f"{plan.band_hz:g} Hz; metrics always use every period. Durations scaled by {plan.duration_scale:g}. Built "
        f"from the files alone ({where}/{PLAN_FILE}); `ricsmc report` rebuilds it.</li>"
        f"<li>{len(verdicts)} claim rows in all (claims.csv); the counts are per configuration, never pooled: a "
        "paper-literal configuration and a tuned one answer different questions.</li></ul>",
    ]
    for sec in plan.sections:
        sec_claims = [r for r in claims if r["section"] == sec.name]
        blocks.append(f"<h2 id='{H.esc(sec.name)}'>{H.esc(sec.title)}</h2>")
        items = [f"Configurations: {'; '.join(f'{k}: {v[0]} vs {v[1]}' for k, v in sec.configs.items())}.",
                 f"Scenarios: {', '.join(sec.scenarios)}; Figs. 8-9 and the sim claims from {sec.sim}"
                 + (f", Figs. 10-12 and the ballast claims from {sec.ballast}" if sec.ballast else "") + ".",
                 *sec.notes]  # fmt: skip
        blocks.append("<ul>" + "".join(f"<li>{H.esc(i)}</li>" for i in items) + "</ul>")
        blocks.append("<h3>Claims over seeds</h3>")
        for cfg in sec.configs:  # one table per configuration, its counts as its caption
            part = [r for r in sec_claims if r["configuration"] == cfg]
            comparative = [r for r in part if r["key"] not in _ABSOLUTE]
            line = f"<h4>{H.esc(cfg)}: {H.esc(_verdict_counts(comparative))}</h4>"
            for caveat in _caveats(part):
                line += f"<p class='note'>{H.esc(caveat)}</p>"
            blocks += [line, H.claims_table(comparative)]
        blocks.append("<h3>Absolute claim: tracking over the range, robust stability</h3>")
        blocks.append(H.claims_table([r for r in sec_claims if r["key"] == "robust"]))
        blocks += _vertex_claim_blocks([r for r in sec_claims if r["key"] == "robust_vertices"])
        blocks.append("<h3>Seeded ensembles</h3>")
        blocks.append(_ensembles_table([r for r in ens_rows if r["scenario"] in sec.ensembles]))
        blocks += _box_blocks(sec, vertices, fair, out)
        for cfg, pair in sec.configs.items():
            blocks.append(f"<h3>{H.esc(cfg)}: {H.esc(pair[0])} vs {H.esc(pair[1])}</h3>")
            for f in figs:
                if f.get("section") == sec.name and f.get("configuration") == cfg:
                    blocks.append(H.figure(f["file"], f["title"], f["caption"], out))
            for s in dict.fromkeys((sec.sim, *sec.scenarios)):
                blocks.append(H.details(f"Per-step response, {s} (overshoot, settling time, steady-state error)",
                                        _steps_table(steps, s, pair)))  # fmt: skip
        if loop_rows:
            blocks.append(
                "<h3>Loop margins (loops.json)</h3><p class='note'>loop_analysis of every controller: "
                "nominal plant, switching term left out, each loop broken at its plant input with the "
                "other closed; GM ∞ where the phase never crosses −180° above the crossover.</p>"
            )
            blocks.append(_loops_table([r for r in loop_rows if r["section"] == sec.name], sec.controllers))
        if map_info is not None and sec.profile == DEFAULT_PROFILE:  # the map is of the paper's rig
            blocks.append(f"<h3>{H.esc(map_info['title'])}</h3><p>{H.esc(map_info['paragraph'])}</p>")
            for f in map_info["files"]:
                blocks.append(H.figure(f, f"Map: {f}", "From ricsmc.analysis.paper_map (map/ of the study; "
                                       f"{'quick' if plan.map_quick else 'full'} grids).", out))  # fmt: skip
    blocks += extra  # e.g. the literature baselines (ricsmc.report.literature)
    blocks += [
        "<h2>Metrics of the detailed runs</h2><p class='note'>At each scenario's own seed (paper-sim and "
        "paper-ballast-robust: the named worst case of the uncertainty). The columns that fit a screen, angles in "
        "deg, fractions in %; every metric in SI units is in metrics.csv, per step in steps.csv.</p>",
        H.metrics_table(rows),
        "<h2>Runs</h2>",
        H.runs_table(runs),
        H.scenarios_block(scenarios),
    ]
    return blocks


def _claim_names(rows: Sequence[Mapping[str, Any]]) -> str:
    names = dict.fromkeys(f"{r['metric']} {r['axis']} ({r['scenario']})" for r in rows)
    return ", ".join(names) if names else "none"


def _headline(plan: StudyPlan, claims: Sequence[Mapping[str, Any]], fair: Sequence[Mapping[str, Any]]) -> list[str]:
    """The first screen: per section and configuration, what the RIC-ISMC wins and loses against the DOB-SMC
    over the seeds, whether each law tracks (the absolute claim, over draws and at the vertices), and where the
    baseline is the more robust one at the worst vertex. The method follows it."""
    e = H.esc
    items = []
    for sec in plan.sections:
        for cfg, (ric, dob) in sec.configs.items():
            part = [r for r in claims if r["section"] == sec.name and r["configuration"] == cfg]
            comp = [r for r in part if r["key"] not in _ABSOLUTE]
            won = [r for r in comp if r["verdict"] == "yes"]
            lost = [r for r in comp if r["verdict"] == "no"]
            text = (
                f"<b>{e(sec.title)}, {e(cfg)}</b> ({e(ric)} vs {e(dob)}; {e(_verdict_counts(comp))}): the "
                f"RIC-ISMC is better on {e(_claim_names(won))}; the DOB-SMC on {e(_claim_names(lost))}."
            )
            tracks = []
            shares: dict[str, dict[str, list[str]]] = {}
            for r in part:
                if r["key"] == "robust":
                    who = ric if "RIC-ISMC" in str(r["claim"]) else dob
                    share = float(r["median_ric"] if "RIC-ISMC" in str(r["claim"]) else r["median_dob"])
                    shares.setdefault(str(r["scenario"]), {}).setdefault(who, []).append(
                        f"{r['axis']} {100 * share:.0f} %"
                    )
            for scen, by in shares.items():
                per_law = ", ".join(f"{w} {' '.join(v)}" for w, v in by.items())
                tracks.append(f"tracks on the seeds of {scen}: {per_law}")
            for r in part:
                if r["key"] == "robust_vertices":
                    n = int(r["n"])
                    tracks.append(f"at the vertices {ric} tracks {r['axis']} on {int(r['n_track_ric'])} / {n}, "
                                  f"{dob} on {int(r['n_track_dob'])} / {n}")  # fmt: skip
            if tracks:
                text += " " + e("; ".join(tracks)) + "."
            rows = [r for r in fair if r["section"] == sec.name and r["configuration"] == cfg]
            if rows:
                text += " " + " ".join(e(t) for t in fair_summary(rows, ric, dob))
            items.append(f"<li>{text}</li>")
    if not items:
        return []
    return ["<h2 id='headline'>The result</h2><ul class='headline'>" + "".join(items) + "</ul>"]


def _vertex_claim_blocks(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The absolute claim at the vertices (claim rows ``robust_vertices``): per configuration and axis how many
    vertices each law tracks on and its worst vertex, and the verdict (yes only on every vertex)."""
    if not rows:
        return []
    head = ["configuration", "scenario", "axis", "RIC-ISMC tracks on", "its worst vertex", "DOB-SMC tracks on",
            "its worst vertex", "verdict (RIC-ISMC on every vertex)"]  # fmt: skip
    body = []
    for r in rows:
        n = int(r["n"])
        body.append([str(r["configuration"]), str(r["scenario"]), str(r["axis"]),
                     H.Cell(f"{int(r['n_track_ric'])} / {n}", "yes" if int(r["n_track_ric"]) == n else "no"),
                     H.Cell(f"<code>{H.esc(r['worst_vertex_ric'])}</code>", "text"),
                     H.Cell(f"{int(r['n_track_dob'])} / {n}", "yes" if int(r["n_track_dob"]) == n else "no"),
                     H.Cell(f"<code>{H.esc(r['worst_vertex_dob'])}</code>", "text"),
                     H.Cell(H.esc(str(r["verdict"])), f"text {H.esc(str(r['verdict']))}")])  # fmt: skip
    window = H.esc(str(rows[0]["window"]).split(";")[1].strip()) if ";" in str(rows[0]["window"]) else ""
    return [
        "<h4>At the vertices of the uncertainty box (the worst case)</h4><p class='note'>The same rule on every "
        f"vertex of the box ({window}): a vertex counts when its run finishes without stop contact and every "
        "segment settles; the claim holds only when the RIC-ISMC tracks on every vertex (the DOB-SMC beside it). "
        "The fractions over seeds above come from random interior draws and cannot show the worst case.</p>",
        H.table(head, body),
    ]


_AGREE_CLASS = {"yes": "yes", "no": "no"}
_WHO = {"yes": ("RIC-ISMC", "yes"), "no": ("DOB-SMC (baseline)", "no"), "tie": ("tie", "tie"),
        "inconclusive": ("inconclusive", "inconclusive")}  # fmt: skip


def _vertex_files(scenario: str, controller: str) -> str:
    """Stem of the vertex map files of one vertex ensemble: ``vertices_{scenario}__{controller}``."""
    return re.sub(r"[^\w.-]", "_", f"vertices_{scenario}__{controller}")


def _box_blocks(sec: Section, vmaps: Mapping[tuple[str, str], Any] | None, fair: Sequence[Mapping[str, Any]],
                out: Path) -> list[str]:  # fmt: skip
    """The section "Robustness over the uncertainty box" of ``sec``: per configuration with vertex ensembles, the
    targets met per vertex and the worst vertex of each law, the fair verdicts, the vertex map (failing vertices,
    the full map collapsed)."""
    from .vertices import RULE, grid_html

    configs = vertex_configs(vmaps or {}, sec)
    if not vmaps or not configs:
        return []
    e = H.esc
    blocks = ["<h3>Robustness over the uncertainty box</h3>"]
    for cfg, ric, dob in configs:
        maps = {c: vmaps[(sec.sim, c)] for c in (ric, dob)}
        m = maps[ric]
        blocks.append(
            f"<p><b>{e(cfg)}</b>: {e(ric)} vs {e(dob)} on every one of the {m.n_rows} vertices of the "
            f"±{100 * m.level:g} % box over {e(', '.join(m.params))} (the other parameters nominal), on {e(sec.sim)} "
            f"with {m.n_seeds} noise seed(s) per vertex (the scenario's seed). A vertex label is the signs of "
            f"{e(' '.join(m.params))} in that order (+: nominal × {1 + m.level:g}, −: nominal × {1 - m.level:g}). "
            "Robust performance is judged at the worst case, and the worst case of a box lies first at its "
            "vertices; the random draws above probe its interior.</p>"
            f"<p class='note'>{e(RULE)}</p>"
        )
        head = ["target"]
        for c in (ric, dob):
            head += [f"{c}: vertices meeting it", "worst vertex", "its value"]
        body: list[list[Any]] = []
        cells: list[Any] = ["every judged target"]
        for vm in maps.values():
            ok = vm.n_rows - vm.n_failing
            cells += [H.Cell(f"{ok} / {vm.n_rows}", "yes" if ok == vm.n_rows else "no"), "", ""]
        body.append(cells)
        for k, tr in enumerate(m.results):
            cells = [tr.target.title]
            for vm in maps.values():
                t = vm.results[k]
                if t.target.judged:
                    ok = vm.n_rows - len(t.failing)
                    meet = H.Cell(f"{ok} / {vm.n_rows}", "yes" if ok == vm.n_rows else "no")
                else:
                    meet = H.Cell("not judged", "tie")
                w = t.worst_row
                label = str(vm.rows[w]["label"]) if w >= 0 else ""
                cells += [meet, H.Cell(f"<code>{e(label)}</code>" + (" (did not finish)" if w >= 0 and
                                                                     vm.rows[w]["not_finished"] else ""), "text"),
                          t.worst_value()]  # fmt: skip
            body.append(cells)
        blocks += ["<h4>Targets met per vertex, and the worst vertex of each metric</h4>", H.table(head, body)]
        rows = [r for r in fair if r["section"] == sec.name and r["configuration"] == cfg]
        blocks.append("<h4>Fair verdicts: the worst vertex beside the median over the random draws</h4>")
        blocks.append("<p>" + " ".join(f"<b>{e(t)}</b>" for t in fair_summary(rows, ric, dob)) + "</p>")
        fhead = ["metric", "axis", f"{ric}: worst vertex", "value", "median of the draws", f"{dob}: worst vertex",
                 "value", "median of the draws", "margin ±", "more robust at the worst vertex",
                 "median verdict (draws)", "agree"]  # fmt: skip
        fbody = []
        for r in rows:
            unit = str(r["unit"])
            du = H.display_unit(unit)
            w_text, w_cls = _WHO[str(r["worst_verdict"])]
            m_text, m_cls = _WHO[str(r["median_verdict"])]
            agree = str(r["agree"])
            fbody.append([f"{r['metric']} [{du}]" if du else str(r["metric"]), str(r["axis"]),
                          H.Cell(f"<code>{e(r['vertex_ric'])}</code>", "text"),
                          H.display_value(r["worst_ric"], unit), H.display_value(r["median_ric"], unit),
                          H.Cell(f"<code>{e(r['vertex_dob'])}</code>", "text"),
                          H.display_value(r["worst_dob"], unit), H.display_value(r["median_dob"], unit),
                          H.display_value(r["margin"], unit), H.Cell(e(w_text), f"text {w_cls}"),
                          H.Cell(e(m_text), f"text {m_cls}"),
                          H.Cell(e(agree), "text " + _AGREE_CLASS.get(agree, "inconclusive"))])  # fmt: skip
        blocks.append(H.table(fhead, fbody))
        blocks.append("<ul>" + "".join(f"<li>{e(r['sentence'])}</li>" for r in rows) + "</ul>")
        blocks.append(
            "<p class='note'>Worst vertex: the worst value over the vertices (the largest; the smallest time in "
            "band; a vertex whose run did not finish is the worst of all, ∞), compared with the margin of the "
            "comparisons (a share of the DOB-SMC's worst value, plus one encoder count for max |e|): RIC-ISMC or "
            "DOB-SMC when one is better by more than the margin, else tie. Median verdict: the paired comparison "
            "over the random draws, as the comparative claims. fair_verdicts.csv holds every row.</p>"
        )
        blocks.append("<h4>Vertex map</h4>")
        for c, vm in maps.items():
            failing = [i for i, ok in enumerate(vm.passed) if not ok]
            stem = _vertex_files(sec.sim, c)
            links = f"<a href='{e(stem)}.html'>{e(stem)}.html</a>, <a href='{e(stem)}.csv'>.csv</a>"
            blocks.append(
                f"<p><b>{e(c)}</b>: {len(failing)} of {vm.n_rows} vertices fail a judged target ({links}).</p>"
            )
            if failing:
                grid = grid_html(vm, failing)
                blocks.append(grid if len(failing) <= 16 else H.details(f"{c}: the {len(failing)} failing vertices",
                                                                         grid))  # fmt: skip
            blocks.append(H.details(f"{c}: the full vertex map ({vm.n_rows} vertices)", grid_html(vm)))
    return blocks


def _caveats(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """Per scenario and axis where neither controller tracks on most seeds (absolute claim below 50 % for both):
    a note that the comparisons there rank runs that do not track (the verdicts stand as computed)."""
    out = []
    robust = [r for r in rows if r["key"] == "robust"]
    for scenario in dict.fromkeys(r["scenario"] for r in robust):
        for axis in ("psi", "phi"):
            p = [float(r["median_ric"] if "RIC-ISMC" in str(r["claim"]) else r["median_dob"]) for r in robust
                 if r["scenario"] == scenario and r["axis"] == axis]  # fmt: skip
            if len(p) == 2 and max(p) < 0.5:
                out.append(f"{scenario}, {axis}: neither controller tracks on most seeds (RIC-ISMC {100 * p[0]:.0f} %, "
                           f"DOB-SMC {100 * p[1]:.0f} %); its comparisons rank runs that do not track.")  # fmt: skip
    return out


def _ensembles_table(rows: Sequence[Mapping[str, Any]]) -> str:
    head = ["scenario", "controller", "runs", "not finished", "degraded", "IAE psi median [deg·s]",
            "IAE phi median [deg·s]", "max|e| psi p95 [deg]", "max|e| phi p95 [deg]", "wall [s]"]  # fmt: skip
    body = []
    for r in rows:
        nf = int(r["not_finished"])
        body.append([r["scenario"], r["controller"], r["n_runs"], H.Cell(str(nf), "no" if nf else ""), r["degraded"],
                     *(math.degrees(r.get(k, math.nan)) for k in ("iae.psi.median", "iae.phi.median",
                                                                  "max_abs_error.psi.p95", "max_abs_error.phi.p95")),
                     r["wall_time"]])  # fmt: skip
    return H.table(head, body)


# ------------------------------------------------------------------------------------------------ entry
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
    from .._version import __version__

    note = log or (lambda _msg: None)
    notify = progress or (lambda _msg: None)
    plan, files = find_inputs(source)
    if plan is None:
        return _generic(files, Path(out_dir), note, notify)
    root = _plan_root(source)
    results, paths = _read_study(plan, root, files)  # every input checked before anything is written
    tables = {(e.scenario, e.controller): load_ensemble(root / e.table, e.scenario, e.controller, plan.seeds)
              for e in plan.ensembles if not is_vertex_entry(e)}  # fmt: skip
    vertices = {(e.scenario, e.controller): load_vertex_ensemble(root / e.table, e.scenario, e.controller)
                for e in plan.ensembles if is_vertex_entry(e)}  # fmt: skip
    loops = _read_loops(root / plan.loops) if plan.loops else None
    baselines = read_baselines(root)  # None for a study without the literature baselines
    map_json = (root / plan.map_dir / "paper_map.json") if plan.map_dir else None
    bands = {(e.scenario, e.controller): error_bands(tables[(e.scenario, e.controller)], root / e.logs)
             for e in plan.ensembles if not is_vertex_entry(e)}  # fmt: skip
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    where = _rel(root, out)
    note(f"report from {len(files)} logs, {len(tables)} ensembles and {len(vertices)} vertex ensembles in {where} "
         f"({PLAN_FILE})")  # fmt: skip
    rows: list[dict[str, Any]] = []
    runs: list[dict[str, Any]] = []
    for key, r in results.items():
        if key[2] == "detail":
            rows += compute_metrics(r)
        runs.append({"scenario": key[0], "controller": key[1], "kind": key[2], "status": r.status,
                     "message": r.message, "log": _rel(paths[key], out)})  # fmt: skip
    metrics_csv = write_metrics_csv(out / "metrics.csv", rows)
    steps = _step_rows(results)
    _write_csv(out / "steps.csv", steps, ("scenario", "controller", "axis", "step", "t_step", "level", "size",
                                          *STEP_KEYS))  # fmt: skip
    note(f"metrics written: {metrics_csv.name} ({len(rows)} rows), steps.csv ({len(steps)} rows)")
    try:
        claims = evaluate_claims(tables, plan.sections, plan.margin_rel, vertices=vertices)
        fair = [r for sec in plan.sections for r in fair_rows(vertices, tables, sec, plan.margin_rel)]
    except ValueError as exc:
        raise LogError(f"{root / PLAN_FILE}: {exc}") from None
    claims_csv = _write_csv(out / "claims.csv", [{k: c[k] for k in CLAIM_COLUMNS} for c in claims], CLAIM_COLUMNS)
    for c in claims:
        note(f"claim {c['verdict']}: [{c['configuration']}] {c['claim']} / {c['scenario']} {c['metric']} {c['axis']}")
    ens_rows = _ensemble_rows(tables)
    _write_csv(out / "ensembles.csv", ens_rows)
    loop_rows = _loop_rows(loops)
    if loops is not None:
        _write_csv(out / "loops.csv", loop_rows)
    vmaps = _write_vertex_maps(vertices, out)
    if vertices:
        _write_csv(out / "fair_verdicts.csv", [{k: r[k] for k in FAIR_COLUMNS} for r in fair], FAIR_COLUMNS)
        note(f"vertex maps written: {len(vmaps)}, fair_verdicts.csv ({len(fair)} rows)")
    figs: list[dict[str, Any]] = []
    for i, sec in enumerate(plan.sections):
        prefix = "" if i == 0 else f"{sec.name}_"
        figs += _section_figures(sec, prefix, plan, results, tables, bands, loops, claims, out)
    map_info = None
    if map_json is not None:
        map_info = _copy_map(map_json, out)
    note(f"figures written: {len(figs)}")
    notify("figures written")
    scenarios: dict[str, Any] = {}
    for (s, _c, _k), r in results.items():
        scenarios.setdefault(s, r.scenario.to_dict())
    detail = {(s, c): r for (s, c, k), r in results.items() if k == "detail"}
    zoom = {(s, c): r for (s, c, k), r in results.items() if k == "zoom"}
    extra = baselines_blocks(baselines, out) if baselines else []
    if baselines:
        note(f"baselines written: {', '.join(csv_name(b.section) for b in baselines)}")
    blocks = _study_page(plan, out, rows, steps, claims, figs, runs, ens_rows, loop_rows, map_info, scenarios, where,
                         tables, extra, vmaps, fair)  # fmt: skip
    meta = {"version": __version__, "created": time.strftime("%Y-%m-%d %H:%M:%S")}
    report = H.write_page(out / "report.html", plan.title, blocks, meta)
    note(f"report written: {report.name}")
    notify("report written")
    return ReportOutput(out, plan, files, detail, rows, claims, figs, runs, metrics_csv, claims_csv, report, zoom,
                        tables, baselines or [], vertices, fair)  # fmt: skip


def _write_vertex_maps(vertices: Mapping[tuple[str, str], Any], out: Path) -> dict[tuple[str, str], Any]:
    """The vertex map of every vertex ensemble (its profile's targets), written as ``vertices_{scenario}__
    {controller}.csv`` and ``.html`` next to the report; (scenario, controller) -> VertexMap."""
    from .vertices import csv_text, map_rows, render_html, vertex_map

    vmaps = {}
    for (s, c), ens in vertices.items():
        vm = vmaps[(s, c)] = vertex_map(ens)
        stem = _vertex_files(s, c)
        (out / f"{stem}.csv").write_text(csv_text(map_rows(vm)), encoding="utf-8")
        (out / f"{stem}.html").write_text(render_html(vm), encoding="utf-8")
    return vmaps


def _plan_root(source: Any) -> Path:
    root = Path(source)
    return root / "logs" if (root / "logs" / PLAN_FILE).is_file() else root


def _read_loops(path: Path) -> dict[str, Any]:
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


def _copy_map(map_json: Path, out: Path) -> dict[str, Any]:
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


def _generic(files: list[Path], out: Path, note: Callable[[str], Any], notify: Callable[[str], Any]) -> ReportOutput:
    from .._version import __version__

    results, paths = _read_generic(files)
    out.mkdir(parents=True, exist_ok=True)
    where = _rel(files[0].parent, out)
    note(f"report from {len(files)} logs in {where}")
    rows: list[dict[str, Any]] = []
    runs: list[dict[str, Any]] = []
    for key, r in results.items():
        rows += compute_metrics(r)
        runs.append({"scenario": key[0], "controller": key[1], "kind": "log", "status": r.status,
                     "message": r.message, "log": _rel(paths[key], out)})  # fmt: skip
    metrics_csv = write_metrics_csv(out / "metrics.csv", rows)
    figs = _generic_figures(results, out)
    notify("figures written")
    every = ", ".join(sorted({str(r.log_every) for r in results.values()}, key=int))
    scenarios: dict[str, Any] = {}
    for (s, _), r in results.items():
        scenarios.setdefault(s, r.scenario.to_dict())
    meta = {
        "title": f"ricsmc report: {len(results)} runs",
        "version": __version__,
        "created": time.strftime("%Y-%m-%d %H:%M:%S"),
        "notes": [
            f"No study plan ({PLAN_FILE}): a generic report of every log, grouped by scenario; no claims.",
            f"Logs are decimated by {every}; metrics use every sample.",
            f"Built from the logs alone ({where}/*.parquet).",
        ],
        "runs": runs,
        "scenarios": scenarios,
    }
    report = H.write_report(out / "report.html", rows, figs, [], meta)
    notify("report written")
    return ReportOutput(out, None, files, results, rows, [], figs, runs, metrics_csv, None, report)
