"""The study's tables: rows for the CSVs (steps, ensembles, loop margins) and the :class:`~ricsmc.report.html.Table`
records the page shows (per-step response, ensembles, loop margins, the absolute claim at the vertices)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..sim.result import SimResult
from . import html as H

__all__ = ["ABSOLUTE", "step_rows", "ensemble_rows", "loop_rows", "steps_table", "loops_table", "ensembles_table",
           "vertex_claim_table", "verdict_counts"]  # fmt: skip

ABSOLUTE = ("robust", "robust_vertices")  # claim keys of the absolute claim (on draws, at the vertices)


def step_rows(results: Mapping[tuple[str, str, str], SimResult]) -> list[dict[str, Any]]:
    """The per-step rows of every detailed run (steps.csv)."""
    rows = []
    for (_s, _c, kind), r in results.items():
        if kind == "detail":
            rows += [dict(row) for row in r.step_metrics]
    return rows


def ensemble_rows(tables: Mapping[tuple[str, str], Any]) -> list[dict[str, Any]]:
    """Per ensemble: runs, failures, medians and p95 of the verdict metrics (ensembles.csv)."""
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


def loop_rows(loops: Mapping[str, Any] | None) -> list[dict[str, Any]]:
    """Loop margins per controller, elevation and axis (loops.csv)."""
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


def steps_table(steps: Sequence[Mapping[str, Any]], scenario: str, pair: Sequence[str]) -> H.Table:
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


def loops_table(rows: Sequence[Mapping[str, Any]], controllers: Sequence[str]) -> H.Table:
    """The loop margins of ``controllers``: PM, GM in dB, crossovers, closed-loop stability."""
    head = ["controller", "psi [deg]", "axis", "PM [deg]", "GM [dB]", "crossover [rad/s]", "phase crossover [rad/s]",
            "closed loop"]  # fmt: skip
    body = []
    for r in rows:
        if r["controller"] not in controllers:
            continue
        if r.get("error"):
            body.append([r["controller"], r["psi_deg"], "", H.Cell(r["error"], "text"), "", "", "", ""])
            continue
        gm = float(r["gain_margin"])
        gm_db = 20 * math.log10(gm) if gm > 0 and math.isfinite(gm) else (math.inf if gm == math.inf else math.nan)
        stable = bool(r["stable"])
        body.append([r["controller"], r["psi_deg"], r["axis"], float(r["phase_margin_deg"]), gm_db,
                     float(r["crossover_rad_s"]), float(r["phase_crossover_rad_s"]),
                     H.Cell(f"{'stable' if stable else 'unstable'} (|z| max {float(r['closed_loop_radius']):.6f})",
                            "text " + ("yes" if stable else "no"))])  # fmt: skip
    return H.table(head, body)


def ensembles_table(rows: Sequence[Mapping[str, Any]]) -> H.Table:
    """The seeded ensembles: runs, failures, median IAE, p95 of max|e|, wall time."""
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


def vertex_claim_table(rows: Sequence[Mapping[str, Any]]) -> H.Table:
    """The absolute claim at the vertices (claim rows ``robust_vertices``): per configuration and axis how many
    vertices each law tracks on and its worst vertex, and the verdict (yes only on every vertex)."""
    head = ["configuration", "scenario", "axis", "RIC-ISMC tracks on", "its worst vertex", "DOB-SMC tracks on",
            "its worst vertex", "verdict (RIC-ISMC on every vertex)"]  # fmt: skip
    body = []
    for r in rows:
        n = int(r["n"])
        body.append([str(r["configuration"]), str(r["scenario"]), str(r["axis"]),
                     H.Cell(f"{int(r['n_track_ric'])} / {n}", "yes" if int(r["n_track_ric"]) == n else "no"),
                     H.Cell(r["worst_vertex_ric"], "text", code=True),
                     H.Cell(f"{int(r['n_track_dob'])} / {n}", "yes" if int(r["n_track_dob"]) == n else "no"),
                     H.Cell(r["worst_vertex_dob"], "text", code=True),
                     H.Cell(str(r["verdict"]), f"text {r['verdict']}")])  # fmt: skip
    return H.table(head, body)


def verdict_counts(rows: Sequence[Mapping[str, Any]]) -> str:
    """'yes 3, no 1, ...' over ``rows``, 'none' without rows."""
    counts: dict[str, int] = {}
    for r in rows:
        counts[str(r["verdict"])] = counts.get(str(r["verdict"]), 0) + 1
    return ", ".join(f"{v} {counts[v]}" for v in ("yes", "no", "tie", "inconclusive") if v in counts) or "none"
