"""What a report reads: the Parquet logs of a folder and, for a study, its plan ``study.json`` next to them.

A study folder looks like (every path in ``study.json`` is relative to the folder of ``study.json``)::

    study/logs/study.json                                   the plan (StudyPlan.to_json), written first
    study/logs/{scenario}__{controller}.parquet             detailed run at the scenario's seed ("detail")
    study/logs/zoom/{scenario}__{controller}__zoom.parquet  full-rate slice of a run ("zoom")
    study/logs/ensembles/{scenario}__{controller}.parquet   table of a seeded ensemble (EnsembleResult)
    study/logs/ensembles/{scenario}__{controller}/          its runs' logs at a coarse rate (percentile bands)
    study/logs/loops.json                                   loop margins and Bode data (ricsmc.studies.paper)
    study/map/paper_map.json ...                            the map (ricsmc.analysis.paper_map)

``study.json`` (``"format": "ricsmc.study/2"``) holds ``title``, ``version``, ``duration_scale``,
``log_every``, ``band_hz`` (row rate of the ensembles' logs), ``seeds`` (the ensembles' seeds, the
same for every scenario and controller: runs are paired by seed), ``margin_rel``, ``map`` (``{"dir",
"quick"}`` or null), ``loops`` (file or null), ``sections`` (see :class:`Section`), ``runs`` (list of
{scenario, controller, log, kind}) and ``ensembles`` (list of {scenario, controller, table, logs}).

Every problem with an input raises :class:`LogError` naming the file and what is wrong with it.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..metrics import METRIC_KEYS

__all__ = [
    "LogError", "StudyPlan", "Section", "RunEntry", "EnsembleEntry", "PLAN_FILE", "PLAN_FORMAT", "find_inputs",
    "load_log", "load_ensemble",
]  # fmt: skip

PLAN_FILE = "study.json"
PLAN_FORMAT = "ricsmc.study/2"
LOG_SUFFIX = ".parquet"
RUN_KINDS = ("detail", "zoom")
#: metadata keys that make a Parquet file a ricsmc log (without the ``ricsmc.`` prefix)
_META = ("scenario", "true_plant", "controller", "status")


class LogError(ValueError):
    """An input of a report is missing or is not a usable ricsmc log; the message names the file."""


@dataclass(frozen=True)
class Section:
    """One part of a study: a plant profile, its scenarios and the configurations compared on it.

    ``scenarios`` get one detailed run per controller; ``ensembles`` (the verdict scenarios) one seeded
    ensemble per controller. ``sim`` is the scenario of Figs. 8-9 and of the claims about them; ``ballast``
    (None without a ballast test) that of Figs. 10-12, ``zoom`` [s] the window of its full-rate logs.
    ``loop_psi_deg`` are the elevations of the loop analysis.
    """

    name: str
    title: str
    profile: str
    configs: Mapping[str, tuple[str, str]]  # configuration -> (RIC-ISMC controller, DOB-SMC controller)
    scenarios: tuple[str, ...]
    ensembles: tuple[str, ...]
    sim: str
    ballast: str | None = None
    zoom: tuple[float, float] | None = None
    loop_psi_deg: tuple[float, ...] = ()
    notes: tuple[str, ...] = ()

    @property
    def controllers(self) -> list[str]:
        """Every controller of the section's configurations, once, in order."""
        out: list[str] = []
        for pair in self.configs.values():
            out += [c for c in pair if c not in out]
        return out

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name, "title": self.title, "profile": self.profile,
            "configs": {k: list(v) for k, v in self.configs.items()}, "scenarios": list(self.scenarios),
            "ensembles": list(self.ensembles), "sim": self.sim, "ballast": self.ballast,
            "zoom": None if self.zoom is None else list(self.zoom), "loop_psi_deg": list(self.loop_psi_deg),
            "notes": list(self.notes),
        }  # fmt: skip


@dataclass(frozen=True)
class RunEntry:
    """One logged run: ``kind`` "detail" (the whole run, decimated) or "zoom" (a full-rate slice)."""

    scenario: str
    controller: str
    log: str  # relative to study.json
    kind: str = "detail"


@dataclass(frozen=True)
class EnsembleEntry:
    """One seeded ensemble: its table and the folder of its runs' coarse logs (relative to study.json)."""

    scenario: str
    controller: str
    table: str
    logs: str


@dataclass(frozen=True)
class StudyPlan:
    """The plan of a study: its sections, the runs and ensembles it made, the seeds and settings."""

    title: str
    sections: tuple[Section, ...]
    runs: tuple[RunEntry, ...]
    ensembles: tuple[EnsembleEntry, ...] = ()
    seeds: tuple[int, ...] = ()
    duration_scale: float = 1.0
    log_every: int = 10
    band_hz: float = 10.0
    margin_rel: float = 0.05
    map_dir: str | None = None
    map_quick: bool = True
    loops: str | None = None
    version: str = ""
    plant: dict[str, Any] | None = None  # the [plant] table that replaced every scenario's plant, if any

    def as_dict(self) -> dict[str, Any]:
        return {
            "format": PLAN_FORMAT,
            "title": self.title,
            "version": self.version,
            "duration_scale": self.duration_scale,
            "log_every": self.log_every,
            "band_hz": self.band_hz,
            "seeds": list(self.seeds),
            "margin_rel": self.margin_rel,
            "map": None if self.map_dir is None else {"dir": self.map_dir, "quick": self.map_quick},
            "loops": self.loops,
            "plant": self.plant,
            "sections": [s.as_dict() for s in self.sections],
            "runs": [{"scenario": r.scenario, "controller": r.controller, "log": r.log, "kind": r.kind}
                     for r in self.runs],
            "ensembles": [{"scenario": e.scenario, "controller": e.controller, "table": e.table, "logs": e.logs}
                          for e in self.ensembles],
        }  # fmt: skip

    def to_json(self) -> str:
        """The ``study.json`` text."""
        return json.dumps(self.as_dict(), indent=2) + "\n"

    def run(self, scenario: str, controller: str, kind: str = "detail") -> RunEntry | None:
        """The run entry of (scenario, controller, kind), None when the plan has none."""
        for r in self.runs:
            if (r.scenario, r.controller, r.kind) == (scenario, controller, kind):
                return r
        return None

    @classmethod
    def from_file(cls, path: Path) -> StudyPlan:
        """Read and check ``study.json``; a :class:`LogError` names the file and the field at fault."""
        try:
            d = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise LogError(f"{path}: not a readable study plan ({_first_line(exc)})") from None
        if not isinstance(d, dict):
            raise LogError(f"{path}: a study plan must be a JSON object, got {type(d).__name__}")
        r = _Fields(path)
        fmt = r.need(d, "format", str)
        if fmt != PLAN_FORMAT:
            hint = " (written before the seeded study; rerun `ricsmc paper`)" if fmt == "ricsmc.study/1" else ""
            raise LogError(f"{path}: study plan format must be {PLAN_FORMAT!r}, got {fmt!r}{hint}")
        sections = tuple(r.section(s, f"sections[{i}]") for i, s in enumerate(r.need(d, "sections", list)))
        if not sections:
            raise LogError(f"{path}: study plan field 'sections' is empty")
        runs = []
        for i, e in enumerate(r.need(d, "runs", list)):
            where = f"runs[{i}]"
            kind = r.need(e, "kind", str, where)
            if kind not in RUN_KINDS:
                raise LogError(f"{path}: study plan field '{where}.kind' must be one of {RUN_KINDS}, got {kind!r}")
            runs.append(RunEntry(r.need(e, "scenario", str, where), r.need(e, "controller", str, where),
                                 r.need(e, "log", str, where), kind))  # fmt: skip
        ens = [EnsembleEntry(*(r.need(e, k, str, f"ensembles[{i}]") for k in ("scenario", "controller", "table",
                                                                                "logs")))
               for i, e in enumerate(r.need(d, "ensembles", list))]  # fmt: skip
        seeds = r.need(d, "seeds", list)
        if not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds):
            raise LogError(f"{path}: study plan field 'seeds' must be a list of integers")
        mp = d.get("map")
        if mp is not None and not (isinstance(mp, dict) and isinstance(mp.get("dir"), str)):
            raise LogError(f"{path}: study plan field 'map' must be null or {{'dir': str, 'quick': bool}}")
        loops = d.get("loops")
        if loops is not None and not isinstance(loops, str):
            raise LogError(f"{path}: study plan field 'loops' must be null or a file name")
        plant = d.get("plant")
        if plant is not None and not isinstance(plant, dict):
            raise LogError(f"{path}: study plan field 'plant' must be null or a table of plant parameters")
        plan = cls(
            title=str(d.get("title", "ricsmc study")),
            sections=sections,
            runs=tuple(runs),
            ensembles=tuple(ens),
            seeds=tuple(int(s) for s in seeds),
            duration_scale=float(r.number(d, "duration_scale", 1.0)),
            log_every=int(r.number(d, "log_every", 10)),
            band_hz=float(r.number(d, "band_hz", 10.0)),
            margin_rel=float(r.number(d, "margin_rel", 0.05)),
            map_dir=None if mp is None else mp["dir"],
            map_quick=bool(mp.get("quick", True)) if mp else True,
            loops=loops,
            version=str(d.get("version", "")),
            plant=plant,
        )
        plan.check(path)
        return plan

    def check(self, path: Path | str) -> None:
        """Every configuration has its runs and ensembles in the plan; raises :class:`LogError` otherwise."""
        planned = {(r.scenario, r.controller, r.kind) for r in self.runs}
        ensembles = {(e.scenario, e.controller) for e in self.ensembles}
        for s in self.sections:
            where = f"section {s.name!r}"
            for key in ("sim", "ballast"):
                value = getattr(s, key)
                if value is not None and value not in s.scenarios:
                    raise LogError(f"{path}: study plan {where}: {key} = {value!r} is not one of its scenarios")
            for name, pair in s.configs.items():
                for c in pair:
                    for sc in s.scenarios:
                        if (sc, c, "detail") not in planned:
                            raise LogError(f"{path}: study plan configuration {name!r} needs run {sc} / {c}, "
                                           "not in 'runs'")  # fmt: skip
                    for sc in s.ensembles:
                        if (sc, c) not in ensembles:
                            raise LogError(f"{path}: study plan configuration {name!r} needs the ensemble "
                                           f"{sc} / {c}, not in 'ensembles'")  # fmt: skip
                    if s.zoom is not None and s.ballast is not None and (s.ballast, c, "zoom") not in planned:
                        raise LogError(f"{path}: study plan configuration {name!r} needs the zoom log of "
                                       f"{s.ballast} / {c}, not in 'runs'")  # fmt: skip


class _Fields:
    """Typed field access on the JSON of one plan file, each error naming the file and the field."""

    def __init__(self, path: Path):
        self.path = path

    def need(self, d: Any, key: str, kind: type | tuple[type, ...], where: str = "") -> Any:
        name = f"{where}.{key}" if where else key
        if not isinstance(d, dict) or key not in d:
            raise LogError(f"{self.path}: study plan field {name!r} missing")
        if not isinstance(d[key], kind) or isinstance(d[key], bool) and kind is not bool:
            raise LogError(f"{self.path}: study plan field {name!r} has the wrong type ({type(d[key]).__name__})")
        return d[key]

    def number(self, d: dict[str, Any], key: str, default: float) -> float:
        v = d.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
            raise LogError(f"{self.path}: study plan field {key!r} must be a number > 0, got {v!r}")
        return float(v)

    def strings(self, d: Any, key: str, where: str) -> tuple[str, ...]:
        v = self.need(d, key, list, where)
        if not all(isinstance(x, str) for x in v):
            raise LogError(f"{self.path}: study plan field '{where}.{key}' must be a list of strings")
        return tuple(v)

    def section(self, d: Any, where: str) -> Section:
        configs: dict[str, tuple[str, str]] = {}
        for name, pair in self.need(d, "configs", dict, where).items():
            if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(c, str) for c in pair)):
                raise LogError(f"{self.path}: study plan field '{where}.configs.{name}' must be [RIC-ISMC, DOB-SMC]")
            configs[str(name)] = (pair[0], pair[1])
        ballast = d.get("ballast")
        zoom = d.get("zoom")
        if ballast is not None and not isinstance(ballast, str):
            raise LogError(f"{self.path}: study plan field '{where}.ballast' must be null or a scenario name")
        if zoom is not None and not (
            isinstance(zoom, list) and len(zoom) == 2 and all(isinstance(v, (int, float)) for v in zoom)
        ):
            raise LogError(f"{self.path}: study plan field '{where}.zoom' must be null or [t_start, t_end]")
        psi = d.get("loop_psi_deg", [])
        if not (isinstance(psi, list) and all(isinstance(v, (int, float)) for v in psi)):
            raise LogError(f"{self.path}: study plan field '{where}.loop_psi_deg' must be a list of numbers")
        return Section(
            name=self.need(d, "name", str, where), title=str(d.get("title", "")),
            profile=str(d.get("profile", "")), configs=configs, scenarios=self.strings(d, "scenarios", where),
            ensembles=self.strings(d, "ensembles", where), sim=self.need(d, "sim", str, where), ballast=ballast,
            zoom=None if zoom is None else (float(zoom[0]), float(zoom[1])),
            loop_psi_deg=tuple(float(v) for v in psi), notes=tuple(str(n) for n in d.get("notes", [])),
        )  # fmt: skip


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def find_inputs(source: str | Path | Sequence[str | Path]) -> tuple[StudyPlan | None, list[Path]]:
    """The study plan (None for a plain folder of logs or a list of files) and the log files to read.

    ``source`` is a study folder (its logs in ``logs/``), a folder of logs, or a sequence of log files.
    With a plan, the logs are the plan's runs (detailed and zoom), in its order, and every file the plan
    names (ensemble tables, ``loops.json``, the map's ``paper_map.json``) is checked to exist; else every
    ``*.parquet`` of the folder, sorted.
    """
    if not isinstance(source, (str, Path)):
        files = [Path(p) for p in source]
        for p in files:
            if not p.is_file():
                raise LogError(f"{p}: no such log file")
        if not files:
            raise LogError("no logs given")
        return None, files
    root = Path(source)
    if not root.is_dir():
        raise LogError(f"{root}: no such folder")
    sub = root / "logs"
    if sub.is_dir() and ((sub / PLAN_FILE).is_file() or any(sub.glob(f"*{LOG_SUFFIX}"))):
        root = sub
    if (root / PLAN_FILE).is_file():
        plan_file = root / PLAN_FILE
        plan = StudyPlan.from_file(plan_file)
        files = [root / r.log for r in plan.runs]
        for r, p in zip(plan.runs, files, strict=True):
            if not p.is_file():
                raise LogError(f"{p}: log of run {r.scenario} / {r.controller} listed in {plan_file} is missing")
        for e in plan.ensembles:
            if not (root / e.table).is_file():
                raise LogError(f"{root / e.table}: table of ensemble {e.scenario} / {e.controller} listed in "
                               f"{plan_file} is missing")  # fmt: skip
        if plan.loops is not None and not (root / plan.loops).is_file():
            raise LogError(f"{root / plan.loops}: loop analysis listed in {plan_file} is missing")
        if plan.map_dir is not None and not (root / plan.map_dir / "paper_map.json").is_file():
            raise LogError(f"{root / plan.map_dir / 'paper_map.json'}: map listed in {plan_file} is missing")
        return plan, files
    files = sorted(root.glob(f"*{LOG_SUFFIX}"))
    if not files:
        raise LogError(f"no ricsmc logs (*{LOG_SUFFIX}) found in {Path(source)}")
    return None, files


def load_log(path: Path) -> Any:
    """The :class:`~ricsmc.sim.result.SimResult` of one Parquet log, checked to hold what a report needs.

    Raises :class:`LogError` when the file is not a Parquet file, lacks ricsmc metadata, misses a column
    the logger writes, or has no full-rate metrics of both axes.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ..sim.result import read_result

    try:
        schema = pq.read_schema(path)
    except (pa.ArrowException, OSError) as exc:
        raise LogError(f"{path}: not a ricsmc log (not a readable Parquet file: {_first_line(exc)})") from None
    keys = {k.decode() for k in (schema.metadata or {})}
    for key in _META:
        if f"ricsmc.{key}" not in keys:
            raise LogError(f"{path}: not a ricsmc log (metadata key 'ricsmc.{key}' missing)")
    if "t" not in schema.names:
        raise LogError(f"{path}: log is missing columns: t")
    try:
        result = read_result(path)
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise LogError(f"{path}: cannot rebuild the run from the log ({_first_line(exc)})") from None
    # the columns the logger writes for this profile (read_result fills absent ones with NaN)
    missing = [c for c in result.columns() if c not in schema.names]
    if missing:
        raise LogError(f"{path}: log is missing columns: {', '.join(missing)}")
    if not result.metrics:
        raise LogError(f"{path}: log has no full-rate metrics (metadata 'ricsmc.metrics' missing or empty)")
    axes = {r.get("axis"): r for r in result.metrics}
    for axis in ("psi", "phi"):
        row = axes.get(axis)
        if row is None:
            raise LogError(f"{path}: metadata 'ricsmc.metrics' has no row for axis {axis!r}")
        lacking = [k for k in METRIC_KEYS if k not in row]
        if lacking:
            raise LogError(f"{path}: metadata 'ricsmc.metrics' of axis {axis!r} lacks {', '.join(lacking)}")
    return result


def read_ensemble_of(path: Path, scenario: str, controller: str) -> Any:
    """The :class:`~ricsmc.sim.ensemble.EnsembleResult` of a table that must hold ``scenario`` / ``controller``
    (:class:`LogError` when it is not an ensemble table or holds another pair)."""
    import pyarrow as pa

    from ..sim.ensemble_result import EnsembleResult

    try:
        ens = EnsembleResult.read_parquet(path)
    except (pa.ArrowException, OSError, ValueError, KeyError, TypeError) as exc:
        raise LogError(f"{path}: not a ricsmc ensemble table ({_first_line(exc)})") from None
    if (ens.scenario.name, ens.controller) != (scenario, controller):
        raise LogError(f"{path}: holds the ensemble {ens.scenario.name} / {ens.controller}, but {PLAN_FILE} lists "
                       f"it for {scenario} / {controller}")  # fmt: skip
    return ens


def load_ensemble(path: Path, scenario: str, controller: str, seeds: Sequence[int]) -> Any:
    """The :class:`~ricsmc.sim.ensemble.EnsembleResult` of a table, checked against the plan's entry.

    Raises :class:`LogError` when the file is not an ensemble table, holds another scenario or controller,
    or was run on other seeds than the plan's (the comparisons pair runs by seed).
    """
    ens = read_ensemble_of(path, scenario, controller)
    got = [int(s) for s in ens.seeds]
    if got != [int(s) for s in seeds]:
        raise LogError(f"{path}: ensemble seeds {_seed_text(got)} differ from the plan's {_seed_text(seeds)}")
    return ens


def _seed_text(seeds: Sequence[int]) -> str:
    s = list(seeds)
    if len(s) > 4:
        return f"[{s[0]}, {s[1]}, ..., {s[-1]}] ({len(s)} seeds)"
    return str(s)


def read_map(path: Path) -> dict[str, Any]:
    """The study's map section from its summary ``paper_map.json`` (written by
    :func:`ricsmc.analysis.paper_map.paper_map`): ``title``, ``paragraph``, ``figures`` and ``csv`` file names.
    A map written before 0.3 has no title or CSV list; the map's own names are used."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        return {"title": str(data.get("title", "Why the paper's gains fail: the map over the motor time constants")),
                "figures": [str(f) for f in data["figures"]], "paragraph": str(data["paragraph"]),
                "csv": [str(f) for f in data.get("csv", ("paper_map_grid.csv", "paper_map_runs.csv",
                                                          "paper_map_diagonal.csv"))]}  # fmt: skip
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise LogError(f"{path}: not a readable map summary ({type(exc).__name__}: {str(exc)[:200]})") from None
