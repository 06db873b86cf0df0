"""The paper study's "literature baselines" section: every controller ranked on each section's sim scenario.

Run phase (:func:`run_baselines`, called by :func:`ricsmc.report.study.run_study`): for each section of the
plan, every feedback controller made for its profile (:func:`ricsmc.report.compare.default_controllers` of the
section's sim scenario: on the CE 150 the paper's two laws in every configuration, the actuator-aware RIC-ISMC,
and the baselines pid, dob, fuzzy, lqg, plq, mpc) runs over the same seeds with random uncertainty, exactly as
``ricsmc compare`` runs them. Written next to the study's plan::

    logs/baselines/baselines.json                     what was run: format, seeds, per section the scenario,
                                                      the controllers and their tables (relative paths)
    logs/baselines/{scenario}__{controller}.parquet   one ensemble table per controller (EnsembleResult)

Report phase (:func:`read_baselines`, :func:`baselines_blocks`, called by
:func:`ricsmc.report.build.build_report`): the tables are read back, checked (scenario, controller, seeds),
ranked by :func:`ricsmc.report.compare.rank_ensembles` -- the ranking of ``ricsmc compare``, the same code --
and written as ``baselines_{section}.csv`` (the columns of ``compare.csv``) and an HTML section. No
simulation: a report rebuilt by ``ricsmc report`` holds the same section.

A study folder without ``baselines.json`` (run with ``baseline_seeds = 0``, or older) has no such section.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..scenario import Scenario
from .inputs import LogError, Section, load_ensemble

__all__ = ["run_baselines", "read_baselines", "baselines_blocks", "BaselineSection", "BASELINES_DIR",
           "BASELINES_FILE", "BASELINES_FORMAT"]  # fmt: skip

BASELINES_DIR = "baselines"
BASELINES_FILE = "baselines.json"
BASELINES_FORMAT = "ricsmc.baselines/1"


@dataclass
class BaselineSection:
    """The ranked comparison of one section, as read back from its files."""

    section: str
    title: str
    scenario: str
    seeds: list[int]
    ensembles: dict[str, Any]  # controller -> EnsembleResult, in run order
    ranked: list[str]
    rows: list[dict[str, Any]]  # the rows of compare.csv
    ranking: list[dict[str, Any]]
    wall_time: float  # s, the run phase of this section's ensembles


def _table(scenario: str, controller: str) -> str:
    return f"{BASELINES_DIR}/{scenario}__{controller}.parquet"


def run_baselines(
    log_dir: Path,
    sections: Sequence[Section],
    scenarios: Mapping[str, Scenario],
    seeds: Sequence[int],
    *,
    workers: int | None = None,
    resume: bool = False,
    log: Callable[[str], Any] = lambda _m: None,
    notify: Callable[[str], Any] = lambda _m: None,
) -> Path:
    """Run every default controller of each section's sim scenario over ``seeds`` (module docstring) and write
    the tables and ``baselines.json`` into ``log_dir/baselines``. With ``resume`` a table already holding the
    same scenario, controller and seeds is kept."""
    from ..sim.ensemble import simulate_many
    from .compare import default_controllers

    folder = log_dir / BASELINES_DIR
    folder.mkdir(parents=True, exist_ok=True)
    doc: dict[str, Any] = {"format": BASELINES_FORMAT, "seeds": [int(s) for s in seeds], "sections": []}
    for sec in sections:
        sc = scenarios[sec.sim]
        names = default_controllers(sc)
        t0 = time.perf_counter()
        tables: list[str] = []
        entry: dict[str, Any] = {"section": sec.name, "title": sec.title, "scenario": sc.name, "controllers": names,
                                 "tables": tables}  # fmt: skip
        for name in names:
            rel = _table(sc.name, name)
            path = log_dir / rel
            tables.append(rel)
            what = f"{sc.name} / {name}"
            if resume and path.is_file():
                try:
                    load_ensemble(path, sc.name, name, seeds)
                    notify(f"reused baseline {what}: {rel}")
                    log(f"reused baseline {what}: {rel}")
                    continue
                except LogError:
                    pass
            log(f"start baseline {what}: {len(seeds)} seeds, random uncertainty")
            ens = simulate_many(sc, name, seeds=list(seeds), workers=workers, uncertainty="random")
            ens.to_parquet(path)
            msg = (f"baseline {what}: {ens.n_runs} runs in {ens.wall_time:.1f} s, {len(ens.failures())} did not "
                   f"finish; {rel}")  # fmt: skip
            log(msg)
            notify(msg)
        entry["wall_time"] = time.perf_counter() - t0
        doc["sections"].append(entry)
    path = folder / BASELINES_FILE
    path.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return path


def read_baselines(log_dir: Path) -> list[BaselineSection] | None:
    """The ranked sections of ``log_dir/baselines/baselines.json``, None when the study has none. Every table is
    checked to exist and to hold its scenario, controller and the listed seeds (:class:`LogError` otherwise)."""
    from .compare import rank_ensembles

    path = log_dir / BASELINES_DIR / BASELINES_FILE
    if not path.is_file():
        return None
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise LogError(f"{path}: not a readable baselines file ({str(exc).splitlines()[0]})") from None
    if not isinstance(doc, dict) or doc.get("format") != BASELINES_FORMAT:
        got = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise LogError(f"{path}: format must be {BASELINES_FORMAT!r}, got {got!r}")
    seeds = doc.get("seeds")
    if not (isinstance(seeds, list) and seeds and all(isinstance(s, int) for s in seeds)):
        raise LogError(f"{path}: field 'seeds' must be a non-empty list of integers")
    out = []
    for i, e in enumerate(doc.get("sections", [])):
        try:
            names, tables, scenario = list(e["controllers"]), list(e["tables"]), str(e["scenario"])
        except (KeyError, TypeError):
            raise LogError(f"{path}: sections[{i}] needs 'scenario', 'controllers' and 'tables'") from None
        if len(names) != len(tables) or not names:
            raise LogError(f"{path}: sections[{i}]: 'controllers' and 'tables' must be non-empty and of one length")
        ens = {}
        for name, rel in zip(names, tables, strict=True):
            p = log_dir / rel
            if not p.is_file():
                raise LogError(f"{p}: table of baseline {scenario} / {name} listed in {path} is missing")
            ens[name] = load_ensemble(p, scenario, name, seeds)
        ranked, rows, ranking = rank_ensembles(ens)
        out.append(BaselineSection(str(e.get("section", "")), str(e.get("title", "")), scenario, list(seeds), ens,
                                   ranked, rows, ranking, float(e.get("wall_time", 0.0))))  # fmt: skip
    return out


def csv_name(section: str) -> str:
    """The report's CSV of a section's ranked table."""
    return f"baselines_{section}.csv"


def baselines_blocks(secs: Sequence[BaselineSection], out: Path) -> list[str]:
    """The report's "Literature baselines" section; writes ``baselines_{section}.csv`` into ``out``."""
    from . import html as H
    from .compare import ranking_blocks, write_csv

    if not secs:
        return []
    n = len(secs[0].seeds)
    blocks = [
        "<h2 id='literature-baselines'>Literature baselines</h2>"
        "<p>Every controller made for the profile -- the paper's RIC-ISMC and DOB-SMC in every configuration, the "
        "actuator-aware RIC-ISMC, and the baselines of the CE 150 literature: PID, DOB control, fuzzy PD+I, LQG, "
        "optimal output LQ (PLQ) and MPC (docs/baselines.md, docs/baselines_model_based.md) -- on the section's "
        f"sim scenario over the same {n} seeds ({secs[0].seeds[0]}..{secs[0].seeds[-1]}, random uncertainty at the "
        "scenario's level: paired runs), ranked as <code>ricsmc compare</code> ranks them (ricsmc.report.compare: "
        "unfinished runs first, then the median total IAE; paired verdicts with a 5 % margin). Read from "
        "logs/baselines/ (no simulation in the report phase).</p>"
    ]
    for s in secs:
        name = csv_name(s.section)
        write_csv(out / name, s.rows)
        blocks.append(f"<h3>{H.esc(s.title or s.section)}: {H.esc(s.scenario)}</h3>"
                      f"<p class='note'>{len(s.ranked)} controllers, {n} seeds each, {s.wall_time:.0f} s of run "
                      f"phase; the table: {H.esc(name)}.</p>")  # fmt: skip
        blocks += ranking_blocks(s.ranking, s.rows, n, level=4)
    return blocks
