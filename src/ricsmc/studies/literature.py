"""Run phase of the study's "literature baselines" section (the report phase: :mod:`ricsmc.report.literature`).

For each section of the plan, every feedback controller made for its profile
(:func:`ricsmc.studies.compare.default_controllers` of the section's sim scenario: on the CE 150 the paper's two
laws in every configuration, the actuator-aware RIC-ISMC, and the baselines pid, dob, fuzzy, lqg, plq, mpc) runs
over the same seeds with random uncertainty, exactly as ``ricsmc compare`` runs them. The files it writes are
listed in :mod:`ricsmc.report.literature`.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..report.inputs import LogError, Section, load_ensemble
from ..report.literature import BASELINES_DIR, BASELINES_FILE, BASELINES_FORMAT, table_path
from ..scenario import Scenario

__all__ = ["run_baselines"]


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
            rel = table_path(sc.name, name)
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
