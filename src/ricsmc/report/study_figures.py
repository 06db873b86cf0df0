"""The report's figures: per section and configuration of a study (Figs. 8-12, the zoom, sigma with its band,
error bands over seeds, Bode plots, the verdicts), or five per scenario for a folder of logs."""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from ..sim.result import SimResult
from . import figures as F
from .inputs import Section, StudyPlan
from .reading import sigma_bands
from .tables import ABSOLUTE

__all__ = ["StudyData", "section_figures", "generic_figures", "CAPTIONS"]

CAPTIONS = {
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

_GENERIC: tuple[tuple[str, str, Callable[..., Path], str | None], ...] = (
    ("elevation", "Elevation psi (user frame, deg) of every run against the reference, with the stops.", F.fig_angles,
     "psi"),
    ("azimuth", "Azimuth phi (deg) of every run against the reference, with the stops.", F.fig_angles, "phi"),
    ("elevation_error", "Elevation tracking error (deg) of every run.", F.fig_errors, "psi"),
    ("azimuth_error", "Azimuth tracking error (deg) of every run.", F.fig_errors, "phi"),
    ("inputs", "Inputs u1, u2, u3 (MU) of every run with the input limits (dotted).", F.fig_inputs, None),
)  # fmt: skip


@dataclass(frozen=True)
class StudyData:
    """What a study's figures are drawn from: the plan, its runs, ensembles, error bands, loops and claims."""

    plan: StudyPlan
    results: Mapping[tuple[str, str, str], SimResult]  # (scenario, controller, kind) -> run
    tables: Mapping[tuple[str, str], Any]  # (scenario, controller) -> seeded ensemble
    bands: Mapping[tuple[str, str], Any]  # (scenario, controller) -> error_bands
    loops: Mapping[str, Any] | None
    claims: Sequence[Mapping[str, Any]]


def _move_of(ens: Any) -> float | None:
    sc = ens.scenario
    b = getattr(sc, "ballast", None)
    if b is None or not sc.profile.has_ballast or not 0.0 <= b.move_time < sc.duration:
        return None
    return float(b.move_time)


def section_figures(sec: Section, prefix: str, data: StudyData, out: Path) -> list[dict[str, Any]]:
    """The figures of one section, per configuration; each ``draw(path, title)`` writes one PNG."""
    figs: list[dict[str, Any]] = []
    for cfg, pair in sec.configs.items():

        def add(fname: str, title: str, key: str, draw: Callable[[Path, str], Any], cfg: str = cfg) -> None:
            name, full = f"{prefix}{fname}_{cfg}.png", f"{title}, {cfg}"
            draw(out / name, full)
            figs.append({"file": name, "title": full, "caption": CAPTIONS[key], "section": sec.name,
                         "configuration": cfg})  # fmt: skip

        _run_figures(sec, pair, data.results, add)
        for s in sec.ensembles:
            bands = {c: data.bands[(s, c)] for c in pair}
            move = _move_of(data.tables[(s, pair[0])])
            add(f"bands_{s}", f"Error over {len(data.plan.seeds)} seeds, {s}", "bands",
                partial(F.fig_percentiles, bands, move=move))  # fmt: skip
        if data.loops is not None:
            entries = [e for e in data.loops.get("entries", []) if e["section"] == sec.name and e["controller"] in pair]
            omega = data.loops.get("omega", {}).get(sec.name, [])
            add("bode", f"Loops at psi = {', '.join(f'{v:g}' for v in sec.loop_psi_deg)} deg", "bode",
                partial(F.fig_bode, entries, omega))  # fmt: skip
        rows = [r for r in data.claims if r["section"] == sec.name and r["configuration"] == cfg
                and r["key"] not in ABSOLUTE]  # fmt: skip
        add("verdicts", f"Verdicts over {len(data.plan.seeds)} seeds", "verdicts",
            partial(F.fig_verdicts, rows))  # fmt: skip
    return figs


def _run_figures(sec: Section, pair: Sequence[str], results: Mapping[tuple[str, str, str], SimResult],
                 add: Callable[..., None]) -> None:  # fmt: skip
    """The figures of the detailed runs of one configuration: Figs. 8-12, the zoom, sigma with its band."""
    sim = {c: results[(sec.sim, c, "detail")] for c in pair}
    add("fig08_elevation", f"Elevation, {sec.sim}", "fig08", partial(F.fig_angles, sim, "psi"))
    add("fig09_azimuth", f"Azimuth, {sec.sim}", "fig09", partial(F.fig_angles, sim, "phi"))
    if sec.ballast is not None:
        b = sec.ballast
        bal = {c: results[(b, c, "detail")] for c in pair}
        add("fig10_elevation_error", f"Elevation error, {b}", "fig10", partial(F.fig_errors, bal, "psi"))
        add("fig11_azimuth_error", f"Azimuth error, {b}", "fig11", partial(F.fig_errors, bal, "phi"))
        add("fig12_inputs", f"Inputs, {b}", "fig12", partial(F.fig_inputs_side, bal, zoom=sec.zoom))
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


def generic_figures(results: Mapping[tuple[str, str], SimResult], out: Path) -> list[dict[str, Any]]:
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
