"""The paper study's "literature baselines" section: every controller ranked on each section's sim scenario.

Run phase (:func:`ricsmc.studies.literature.run_baselines`, called by :func:`ricsmc.studies.paper.run_study`):
for each section of the plan, every feedback controller made for its profile runs over the same seeds with random
uncertainty, exactly as ``ricsmc compare`` runs them. Written next to the study's plan::

    logs/baselines/baselines.json                     what was run: format, seeds, per section the scenario,
                                                      the controllers and their tables (relative paths)
    logs/baselines/{scenario}__{controller}.parquet   one ensemble table per controller (EnsembleResult)

Report phase (:func:`read_baselines`, :func:`baselines_view`, called by
:func:`ricsmc.report.build.build_report`): the tables are read back, checked (scenario, controller, seeds),
ranked by :func:`ricsmc.report.ranking.rank_ensembles` -- the ranking of ``ricsmc compare``, the same code --
and written as ``baselines_{section}.csv`` (the columns of ``compare.csv``) and an HTML section. No
simulation: a report rebuilt by ``ricsmc report`` holds the same section.

A study folder without ``baselines.json`` (run with ``baseline_seeds = 0``, or older) has no such section.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .inputs import LogError, load_ensemble

__all__ = ["read_baselines", "table_path", "baselines_view", "csv_name", "BaselineSection", "BASELINES_DIR",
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


def table_path(scenario: str, controller: str) -> str:
    """Path of a baseline's ensemble table, relative to the study's log folder."""
    return f"{BASELINES_DIR}/{scenario}__{controller}.parquet"


def read_baselines(log_dir: Path) -> list[BaselineSection] | None:
    """The ranked sections of ``log_dir/baselines/baselines.json``, None when the study has none. Every table is
    checked to exist and to hold its scenario, controller and the listed seeds (:class:`LogError` otherwise)."""
    from .ranking import rank_ensembles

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


def baselines_view(secs: Sequence[BaselineSection], out: Path) -> dict[str, Any]:
    """What the report's "Literature baselines" section (template ``_study_baselines.html.j2``) shows; writes
    ``baselines_{section}.csv`` into ``out``."""
    from .ranking import ranking_view, write_csv

    n = len(secs[0].seeds)
    sections = []
    for s in secs:
        name = csv_name(s.section)
        write_csv(out / name, s.rows)
        sections.append({"title": s.title or s.section, "scenario": s.scenario, "n_controllers": len(s.ranked),
                         "wall": f"{s.wall_time:.0f}", "csv": name,
                         "ranking": ranking_view(s.ranking, s.rows, n, level=4)})  # fmt: skip
    return {"n": n, "first": secs[0].seeds[0], "last": secs[0].seeds[-1], "sections": sections}
