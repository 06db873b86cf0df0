"""The paper study's plan: the sections resolved to scaled scenarios, the runs and ensembles they make, the
folder checked (resume the same plan, refuse another), and the start of the run phase."""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._config import ConfigError
from ..plants import DEFAULT_PROFILE
from ..report.build import VERTEX_DIR, is_vertex_entry
from ..report.inputs import PLAN_FILE, EnsembleEntry, RunEntry, Section, StudyPlan
from ..scenario import Scenario, load_scenario
from ._loops import LOOPS_FILE
from ._runlog import RunContext, RunLog

PAPER_TITLE = "RIC-ISMC vs DOB-SMC on the CE 150 and TRMS digital twins: paper study over seeds"
DEFAULT_SEEDS = 32  # make demo: a few minutes on 2 cores
BASELINE_SEEDS = 8  # literature baselines of the paper study (every controller on each sim scenario)
SEED_BASE = 100  # seeds 100, 101, ...: disjoint from the tuning seeds 0..7 of `ricsmc tune`
ZOOM = (-10.0, 20.0)  # s about the ballast move (times duration_scale): the full-rate window of Fig. 12
BAND_HZ = 10.0  # rows per second of the ensembles' logs


def vertex_pair(sec: Section) -> tuple[str, tuple[str, str]]:
    """The configuration whose two laws get a vertex ensemble: "tuned" when the section has it, else its last
    configuration (the TRMS section has only one)."""
    cfg = "tuned" if "tuned" in sec.configs else list(sec.configs)[-1]
    return cfg, (str(sec.configs[cfg][0]), str(sec.configs[cfg][1]))


def study_seeds(n: int) -> tuple[int, ...]:
    """The ensembles' seeds: ``SEED_BASE .. SEED_BASE + n - 1``."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ConfigError(f"seeds (the number of seeded runs per scenario and controller) must be >= 1, got {n!r}")
    return tuple(range(SEED_BASE, SEED_BASE + int(n)))


def _scaled(name: str, duration_scale: float, plant: Mapping[str, Any] | None = None) -> Scenario:
    """Scenario ``name`` with its duration and its ballast move time scaled by ``duration_scale``, and its
    ``[plant]`` replaced by ``plant`` when given (an identified parameter file of the same profile)."""
    base = load_scenario(name)
    over: dict[str, Any] = {"duration": base.duration * duration_scale}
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


@dataclass(frozen=True)
class PlanOptions:
    """The user's options a plan records: the report's title, the ensembles' seeds, the factor on every
    duration, the detailed logs' decimation, the map's grids (None: no map) and whether loops are analysed."""

    title: str
    seeds: tuple[int, ...]
    duration_scale: float
    log_every: int
    map_quick: bool | None
    loops: bool


def plan_of(sections: tuple[Section, ...], opts: PlanOptions, vertices: Mapping[str, Scenario] | None = None,
            strict: bool = True) -> StudyPlan:  # fmt: skip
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
        title=opts.title, sections=sections, runs=tuple(runs), ensembles=tuple(ens), seeds=opts.seeds,
        duration_scale=float(opts.duration_scale), log_every=int(opts.log_every), band_hz=BAND_HZ, margin_rel=0.05,
        map_dir="../map" if opts.map_quick is not None and has_rig else None, map_quick=bool(opts.map_quick),
        loops=LOOPS_FILE if opts.loops else None, version=__version__,
    )  # fmt: skip


def _plan(sections: tuple[Section, ...], title: str, seeds: tuple[int, ...], duration_scale: float,
          log_every: int, map_quick: bool | None, loops: bool,
          vertices: Mapping[str, Scenario] | None = None) -> StudyPlan:  # fmt: skip
    """:func:`plan_of` with the options one by one (strict), as ``ricsmc.studies.paper._plan`` took them."""
    return plan_of(sections, PlanOptions(title, seeds, duration_scale, log_every, map_quick, loops), vertices)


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


@dataclass(frozen=True)
class StudyOptions:
    """The options of :func:`ricsmc.studies.paper.run_study` (documented there)."""

    seeds: int
    workers: int | None
    log_every: int
    duration_scale: float
    sections: Sequence[Section] | None
    map_quick: bool | None
    loops: bool
    force: bool
    title: str
    plant: Mapping[str, Any] | None
    baseline_seeds: int | None
    vertices: bool | None


def _checked_plan(
    opts: StudyOptions, default_sections: Callable[[], Sequence[Section]]
) -> tuple[StudyPlan, dict[str, Scenario], tuple[int, ...]]:
    """The plan of ``opts``, its scenarios and the baselines' seeds; a configuration error is raised here."""
    seed_list = study_seeds(opts.seeds)
    n_base = (BASELINE_SEEDS if opts.sections is None else 0) if opts.baseline_seeds is None else opts.baseline_seeds
    if isinstance(n_base, bool) or not isinstance(n_base, (int, np.integer)) or n_base < 0:
        raise ConfigError(f"baseline_seeds must be an integer >= 0 (0: no literature baselines), got {n_base!r}")
    base_seeds = study_seeds(n_base) if n_base else ()
    sections = opts.sections
    if sections is None:  # an identified plant replaces the plant of its own profile's sections only
        prof = None if opts.plant is None else opts.plant.get("profile", DEFAULT_PROFILE)
        sections = [sec for sec in default_sections() if prof is None or sec.profile == prof]
    with_vertices = (opts.sections is None) if opts.vertices is None else bool(opts.vertices)
    resolved, scenarios = _resolve(sections, opts.duration_scale, opts.plant)
    popts = PlanOptions(opts.title, seed_list, opts.duration_scale, opts.log_every, opts.map_quick, opts.loops)
    plan = plan_of(resolved, popts, scenarios if with_vertices else None, strict=opts.vertices is not None)
    if opts.plant is not None:
        plan = dataclasses.replace(plan, plant=dict(opts.plant))
    if not (isinstance(opts.log_every, int) and opts.log_every >= 1):
        raise ConfigError(f"log_every must be an integer >= 1, got {opts.log_every!r}")
    return plan, scenarios, base_seeds


def start_study(
    out: Path, opts: StudyOptions, progress: Callable[[str], Any] | None,
    default_sections: Callable[[], Sequence[Section]],
) -> tuple[RunContext, tuple[int, ...]]:  # fmt: skip
    """Check the options and the folder ``out`` (sections default to ``default_sections()``), write the plan;
    the run phase's context and the baselines' seeds. A configuration error is written to ``run.log`` too."""
    out.mkdir(parents=True, exist_ok=True)
    log = RunLog(out / "run.log")
    try:
        plan, scenarios, base_seeds = _checked_plan(opts, default_sections)
        n_vx = sum(is_vertex_entry(e) for e in plan.ensembles)
        log(
            f"study started: ricsmc {plan.version}, {len(plan.runs)} logged runs, {len(plan.ensembles) - n_vx} "
            f"ensembles of {len(plan.seeds)} seeds, {n_vx} vertex ensembles, duration_scale {opts.duration_scale:g}, "
            f"workers {opts.workers or 'all cores'}"
        )
        resume = _prepare_folder(out, plan, opts.force, log)
    except ConfigError as exc:
        log(f"configuration error: {exc}")
        raise
    log_dir = out / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    plan_file = log_dir / PLAN_FILE
    plan_file.write_text(plan.to_json(), encoding="utf-8")
    log(f"plan written: {plan_file.relative_to(out).as_posix()} ({len(plan.runs)} runs, {len(plan.ensembles)} "
        "ensembles)")  # fmt: skip
    ctx = RunContext(out, log_dir, plan, plan_file, scenarios, resume, opts.workers, opts.log_every, log,
                     progress or (lambda _msg: None))  # fmt: skip
    return ctx, base_seeds
