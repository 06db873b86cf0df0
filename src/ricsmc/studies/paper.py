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
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import shutil
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._config import ConfigError
from ..io.logs import write_log
from ..plants import DEFAULT_PROFILE, get_profile, profile_names
from ..report.build import VERTEX_DIR, build_report, is_vertex_entry
from ..report.inputs import PLAN_FILE, EnsembleEntry, LogError, RunEntry, Section, StudyPlan
from ..scenario import Scenario, load_scenario, scenario_from_dict
from ..sim.ensemble import simulate_many
from ..sim.result import SimResult
from ..sim.simulator import simulate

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
PAPER_TITLE = "RIC-ISMC vs DOB-SMC on the CE 150 and TRMS digital twins: paper study over seeds"
DEFAULT_SEEDS = 32  # make demo: a few minutes on 2 cores
BASELINE_SEEDS = 8  # literature baselines of the paper study (every controller on each sim scenario)
SEED_BASE = 100  # seeds 100, 101, ...: disjoint from the tuning seeds 0..7 of `ricsmc tune`
ZOOM = (-10.0, 20.0)  # s about the ballast move (times duration_scale): the full-rate window of Fig. 12
BAND_HZ = 10.0  # rows per second of the ensembles' logs
LOOPS_FILE = "loops.json"
LOOPS_FORMAT = "ricsmc.loops/1"
_TUNED = ("ric-ismc-tuned", "dob-smc-tuned")
_RETUNED = ("ric-ismc-retuned", "dob-smc-retuned")


def section_of(profile: str) -> Section:
    """The paper study's section of a plant profile, from the profile's own record (``PlantProfile.paper_study``).

    ``configs = "paper"``: the paper's configurations (:data:`PAPER_CONFIGS`). ``"own"``: the rig's tuned pair
    (ric-ismc-tuned, dob-smc-tuned) when the section's sim scenario defines it (a table that differs from the
    preset of the same name, which is made for :data:`ricsmc.plants.DEFAULT_PROFILE`), else its retuned pair
    (e.g. the retuned TRMS presets of ``trms-hover.toml``).
    """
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


def vertex_pair(sec: Section) -> tuple[str, tuple[str, str]]:
    """The configuration whose two laws get a vertex ensemble: "tuned" when the section has it, else its last
    configuration (the TRMS section has only one)."""
    cfg = "tuned" if "tuned" in sec.configs else list(sec.configs)[-1]
    return cfg, (str(sec.configs[cfg][0]), str(sec.configs[cfg][1]))


def paper_sections(trms: bool = True) -> tuple[Section, ...]:
    """The study's sections: one per registered profile whose record has one (:func:`section_of`), the default
    profile first; ``trms=False`` keeps the default profile's alone."""
    names = [n for n in profile_names() if get_profile(n).paper_study is not None]
    names.sort(key=lambda n: n != DEFAULT_PROFILE)
    return tuple(section_of(n) for n in (names if trms else names[:1]))


def study_seeds(n: int) -> tuple[int, ...]:
    """The ensembles' seeds: ``SEED_BASE .. SEED_BASE + n - 1``."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ConfigError(f"seeds (the number of seeded runs per scenario and controller) must be >= 1, got {n!r}")
    return tuple(range(SEED_BASE, SEED_BASE + int(n)))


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


class _RunLog:
    """Append-only text log, one timestamped line per event, flushed at once."""

    def __init__(self, path: Path):
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)

    def __call__(self, msg: str) -> None:
        stamp = time.strftime("%Y-%m-%d %H:%M:%S")
        with self.path.open("a", encoding="utf-8") as fh:
            fh.write(f"{stamp}  {msg}\n")


def _scaled(
    name: str, duration_scale: float, overrides: Mapping[str, Any] | None = None, plant: Mapping[str, Any] | None = None
) -> Scenario:
    """Scenario ``name`` with its duration and its ballast move time scaled by ``duration_scale``, and its
    ``[plant]`` replaced by ``plant`` when given (an identified parameter file of the same profile)."""
    base = load_scenario(name)
    over: dict[str, Any] = {"duration": base.duration * duration_scale, **(overrides or {})}
    if plant is not None:
        if plant.get("profile", DEFAULT_PROFILE) != base.plant.profile:
            raise ConfigError(f"plant: the parameter file is for profile "
                              f"{plant.get('profile', DEFAULT_PROFILE)!r}, "
                              f"scenario {name!r} runs {base.plant.profile!r}")  # fmt: skip
        over["plant"] = dict(plant)
    if base.profile.has_ballast and base.ballast.move_time >= 0:
        over["ballast"] = {"move_time": base.ballast.move_time * duration_scale}
    return load_scenario(name, over)


def _resolve(
    sections: Sequence[Section], duration_scale: float, plant: Mapping[str, Any] | None = None
) -> tuple[tuple[Section, ...], dict[str, Scenario]]:
    """Sections with resolved scenario names, and resolved name -> scaled scenario; every controller checked
    against every scenario of its section (a typo fails here, before any run)."""
    if not (isinstance(duration_scale, (int, float)) and duration_scale > 0 and math.isfinite(duration_scale)):
        raise ConfigError(f"duration_scale must be a finite number > 0, got {duration_scale!r}")
    if not sections:
        raise ConfigError("sections: a study needs at least one section")
    scenarios: dict[str, Scenario] = {}
    given_to_name: dict[str, str] = {}
    out = []
    for sec in sections:
        for given in dict.fromkeys((*sec.scenarios, *sec.ensembles, sec.sim, *(() if sec.ballast is None
                                                                             else (sec.ballast,)))):  # fmt: skip
            if given in given_to_name:
                continue
            sc = _scaled(given, duration_scale, plant=plant)
            if sc.name in scenarios:
                raise ConfigError(f"scenarios: two scenarios are named {sc.name!r} (their logs would collide)")
            scenarios[sc.name], given_to_name[given] = sc, sc.name
        for key, value, pool in (("sim", sec.sim, sec.scenarios), ("ballast", sec.ballast, sec.scenarios)):
            if value is not None and value not in pool:
                raise ConfigError(f"section {sec.name}: {key} must be one of its scenarios {list(pool)}, got {value!r}")
        for value in sec.ensembles:
            if value not in sec.scenarios:
                raise ConfigError(f"section {sec.name}: ensembles must be among its scenarios, got {value!r}")
        if not sec.configs:
            raise ConfigError(f"section {sec.name}: configs is empty")
        for k, v in sec.configs.items():
            if len(v) != 2:
                raise ConfigError(f"section {sec.name}: configs[{k!r}] must be a pair (RIC law, DOB law), got {v!r}")
        for s in sec.scenarios:
            for c in sec.controllers:
                scenarios[given_to_name[s]].controller_config(c)
        name = given_to_name
        zoom = None
        if sec.ballast is not None:
            b = scenarios[name[sec.ballast]]
            if b.profile.has_ballast and 0 <= b.ballast.move_time < b.duration:
                m = b.ballast.move_time
                zoom = (max(0.0, m + ZOOM[0] * duration_scale), min(b.duration, m + ZOOM[1] * duration_scale))
        out.append(dataclasses.replace(
            sec, scenarios=tuple(name[s] for s in sec.scenarios), ensembles=tuple(name[s] for s in sec.ensembles),
            sim=name[sec.sim], ballast=None if sec.ballast is None else name[sec.ballast], zoom=zoom,
            configs={k: (str(v[0]), str(v[1])) for k, v in sec.configs.items()},
        ))  # fmt: skip
    return tuple(out), scenarios


def _plan(
    sections: tuple[Section, ...],
    title: str,
    seeds: tuple[int, ...],
    duration_scale: float,
    log_every: int,
    map_quick: bool | None,
    loops: bool,
    vertices: Mapping[str, Scenario] | None = None,
    strict: bool = True,
) -> StudyPlan:
    """The plan; with ``vertices`` (resolved name -> scenario) one vertex ensemble per section's sim scenario and
    law of its :func:`vertex_pair` (the table under ``vertices/``, no run logs). A sim scenario without a box
    (level 0 or a profile without vertex parameters) is refused when ``strict``, else gets none."""
    from .._version import __version__

    runs: list[RunEntry] = []
    ens: list[EnsembleEntry] = []
    for sec in sections:
        for s in sec.scenarios:
            runs += [RunEntry(s, c, f"{s}__{c}.parquet", "detail") for c in sec.controllers]
        if sec.zoom is not None and sec.ballast is not None:
            b = sec.ballast
            runs += [RunEntry(b, c, f"zoom/{b}__{c}__zoom.parquet", "zoom") for c in sec.controllers]
        for s in sec.ensembles:
            ens += [EnsembleEntry(s, c, f"ensembles/{s}__{c}.parquet", f"ensembles/{s}__{c}") for c in sec.controllers]
    if vertices is not None:
        for sec in sections:
            sc = vertices[sec.sim]
            if not (sc.uncertainty.level > 0 and sc.profile.vertex_parameters):
                if not strict:
                    continue
                raise ConfigError(f"vertices: scenario {sec.sim!r} of section {sec.name} has no uncertainty box "
                                  f"(uncertainty.level {sc.uncertainty.level:g}, vertex parameters "
                                  f"{list(sc.profile.vertex_parameters)}); pass vertices=False")  # fmt: skip
            for c in vertex_pair(sec)[1]:
                e = EnsembleEntry(sec.sim, c, f"{VERTEX_DIR}/{sec.sim}__{c}.parquet", "")
                if e not in ens:
                    ens.append(e)
    has_rig = any(sec.profile == DEFAULT_PROFILE for sec in sections)  # the map is of the paper's rig
    return StudyPlan(
        title=title, sections=sections, runs=tuple(runs), ensembles=tuple(ens), seeds=seeds,
        duration_scale=float(duration_scale), log_every=int(log_every), band_hz=BAND_HZ, margin_rel=0.05,
        map_dir="../map" if map_quick is not None and has_rig else None, map_quick=bool(map_quick),
        loops=LOOPS_FILE if loops else None, version=__version__,
    )  # fmt: skip


def _first_difference(old: Any, new: Any, where: str = "") -> str:
    """The first field where two JSON values differ (for the resume error)."""
    if isinstance(old, dict) and isinstance(new, dict):
        for k in list(dict.fromkeys([*old, *new])):
            if old.get(k) != new.get(k):
                return _first_difference(old.get(k), new.get(k), f"{where}.{k}" if where else k)
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        for i, (a, b) in enumerate(zip(old, new, strict=True)):
            if a != b:
                return _first_difference(a, b, f"{where}[{i}]")
    return f"{where or 'plan'}: {json.dumps(old)[:60]} -> {json.dumps(new)[:60]}"


def _prepare_folder(out: Path, plan: StudyPlan, force: bool, log: Callable[[str], None]) -> bool:
    """Check an existing study in ``out``: True to resume it (same plan); with ``force`` remove it first."""
    plan_file = out / "logs" / PLAN_FILE
    if not plan_file.is_file():
        return False
    if force:
        for sub in ("logs", "map"):
            if (out / sub).is_dir():
                shutil.rmtree(out / sub)
        log("force: removed the previous logs/ and map/")
        return False
    try:
        old = json.loads(plan_file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        old = None
    if old == plan.as_dict():
        log("resuming: the folder holds the same plan; files present are kept")
        return True
    why = "unreadable" if old is None else _first_difference(old, plan.as_dict())
    raise ConfigError(f"{plan_file}: the folder holds a different study ({why}); pass --force (force=True) to "
                      "replace it, or choose another output folder")  # fmt: skip


def _slice(r: SimResult, t0: float, t1: float) -> SimResult:
    """The rows of ``r`` with t in [t0, t1] (the last row alone when the run stopped before t0)."""
    idx = np.flatnonzero((r.t >= t0 - 1e-9) & (r.t <= t1 + 1e-9))
    if idx.size == 0:
        idx = np.array([r.t.size - 1])
    k = slice(int(idx[0]), int(idx[-1]) + 1)
    return dataclasses.replace(r, t=r.t[k], ref=r.ref[k], y=r.y[k], x=r.x[k], u=r.u[k], diag=r.diag[k],
                               torques=r.torques[k], stops=r.stops[k])  # fmt: skip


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


def _interrupted(out: Path) -> None:
    """The ``run.log`` line of an interrupted study: what is finished and kept, and how to resume."""
    root = out / "logs"
    try:
        plan = StudyPlan.from_file(root / PLAN_FILE)
    except LogError:  # interrupted before the plan was written
        _RunLog(out / "run.log")("study interrupted before its plan was written; nothing to resume")
        return
    runs = sum((root / r.log).is_file() for r in plan.runs)
    ens = sum((root / e.table).is_file() for e in plan.ensembles)
    _RunLog(out / "run.log")(
        f"study interrupted: {runs} of {len(plan.runs)} logged runs and {ens} of {len(plan.ensembles)} ensembles "
        "are finished and kept under logs/; the same command resumes from them"
    )


def _says_when_interrupted(fn: Callable[..., StudyRuns]) -> Callable[..., StudyRuns]:
    """``fn(out_dir, ...)`` that, on Ctrl-C, writes :func:`_interrupted`'s line to ``run.log``, then re-raises."""

    @functools.wraps(fn)
    def wrapped(out_dir: str | Path, *args: Any, **kwargs: Any) -> StudyRuns:
        try:
            return fn(out_dir, *args, **kwargs)
        except KeyboardInterrupt:
            _interrupted(Path(out_dir))
            raise

    return wrapped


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
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    log = _RunLog(out / "run.log")
    notify = progress or (lambda _msg: None)
    try:
        seed_list = study_seeds(seeds)
        n_base = (BASELINE_SEEDS if sections is None else 0) if baseline_seeds is None else baseline_seeds
        if isinstance(n_base, bool) or not isinstance(n_base, (int, np.integer)) or n_base < 0:
            raise ConfigError(f"baseline_seeds must be an integer >= 0 (0: no literature baselines), got {n_base!r}")
        base_seeds = study_seeds(n_base) if n_base else ()
        given_sections = sections
        if sections is None:  # an identified plant replaces the plant of its own profile's sections only
            prof = None if plant is None else plant.get("profile", DEFAULT_PROFILE)
            sections = [sec for sec in paper_sections() if prof is None or sec.profile == prof]
        with_vertices = (given_sections is None) if vertices is None else bool(vertices)
        resolved, scenarios = _resolve(sections, duration_scale, plant)
        plan = _plan(resolved, title, seed_list, duration_scale, log_every, map_quick, loops,
                     scenarios if with_vertices else None, strict=vertices is not None)  # fmt: skip
        if plant is not None:
            plan = dataclasses.replace(plan, plant=dict(plant))
        if not (isinstance(log_every, int) and log_every >= 1):
            raise ConfigError(f"log_every must be an integer >= 1, got {log_every!r}")
        n_vx = sum(is_vertex_entry(e) for e in plan.ensembles)
        log(
            f"study started: ricsmc {plan.version}, {len(plan.runs)} logged runs, {len(plan.ensembles) - n_vx} "
            f"ensembles of {len(seed_list)} seeds, {n_vx} vertex ensembles, duration_scale {duration_scale:g}, "
            f"workers {workers or 'all cores'}"
        )
        resume = _prepare_folder(out, plan, force, log)
    except ConfigError as exc:
        log(f"configuration error: {exc}")
        raise
    log_dir = out / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    plan_file = log_dir / PLAN_FILE
    plan_file.write_text(plan.to_json(), encoding="utf-8")
    log(f"plan written: {plan_file.relative_to(out).as_posix()} ({len(plan.runs)} runs, {len(plan.ensembles)} "
        "ensembles)")  # fmt: skip

    def event(msg: str) -> None:
        log(msg)
        notify(msg)

    results: dict[tuple[str, str], SimResult] = {}
    logs: dict[tuple[str, str, str], Path] = {}
    runs: list[dict[str, Any]] = []
    zoom_of = {sec.ballast: sec.zoom for sec in plan.sections if sec.zoom is not None}
    for i, entry in enumerate(plan.runs, 1):
        path = log_dir / entry.log
        key = (entry.scenario, entry.controller, entry.kind)
        what = f"{entry.scenario} / {entry.controller}" + (" (zoom)" if entry.kind == "zoom" else "")
        if resume and path.is_file():
            logs[key] = path
            event(f"reused {what}: {path.relative_to(out).as_posix()}")
            continue
        sc = scenarios[entry.scenario]
        event(f"start {what} ({i}/{len(plan.runs)}, {sc.duration:g} s simulated)")
        try:
            every = 1 if entry.kind == "zoom" else log_every
            r = simulate(sc, controller=entry.controller, raise_on_failure=False, log_every=every)
        except Exception as exc:
            log(f"error {what}: {type(exc).__name__}: {exc}")
            raise
        if r.status == "interrupted":  # Ctrl-C inside the compiled loop: keep the rows, not as a finished run
            part = write_log(r, path.with_name(path.name.replace(".parquet", ".interrupted.parquet")), "parquet")
            log(f"interrupted {what} at t = {r.t[-1] if r.t.size else 0.0:g} s; its rows: "
                f"{part.relative_to(out).as_posix()}")  # fmt: skip
            raise KeyboardInterrupt
        if entry.kind == "zoom":
            t0, t1 = zoom_of[entry.scenario]
            written = write_log(_slice(r, t0, t1), path, "parquet")
        else:
            written = write_log(r, path, "parquet")
            results[(entry.scenario, entry.controller)] = r
        logs[key] = written
        rel = written.relative_to(out).as_posix()
        if r.status == "ok":
            msg = f"ok {what} in {r.wall_time:.2f} s wall, log {rel}"
        elif r.status == "degraded":
            msg = f"degraded {what} in {r.wall_time:.2f} s wall: {'; '.join(r.status_reasons)}; log {rel}"
        else:
            msg = f"{r.status} {what}: {r.message}; partial log {rel}"
        event(msg)
        runs.append({"scenario": entry.scenario, "controller": entry.controller, "kind": entry.kind,
                     "status": r.status, "message": r.message, "log": rel})  # fmt: skip
    ensembles: dict[tuple[str, str], Path] = {}
    for e in plan.ensembles:
        if is_vertex_entry(e):
            continue
        table = log_dir / e.table
        what = f"{e.scenario} / {e.controller}"
        if resume and table.is_file():
            ensembles[(e.scenario, e.controller)] = table
            event(f"reused ensemble {what}: {table.relative_to(out).as_posix()}")
            continue
        sc = scenarios[e.scenario]
        every = max(1, round(1.0 / (plan.band_hz * sc.Ts)))
        sc = dataclasses.replace(sc, log_every=int(every))
        folder = log_dir / e.logs
        if folder.is_dir():
            shutil.rmtree(folder)  # an interrupted ensemble's logs
        done = [0]

        def on_chunk(n_done: int, total: int, what: str = what, done: list[int] = done) -> None:
            notify(f"runs {n_done - done[0]} {what} ({n_done}/{total})")
            done[0] = n_done

        log(f"start ensemble {what}: {len(seed_list)} seeds, random uncertainty, logs at {plan.band_hz:g} Hz")
        try:
            ens = simulate_many(sc, e.controller, seeds=list(seed_list), workers=workers, uncertainty="random",
                                log_dir=folder, progress=on_chunk)  # fmt: skip
        except KeyboardInterrupt:
            log(f"interrupted ensemble {what} (its runs are redone on resume)")
            raise
        ens.to_parquet(table)
        ensembles[(e.scenario, e.controller)] = table
        fails = ens.failures()
        event(f"ensemble {what}: {ens.n_runs} runs in {ens.wall_time:.1f} s ({ens.backend}), "
              f"{len(fails)} did not finish, {100 * ens.degraded_rate:.0f} % degraded; "
              f"{table.relative_to(out).as_posix()}")  # fmt: skip
    vertex_tables: dict[tuple[str, str], Path] = {}
    for e in plan.ensembles:
        if is_vertex_entry(e):
            vertex_tables[(e.scenario, e.controller)] = _vertex_ensemble(e, log_dir, scenarios[e.scenario], workers,
                                                                         resume, log, notify, event)  # fmt: skip
    if base_seeds:
        from .literature import run_baselines

        t0 = time.perf_counter()
        run_baselines(log_dir, plan.sections, scenarios, base_seeds, workers=workers, resume=resume, log=log,
                      notify=notify)  # fmt: skip
        event(f"baselines written in {time.perf_counter() - t0:.1f} s ({len(base_seeds)} seeds per controller)")
    if plan.loops is not None:
        path = log_dir / plan.loops
        if resume and path.is_file():
            event(f"reused loops {path.relative_to(out).as_posix()}")
        else:
            t0 = time.perf_counter()
            _loops(plan, scenarios, path, workers, log)
            event(f"loops written: {path.relative_to(out).as_posix()} in {time.perf_counter() - t0:.1f} s")
    if plan.map_dir is not None:
        from ..analysis.paper_map import map_section

        t0 = time.perf_counter()
        folder = (log_dir / plan.map_dir).resolve()
        section = map_section(folder, quick=plan.map_quick)
        event(f"map written: {len(section['figures'])} figures in {folder.name}/ in {time.perf_counter() - t0:.1f} s")
    wall = time.perf_counter() - t_start
    log(f"run phase finished in {wall:.1f} s")
    return StudyRuns(out, plan, plan_file, logs, runs, out / "run.log", results, ensembles, wall, vertex_tables)


def _vertex_ensemble(
    e: EnsembleEntry, log_dir: Path, sc: Scenario, workers: int | None, resume: bool, log: Callable[[str], None],
    notify: Callable[[str], Any], event: Callable[[str], None],
) -> Path:  # fmt: skip
    """Run (or, resuming, reuse) the vertex ensemble of plan entry ``e``: every vertex of the box once, at the
    scenario's seed; the table written to ``log_dir / e.table``."""
    table = log_dir / e.table
    what = f"{e.scenario} / {e.controller}"
    out = log_dir.parent
    if resume and table.is_file():
        event(f"reused vertices {what}: {table.relative_to(out).as_posix()}")
        return table

    def on_chunk(n_done: int, total: int) -> None:
        notify(f"vertices {what}: {n_done}/{total} runs")

    log(f"start vertices {what}: every vertex of the ±{100 * sc.uncertainty.level:g} % box over "
        f"{', '.join(sc.profile.vertex_parameters)}, noise seed {sc.seed}")  # fmt: skip
    try:
        ens = simulate_many(sc, e.controller, seeds=[sc.seed], workers=workers, uncertainty="scenario",
                            design="vertices", progress=on_chunk)  # fmt: skip
    except KeyboardInterrupt:
        log(f"interrupted vertices {what} (its runs are redone on resume)")
        raise
    ens.to_parquet(table)
    from ..report.vertices import vertex_map

    vmap = vertex_map(ens)
    event(f"vertices {what}: {ens.n_runs} runs in {ens.wall_time:.1f} s ({ens.backend}), {len(ens.failures())} did "
          f"not finish, {vmap.n_rows - vmap.n_failing} of {vmap.n_rows} vertices meet every judged target; "
          f"{table.relative_to(out).as_posix()}")  # fmt: skip
    return table


def run_paper_study(
    out_dir: str | Path,
    progress: Callable[[str], Any] | None = None,
    **kwargs: Any,
) -> StudyOutput:
    """Run the paper study (:func:`run_study`, keyword arguments as there), then build its report from the
    files alone; ``progress`` also gets "figures written" and "report written"."""
    done = run_study(out_dir, progress, **kwargs)
    log = _RunLog(done.run_log)
    t0 = time.perf_counter()
    rep = build_report(done.out_dir, done.out_dir, progress=progress, log=log)
    report_wall = time.perf_counter() - t0
    log(f"study finished (run phase {done.wall_time:.1f} s, report phase {report_wall:.1f} s)")
    return StudyOutput(
        done.out_dir, rep.rows, rep.claims, rep.figures, done.logs, rep.runs, rep.metrics_csv, rep.claims_csv,
        rep.report, done.run_log, done.plan_file, done.results, done.wall_time, report_wall,
    )  # fmt: skip
