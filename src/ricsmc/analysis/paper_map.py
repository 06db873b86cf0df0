"""Why the paper's gains fail on the CE 150 twin, as a map over the motor time constants.

Law (50) with the paper's gains (preset ``ric-ismc``: Λ = diag(3.5, 5.5), λ1 = diag(0.4, 0.7), λ2 = diag(4, 4),
k = 0, sgn) on the twin with the S1 motors (T1 = 0.3 s, T2 = 0.25 s) limit-cycles. Three views of the same
question, per axis (elevation: T1; azimuth: T2), each on the plant the scenario builds:

1. **Small signal** (:func:`small_signal_map`): phase margin, gain margin and the largest closed-loop pole of
   the linear part (λ2 = 0) from :func:`ricsmc.synthesis.design.loop_margins`, over (T, λ2) and (T, Λ); λ2
   does not enter it.
2. **The relay** (:mod:`ricsmc.analysis.relay`, ideal-relay describing function, with the trim load ``τ0``
   as a bias): ``A = 4 η2 |G(jω0)|/π`` at the −180° crossing of ``G = σ/τ_v``. On the elevation the trim
   torque ``τ0 = τ_g cos ψ`` exceeds ``η2 = a_n λ2`` whenever ``λ2 < τ0/a_n`` (8.2 rad/s² at 20°): σ then sits at
   ``σ̄ = (η2 − τ0)/η1`` (≈ −10.6 rad/s at 20° for the paper's gains), the relay never switches and (50) is a
   linear PD + RIC law with a constant offset. The twin's relay cycle is bounded by the actuator's authority:
   :mod:`ricsmc.analysis.harmonic` balances the harmonic through the whole nonlinear chain (saturation, rotor
   curve, friction).
3. **Nonlinear runs** (:func:`run_point`): the ``nominal`` scenario shortened (steps 0 → 20° elevation and
   0 → 60° azimuth at t = 1 s, no noise, no uncertainty) with the ``ric-ismc`` preset, only ``plant.T1`` /
   ``plant.T2`` (and the swept gain of the swept axis) overridden; each run is classified (:func:`classify`).

While one axis is swept, the other motor is held at a tenth of its S1 value (``OTHER_T``) so that the other
axis tracks and its coupling torques stay small; the *diagonal* runs scale both motors together with the
paper's gains unchanged. :func:`paper_map` writes the figures (:mod:`ricsmc.analysis.figures`), the CSVs and
a summary (``ricsmc map``); :func:`map_section` is the hook for the study report.

The pieces: :mod:`._map_loops` (the loops, the relay prediction, the small-signal maps), :mod:`._map_runs` (the
nonlinear runs and their classes); this module holds the whole map: its grids, its answer and its files.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._map_loops import (
    _IDX,
    AXES,
    OTHER_T,
    PHI_STEP_DEG,
    PRESET,
    PSI_HOLD_DEG,
    S1_T,
    TRACK_DEG,
    RelayPrediction,
    SmallSignalMap,
    _preset,
    axis_loop,
    lag_phase_deg,
    margins,
    phase_budget,
    relay_prediction,
    small_signal_map,
    threshold_T,
)
from ._map_loops import HALF_PI as HALF_PI
from ._map_loops import RIG_PARAMS as RIG_PARAMS
from ._map_loops import STEP_TIME as STEP_TIME
from ._map_loops import STOP_TOL as STOP_TOL
from ._map_runs import RunPoint, _diagonal_runs, classify, map_scenario, measure_oscillation, run_point

__all__ = [
    "AXES", "PRESET", "OTHER_T", "TRACK_DEG", "S1_T", "PSI_HOLD_DEG", "PHI_STEP_DEG",
    "axis_loop", "lag_phase_deg", "phase_budget", "margins", "relay_prediction", "RelayPrediction",
    "SmallSignalMap", "small_signal_map", "map_scenario", "measure_oscillation", "classify", "RunPoint",
    "run_point", "MapGrids", "MapResult", "paper_map", "map_section", "threshold_T", "answer",
]  # fmt: skip


@dataclass(frozen=True)
class MapGrids:
    """Grids of one map run (``quick`` is the CI-scale one)."""

    T: tuple[float, ...]  # s, small-signal grid
    lambda2: tuple[float, ...]  # rad/s^2
    Lambda: tuple[float, ...]  # 1/s
    run_T: tuple[float, ...]  # s, nonlinear runs
    run_lambda2: tuple[float, ...]
    run_Lambda: tuple[float, ...]
    diagonal: tuple[float, ...]  # factors k on both S1 motors
    duration: float  # s per run
    harmonic: bool  # twin harmonic balance at the paper-gain runs

    @classmethod
    def default(cls) -> MapGrids:
        return cls(
            T=tuple(np.geomspace(0.02, 0.5, 22)), lambda2=tuple(np.linspace(0.0, 12.0, 25)),
            Lambda=tuple(np.geomspace(0.5, 8.0, 17)), run_T=(0.02, 0.03, 0.05, 0.08, 0.12, 0.2, 0.3, 0.5),
            run_lambda2=(0.0, 2.0, 4.0, 10.0), run_Lambda=(1.0, 2.0, 3.5, 5.5),
            diagonal=(1.0, 0.5, 0.3, 0.2, 0.1), duration=16.0, harmonic=True,
        )  # fmt: skip

    @classmethod
    def quick(cls) -> MapGrids:
        return cls(
            T=tuple(np.geomspace(0.02, 0.5, 7)), lambda2=(0.0, 4.0, 8.0, 12.0), Lambda=(0.5, 2.0, 3.5, 8.0),
            run_T=(0.03, 0.3), run_lambda2=(4.0,), run_Lambda=(), diagonal=(1.0, 0.1), duration=16.0,
            harmonic=False,
        )  # fmt: skip


@dataclass
class MapResult:
    """Everything :func:`paper_map` computed and wrote."""

    maps: dict[tuple[str, str], SmallSignalMap]
    runs: list[RunPoint]
    diagonal: list[dict[str, Any]]
    answer: dict[str, Any]
    paragraph: str
    files: dict[str, Path] = field(default_factory=dict)


def _paper_value(axis: str, key: str) -> float:
    return float(getattr(_preset(), key)[_IDX[axis]])


def answer(runs: Sequence[RunPoint], psi_points: Sequence[float] = (-45.0, 0.0, PSI_HOLD_DEG, 45.0)) -> dict[str, Any]:
    """The map's answer per axis: motor time constants for PM = 30° and PM = 0 and what the runs measured.

    Elevation thresholds are taken over the operating points ``psi_points`` (the smallest T is the binding
    one). From the runs at the paper's gains: the largest T that tracks, and (interpolated, log-log) the T at
    which the measured residual oscillation reaches ``TRACK_DEG``.
    """
    out: dict[str, Any] = {}
    for axis in AXES:
        pts = psi_points if axis == "elevation" else (PSI_HOLD_DEG,)
        t30 = {p: threshold_T(axis_loop(axis, psi_deg=p), 30.0) for p in pts}
        t0 = {p: threshold_T(axis_loop(axis, psi_deg=p), 0.0) for p in pts}
        paper = sorted(
            (r for r in runs if r.axis == axis and r.lambda2 == _paper_value(axis, "lambda2")
             and r.Lambda == _paper_value(axis, "Lambda")), key=lambda r: r.T)  # fmt: skip
        tracks = [r.T for r in paper if r.cls == "tracks"]
        fails = [r.T for r in paper if r.cls != "tracks"]
        largest = max((t for t in tracks if not fails or t < min(fails)), default=math.nan)
        amp_T = math.nan
        for a, b in zip(paper[:-1], paper[1:], strict=True):
            if a.cls != "stops" and b.cls != "stops" and a.amplitude_deg <= TRACK_DEG < b.amplitude_deg:
                la, lb = math.log(max(a.amplitude_deg, 1e-6)), math.log(b.amplitude_deg)
                f = (math.log(TRACK_DEG) - la) / (lb - la)
                amp_T = math.exp(math.log(a.T) + f * (math.log(b.T) - math.log(a.T)))
                break
        lp = axis_loop(axis)
        out[axis] = {
            "T_pm30": t30, "T_pm0": t0, "T_pm30_min": min(t30.values()), "T_pm0_min": min(t0.values()),
            "S1_T": S1_T[axis], "S1_pm": margins(lp)["phase_margin_deg"], "budget": phase_budget(lp),
            "largest_tracking_T": largest, "T_amplitude_1deg": amp_T,
            "relay_switch_lambda2": abs(lp.tau0) / lp.a,
            "paper_runs": [asdict(r) for r in paper],
        }  # fmt: skip
    return out


def _fmt(v: float, nd: int = 3) -> str:
    return "n/a" if not (isinstance(v, float | int) and math.isfinite(v)) else f"{v:.{nd}g}"


def _paragraph(ans: dict[str, Any], diagonal: Sequence[dict[str, Any]]) -> str:
    el, az = ans["elevation"], ans["azimuth"]
    b = el["budget"]
    diag = "; ".join(
        f"k = {d['k']:g} (T1 = {d['T1']:.3g} s, T2 = {d['T2']:.3g} s): elevation {d['elevation']}, azimuth "
        f"{d['azimuth']} ({d['azimuth_amplitude_deg']:.2g}°)"
        for d in diagonal
    )
    return (
        f"With the paper's gains the linear part of law (50) crosses over at {b['crossover']:.2f} rad/s on the "
        f"elevation at {PSI_HOLD_DEG:g}°, where the S1 double lag 1/({el['S1_T']:g} s + 1)² costs "
        f"{-b['lag_phase']:.0f}° while the law and body leave {180 + b['rest_phase']:.0f}°: PM = "
        f"{b['phase_margin']:.0f}°. Elevation: PM ≥ 30° needs T1 ≤ {_fmt(el['T_pm30_min'])} s, PM > 0 needs "
        f"T1 ≤ {_fmt(el['T_pm0_min'])} s (worst of ψ = −45°…45°); its relay never switches (a_n λ2 is below the "
        f"trim torque for λ2 < {el['relay_switch_lambda2']:.1f} rad/s²), so no chattering cycle, and the runs "
        f"track up to T1 = {_fmt(el['largest_tracking_T'])} s. Azimuth: PM ≥ 30° needs T2 ≤ "
        f"{_fmt(az['T_pm30_min'])} s, PM > 0 T2 ≤ {_fmt(az['T_pm0_min'])} s; its relay cycle, bounded by the tail's "
        f"authority, stays within {TRACK_DEG:g}° for T2 ≤ {_fmt(az['T_amplitude_1deg'])} s (measured). Both motors "
        f"scaled by k: {diag}."
    )


def _write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as fh:
        if rows:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            for r in rows:
                w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return path


def _json_safe(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _json_safe(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_json_safe(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, np.floating | np.integer | np.bool_):
        return v.item()
    return v


MAP_TITLE = "Why the paper's gains fail: the map over the motor time constants"
MAP_CSV = ("paper_map_grid.csv", "paper_map_runs.csv", "paper_map_diagonal.csv")


def paper_map(out_dir: str | Path, quick: bool = False, progress: Callable[[str], None] | None = None,
              grids: MapGrids | None = None) -> MapResult:  # fmt: skip
    """Compute the map and write ``paper_map.png``, ``paper_map_cycles.png``, ``paper_map_grid.csv``,
    ``paper_map_runs.csv``, ``paper_map_diagonal.csv``, ``paper_map.md`` and ``paper_map.json`` into ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Output folder (created).
    quick : bool, optional
        CI-scale grids (:meth:`MapGrids.quick`) instead of :meth:`MapGrids.default`.
    progress : callable, optional
        Called with a short message after each stage.
    grids : MapGrids, optional
        Explicit grids (override ``quick``).
    """
    from .figures import fig_cycles, fig_paper_map

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    g = grids or (MapGrids.quick() if quick else MapGrids.default())
    note = progress or (lambda _m: None)
    maps: dict[tuple[str, str], SmallSignalMap] = {}
    for axis in AXES:
        base = axis_loop(axis)
        maps[(axis, "lambda2")] = small_signal_map(base, "lambda2", g.T, g.lambda2)
        maps[(axis, "Lambda")] = small_signal_map(base, "Lambda", g.T, g.Lambda)
        note(f"small-signal maps {axis}")
    runs: list[RunPoint] = []
    for axis in AXES:
        l2p, lap = _paper_value(axis, "lambda2"), _paper_value(axis, "Lambda")
        todo = {(T, l2, lap) for T in g.run_T for l2 in g.run_lambda2} | {
            (T, l2p, la) for T in g.run_T for la in g.run_Lambda
        }
        todo |= {(T, l2p, lap) for T in g.run_T}
        for T, l2, la in sorted(todo):
            paper = l2 == l2p and la == lap
            runs.append(run_point(axis, T, l2, la, duration=g.duration, harmonic=g.harmonic and paper))
        note(f"nonlinear runs {axis} ({len(todo)})")
    diagonal = _diagonal_runs(g.diagonal, g.duration)
    note(f"diagonal runs ({len(diagonal)})")
    ans = answer(runs)
    paragraph = _paragraph(ans, diagonal)
    files = {
        "figure": fig_paper_map(maps, runs, out / "paper_map.png"),
        "cycles": fig_cycles(runs, out / "paper_map_cycles.png"),
        "grid_csv": _write_csv(out / "paper_map_grid.csv", [r for m in maps.values() for r in m.rows()]),
        "runs_csv": _write_csv(out / "paper_map_runs.csv", [asdict(r) for r in runs]),
        "diagonal_csv": _write_csv(out / "paper_map_diagonal.csv", diagonal),
    }
    md = out / "paper_map.md"
    md.write_text(_markdown(paragraph, ans, diagonal), encoding="utf-8")
    files["summary"] = md
    summary = {"title": MAP_TITLE, "paragraph": paragraph, "answer": ans, "diagonal": diagonal, "quick": quick,
               "figures": [files["figure"].name, files["cycles"].name], "csv": list(MAP_CSV)}  # fmt: skip
    js = out / "paper_map.json"
    js.write_text(json.dumps(_json_safe(summary), indent=1, ensure_ascii=False), encoding="utf-8")
    files["json"] = js
    note("written")
    return MapResult(maps, runs, diagonal, ans, paragraph, files)


def _markdown(paragraph: str, ans: dict[str, Any], diagonal: Sequence[dict[str, Any]]) -> str:
    lines = ["# Why the paper's gains fail on the twin: the map", "", paragraph, "",
             "| axis | T for PM = 30° [s] | T for PM = 0 [s] | S1 T [s] | S1 PM [deg] | largest T that tracks [s] |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for axis in AXES:
        a = ans[axis]
        lines.append(f"| {axis} | {_fmt(a['T_pm30_min'])} | {_fmt(a['T_pm0_min'])} | {a['S1_T']:g} | "
                     f"{a['S1_pm']:.1f} | {_fmt(a['largest_tracking_T'])} |")  # fmt: skip
    lines += ["", "Runs at the paper's gains (class; measured oscillation vs the describing functions):", "",
              "| axis | T [s] | PM [deg] | class | ss_error [deg] | residual e, half p-p [deg] | fundamental [deg] | "
              "ω [rad/s] | ideal relay ω / fundamental | twin harmonic balance ω / fundamental |",
              "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for axis in AXES:
        for r in ans[axis]["paper_runs"]:
            lines.append(
                f"| {axis} | {r['T']:g} | {r['pm_deg']:.1f} | {r['cls']} | {_fmt(r['ss_error_deg'])} | "
                f"{_fmt(r['amplitude_deg'])} | {_fmt(r['fundamental_deg'])} | {_fmt(r['omega'])} | "
                f"{_fmt(r['df_omega'])} / {_fmt(r['df_error_deg'])}° | {_fmt(r['hb_omega'])} / "
                f"{_fmt(r['hb_error_deg'])}° |"
            )
    lines += ["", "Both motors scaled by k (paper's gains):", "", "| k | T1 [s] | T2 [s] | elevation | azimuth |",
              "|---|---|---|---|---|"]  # fmt: skip
    for d in diagonal:
        lines.append(
            f"| {d['k']:g} | {d['T1']:.3g} | {d['T2']:.3g} | {d['elevation']} ({d['elevation_amplitude_deg']:.2g}°) "
            f"| {d['azimuth']} ({d['azimuth_amplitude_deg']:.2g}°) |"
        )
    return "\n".join(lines) + "\n"


def map_section(out_dir: str | Path, quick: bool = False) -> dict[str, Any]:
    """Run phase of the study's map: :func:`paper_map` into ``out_dir`` unless a finished map is there, then its
    summary ``paper_map.json`` (``title``, ``paragraph``, ``figures`` and ``csv`` file names, ``answer``,
    ``diagonal``), which the report reads (:func:`ricsmc.report.inputs.read_map`)."""
    out = Path(out_dir)
    js = out / "paper_map.json"
    if not js.is_file():
        paper_map(out, quick=quick)
    return dict(json.loads(js.read_text(encoding="utf-8")))
