"""The paper study: both controllers of every configuration on the paper scenarios, over seeds; then the report.

Data flow one way: simulator -> files -> report. :func:`run_study` (the run phase) writes everything the
report needs (layout in :mod:`ricsmc.report.inputs`)::

    out_dir/run.log                                          appended line by line while running
    out_dir/logs/study.json                                  the plan, written first
    out_dir/logs/{scenario}__{controller}.parquet            detailed run at the scenario's seed, every
                                                             log_every-th period
    out_dir/logs/zoom/{scenario}__{controller}__zoom.parquet full-rate slice of the ballast test around the move
    out_dir/logs/ensembles/{scenario}__{controller}.parquet  seeded ensemble (random uncertainty), one row per
                                                             run and axis; the same seeds for every controller
    out_dir/logs/ensembles/{scenario}__{controller}/         the ensemble's runs' logs at band_hz (bands)
    out_dir/logs/vertices/{scenario}__{controller}.parquet   vertex ensemble of a section's sim scenario: every
                                                             vertex of the uncertainty box once, at the
                                                             scenario's seed, for each law of the compared pair
    out_dir/logs/loops.json                                  loop margins and Bode data (loop_analysis)
    out_dir/map/                                             the map (ricsmc.analysis.paper_map.map_section)

:func:`ricsmc.report.build.build_report` (the report phase) reads only those files. :func:`run_paper_study`
is the one then the other; ``ricsmc report out_dir`` repeats the report phase alone.

A run that diverges is kept (status "diverged") and reported; a configuration error (unknown scenario or
controller) stops the study before any run, and is written to ``run.log`` too. A folder that already holds
the same plan is resumed (files present are kept); a different plan needs ``force`` (which deletes the old
``logs/`` and ``map/`` first).

The modules: :mod:`._plan` (the sections resolved, the plan, the folder checked), :mod:`._run` (the run
phase's steps), :mod:`._loops` (``loops.json``) and :mod:`._runlog` (``run.log``); this one holds the sections
of the paper and the two entry points.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._config import ConfigError
from ..plants import DEFAULT_PROFILE, get_profile, profile_names
from ..report.build import build_report
from ..report.inputs import Section, StudyPlan
from ..scenario import load_scenario, scenario_from_dict
from ..sim.ensemble import simulate_many as simulate_many
from ..sim.result import SimResult
from ..sim.simulator import simulate as simulate
from . import _run
from ._loops import LOOPS_FILE as LOOPS_FILE
from ._loops import LOOPS_FORMAT
from ._plan import BAND_HZ as BAND_HZ
from ._plan import (
    BASELINE_SEEDS,
    DEFAULT_SEEDS,
    PAPER_TITLE,
    SEED_BASE,
    ZOOM,
    StudyOptions,
    start_study,
    study_seeds,
    vertex_pair,
)
from ._plan import _plan as _plan
from ._plan import _resolve as _resolve
from ._runlog import RunLog, _says_when_interrupted

# simulate, simulate_many, BAND_HZ, LOOPS_FILE, _plan and _resolve stay importable from here (the run phase
# calls the simulator through its modules: ricsmc.studies._run)

__all__ = [
    "run_paper_study", "run_study", "StudyOutput", "StudyRuns", "paper_sections", "section_of",
    "PAPER_CONFIGS", "PAPER_TITLE", "DEFAULT_SEEDS", "BASELINE_SEEDS", "SEED_BASE", "ZOOM", "study_seeds",
    "LOOPS_FORMAT", "vertex_pair",
]  # fmt: skip

#: configuration name -> (RIC-ISMC controller, DOB-SMC controller) on the CE 150
PAPER_CONFIGS: dict[str, tuple[str, str]] = {
    "paper-literal": ("ric-ismc", "dob-smc"),
    "retuned": ("ric-ismc-retuned", "dob-smc-retuned"),
    "tuned": ("ric-ismc-tuned", "dob-smc-tuned"),
}
_TUNED = ("ric-ismc-tuned", "dob-smc-tuned")
_RETUNED = ("ric-ismc-retuned", "dob-smc-retuned")


def section_of(profile: str) -> Section:
    """The paper study's section of a plant profile, from the profile's own record (``PlantProfile.paper_study``).

    ``configs = "paper"``: the paper's configurations (:data:`PAPER_CONFIGS`). ``"own"``: the rig's tuned pair
    (ric-ismc-tuned, dob-smc-tuned) when the section's sim scenario defines it (a table that differs from the
    preset of the same name, which is made for :data:`ricsmc.plants.DEFAULT_PROFILE`), else its retuned pair
    (e.g. the retuned TRMS presets of ``trms-hover.toml``).
    """
    if profile not in profile_names():
        raise ConfigError(f"profile must be one of {', '.join(profile_names())}; got {profile!r}")
    prof = get_profile(profile)
    data = prof.paper_study
    if data is None:
        have = [n for n in profile_names() if get_profile(n).paper_study is not None]
        raise ConfigError(f"profile {profile!r} has no section in the paper study; sections: {', '.join(have)}")
    notes = tuple(data.get("notes", ()))
    if data.get("configs", "paper") == "paper":
        configs = dict(PAPER_CONFIGS)
    else:
        sc, presets = load_scenario(data["sim"]), scenario_from_dict({})
        tuned = all(sc.controller_config(n) != presets.controller_config(n) for n in _TUNED)
        pair, cfg = (_TUNED, "tuned") if tuned else (_RETUNED, "retuned")
        why = (
            f"the {prof.display_name} tuned pair ric-ismc-tuned / dob-smc-tuned defined for its scenarios"
            if tuned
            else f"the retuned presets ric-ismc-retuned / dob-smc-retuned of its own scenarios (no tuned pair is "
            f"defined for it yet; the {DEFAULT_PROFILE} tuned presets do not apply to it)"
        )
        configs, notes = {cfg: pair}, (f"Controllers: {why}.", *notes)
    return Section(
        name=str(data["name"]), title=prof.display_name or prof.name, profile=prof.name, configs=configs,
        scenarios=tuple(data["scenarios"]), ensembles=tuple(data["ensembles"]), sim=str(data["sim"]),
        ballast=data.get("ballast"), loop_psi_deg=tuple(data.get("loop_psi_deg", ())), notes=notes,
    )  # fmt: skip


def paper_sections(trms: bool = True) -> tuple[Section, ...]:
    """The study's sections: one per registered profile whose record has one (:func:`section_of`), the default
    profile first; ``trms=False`` keeps the default profile's alone."""
    names = [n for n in profile_names() if get_profile(n).paper_study is not None]
    names.sort(key=lambda n: n != DEFAULT_PROFILE)
    return tuple(section_of(n) for n in (names if trms else names[:1]))


@dataclass
class StudyRuns:
    """What :func:`run_study` wrote: the plan, the logs, the ensembles, ``run.log``."""

    out_dir: Path
    plan: StudyPlan
    plan_file: Path
    logs: dict[tuple[str, str, str], Path]  # (scenario, controller, kind) -> log
    runs: list[dict[str, Any]]
    run_log: Path
    results: dict[tuple[str, str], SimResult] = field(default_factory=dict, repr=False)  # detailed, as simulated
    ensembles: dict[tuple[str, str], Path] = field(default_factory=dict)
    wall_time: float = 0.0
    vertices: dict[tuple[str, str], Path] = field(default_factory=dict)  # (scenario, controller) -> vertex table


@dataclass
class StudyOutput:
    """What :func:`run_paper_study` wrote and found; ``rows``, ``claims`` and ``figures`` come from the files."""

    out_dir: Path
    rows: list[dict[str, Any]]
    claims: list[dict[str, Any]]
    figures: list[dict[str, Any]]
    logs: dict[tuple[str, str, str], Path]
    runs: list[dict[str, Any]]
    metrics_csv: Path
    claims_csv: Path | None
    report: Path
    run_log: Path
    plan_file: Path
    results: dict[tuple[str, str], SimResult] = field(default_factory=dict, repr=False)
    run_wall_time: float = 0.0
    report_wall_time: float = 0.0


@_says_when_interrupted
def run_study(
    out_dir: str | Path,
    progress: Callable[[str], Any] | None = None,
    *,
    seeds: int = DEFAULT_SEEDS,
    workers: int | None = None,
    log_every: int = 10,
    duration_scale: float = 1.0,
    sections: Sequence[Section] | None = None,
    map_quick: bool | None = False,
    loops: bool = True,
    force: bool = False,
    title: str = PAPER_TITLE,
    plant: Mapping[str, Any] | None = None,
    baseline_seeds: int | None = None,
    vertices: bool | None = None,
) -> StudyRuns:
    """The run phase: detailed runs, zoom logs, seeded ensembles, loops and the map, then nothing else.

    Parameters
    ----------
    out_dir : study folder (created); files go to ``out_dir/logs`` and ``out_dir/map``.
    progress : called with one line per event; the first word names it: "start", "ok", "degraded",
        "diverged" (a detailed or zoom run), "runs K ..." (K more ensemble runs done), "ensemble", "vertices" (a
        vertex ensemble's progress and end), "loops", "map", "reused".
    seeds : number of seeded runs per ensemble (seeds :func:`study_seeds`), the same for every controller.
    workers : processes of the ensembles (default: every core this process may use).
    log_every : decimation of the detailed logs (metrics use every period).
    duration_scale : factor on every scenario's duration and ballast move time (short runs for tests).
    sections : the study's sections (default :func:`paper_sections`); scenario names or TOML paths.
    map_quick : the map's grids (True: CI-scale, False: the full map); None: no map.
    loops : write ``loops.json``.
    force : replace a study of another plan in ``out_dir`` (default: resume the same plan, refuse another).
    title : title of the report.
    plant : a ``[plant]`` table (e.g. :func:`ricsmc.ident.read_plant_file` of an identified parameter file) that
        replaces every scenario's nominal plant: the twin and the controllers' nominal model both use it. With
        the default sections, only those of the file's profile run.
    baseline_seeds : seeds of the literature baselines (:mod:`ricsmc.report.literature`: every controller of the
        profile ranked on each section's sim scenario, seeds the first ones of :func:`study_seeds`); 0: none;
        default ``BASELINE_SEEDS`` for the default sections, none for sections given.
    vertices : run, for each section's sim scenario and each law of its :func:`vertex_pair`, every vertex of the
        uncertainty box once (``simulate_many(..., design="vertices")``, the profile's vertex parameters, the
        scenario's level, one noise seed: the scenario's seed; durations scaled as the rest); the report's
        "Robustness over the uncertainty box" and the vertex claims come from them. Default: on for the
        default sections (a sim scenario without a box is then left out), off for sections given.
    """
    t_start = time.perf_counter()
    opts = StudyOptions(seeds=seeds, workers=workers, log_every=log_every, duration_scale=duration_scale,
                        sections=sections, map_quick=map_quick, loops=loops, force=force, title=title, plant=plant,
                        baseline_seeds=baseline_seeds, vertices=vertices)  # fmt: skip
    ctx, base_seeds = start_study(Path(out_dir), opts, progress, paper_sections)
    results, logs, runs = _run.detailed_runs(ctx)
    ensembles = _run.seeded_ensembles(ctx)
    vertex_tables = _run.vertex_ensembles(ctx)
    if base_seeds:
        _run.baselines(ctx, base_seeds)
    _run.write_loops(ctx)
    _run.write_map(ctx)
    wall = time.perf_counter() - t_start
    ctx.log(f"run phase finished in {wall:.1f} s")
    return StudyRuns(ctx.out, ctx.plan, ctx.plan_file, logs, runs, ctx.out / "run.log", results, ensembles, wall,
                     vertex_tables)  # fmt: skip


def run_paper_study(
    out_dir: str | Path,
    progress: Callable[[str], Any] | None = None,
    **kwargs: Any,
) -> StudyOutput:
    """Run the paper study (:func:`run_study`, keyword arguments as there), then build its report from the
    files alone; ``progress`` also gets "figures written" and "report written"."""
    done = run_study(out_dir, progress, **kwargs)
    log = RunLog(done.run_log)
    t0 = time.perf_counter()
    rep = build_report(done.out_dir, done.out_dir, progress=progress, log=log)
    report_wall = time.perf_counter() - t0
    log(f"study finished (run phase {done.wall_time:.1f} s, report phase {report_wall:.1f} s)")
    return StudyOutput(
        done.out_dir, rep.rows, rep.claims, rep.figures, done.logs, rep.runs, rep.metrics_csv, rep.claims_csv,
        rep.report, done.run_log, done.plan_file, done.results, done.wall_time, report_wall,
    )  # fmt: skip
