"""``compare``: several controllers on one scenario over the same seeds, ranked with bootstrap intervals.

Every controller runs the scenario once per seed with :func:`ricsmc.sim.ensemble.simulate_many` under the same
seeds (paired runs: seed s draws the same plant from the uncertainty box, the same sensor noise, the same wind
for every controller). Then, written into ``out_dir``::

    compare.csv      one row per controller and axis, ranked: the median over the seeds of every metrics.csv
                     metric, the loop's wall time per period, and their percentile bootstrap intervals
    compare.html     the ranking in words, the table, the figures
    compare_*.png    overlays of one seeded run (the first seed) per controller: angles and errors per axis, inputs

**Ranking.** Per run the score is the total IAE, iae_psi + iae_phi [rad s]. Controllers are ranked by the
number of runs that did not finish (fewer first), then by the median score. Each is compared with the first and
with the next one by :func:`ricsmc.report.verdicts.compare_paired` on the paired scores (margin 5 % of the
other's median): "yes" = lower by more than the margin, "no" = higher, "tie", or "inconclusive" (more seeds
needed, or a pair with an unfinished run).

**Timing.** ``loop_us_per_period`` is the wall time of the run's compiled loop (``SimResult.wall_time``, the
ensemble's ``loop_time``) divided by the number of periods: plant integration, law, actuator stage and metrics
together, on the machine and load of the run. It is a measurement, not a property of the law (the law alone:
``benchmarks/bench_baselines.py``). It is the only part of the output that differs between repeated runs.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._config import ConfigError
from ..laws import get_law
from ..plants import DEFAULT_PROFILE
from ..report.ranking import MARGIN_REL, TIME_COLUMN, _write_csv, rank_ensembles, ranking_blocks, write_csv
from ..scenario import Scenario, load_scenario
from ..sim.ensemble import EnsembleResult, simulate_many
from ..sim.ensemble_result import METRIC_UNITS

__all__ = ["compare", "CompareOutput", "default_controllers", "rank_ensembles", "ranking_blocks", "write_csv",
           "PRESETS_PROFILE", "TIME_COLUMN", "CSV_FILE", "HTML_FILE"]  # fmt: skip

#: the profile the presets of ``scenarios/controllers.toml`` are made for
PRESETS_PROFILE = DEFAULT_PROFILE
CSV_FILE = "compare.csv"
HTML_FILE = "compare.html"
MAX_LOG_ROWS = 50_000  # rows kept per overlay run


@dataclass
class CompareOutput:
    """What :func:`compare` ran and wrote."""

    scenario: Scenario  # as run (uncertainty mode of the comparison)
    controllers: list[str]  # ranked
    seeds: np.ndarray
    ensembles: dict[str, EnsembleResult]
    rows: list[dict[str, Any]]  # the rows of compare.csv
    ranking: list[dict[str, Any]]  # per controller: rank, score, failures, verdicts
    figures: list[dict[str, str]]
    csv: Path
    html: Path


def _presets() -> dict[str, Any]:
    from ..scenario import scenario_from_dict

    return dict(scenario_from_dict({}).controllers)


def default_controllers(sc: Scenario) -> list[str]:
    """The controllers of ``sc`` made for its profile, whose law is a feedback law.

    On the presets' profile (CE 150) that is every controller of the scenario; on another profile only those
    the scenario defines itself or changes ([controllers.NAME] tables, e.g. the TRMS presets of trms-hover).
    """
    presets = _presets() if sc.plant.profile != PRESETS_PROFILE else {}
    out = []
    for name, cfg in sc.controllers:
        if not get_law(cfg.kind).feedback:
            continue
        if sc.plant.profile == PRESETS_PROFILE or presets.get(name) != cfg:
            out.append(name)
    return out


def _figures(sc: Scenario, ranked: list[str], seed: int, out: Path) -> list[dict[str, str]]:
    from ..report import figures as F
    from ..sim.simulator import simulate

    every = max(1, math.ceil(sc.n_periods / MAX_LOG_ROWS))
    runs = {name: simulate(sc, name, seed=seed, raise_on_failure=False, log_every=every) for name in ranked}
    specs: tuple[tuple[str, str, Callable[..., Any], str | None], ...] = (
        ("compare_elevation.png", "Elevation", F.fig_angles, "psi"),
        ("compare_azimuth.png", "Azimuth", F.fig_angles, "phi"),
        ("compare_elevation_error.png", "Elevation tracking error", F.fig_errors, "psi"),
        ("compare_azimuth_error.png", "Azimuth tracking error", F.fig_errors, "phi"),
        ("compare_inputs.png", "Inputs", F.fig_inputs, None),
    )
    figs = []
    for fname, what, fn, axis in specs:
        title = f"{what}, {sc.name}, seed {seed}"
        if axis is None:
            fn(runs, out / fname, title)
        else:
            fn(runs, axis, out / fname, title)
        figs.append({"file": fname, "title": title,
                     "caption": f"{what} of one run per controller, the same seed {seed} (the same drawn plant, "
                                f"noise and wind) for all; logged every {every} periods."})  # fmt: skip
    return figs


def _write_html(path: Path, sc: Scenario, out: CompareOutput, notes: list[str]) -> Path:
    """compare.html from the template ``compare.html.j2`` of the report package (autoescaped)."""
    from ..report.html import write_html
    from ..report.ranking import ranking_view

    return write_html(
        path,
        "compare.html.j2",
        title=f"compare: {sc.name}",
        scenario=sc.name,
        notes=notes,
        ranking=ranking_view(out.ranking, out.rows, len(out.seeds)),
        figures=out.figures,
    )


def compare(
    scenario: Scenario | str | Path,
    controllers: Sequence[str] | None = None,
    *,
    seeds: int | Sequence[int] = 8,
    out_dir: str | Path = "out/compare",
    workers: int | None = None,
    figures: bool = True,
    progress: Callable[[str, int, int], None] | None = None,
) -> CompareOutput:
    """Run ``controllers`` (default :func:`default_controllers`) on ``scenario`` over ``seeds`` and write the
    ranked table, the overlay figures and ``compare.html`` into ``out_dir`` (module docstring).

    The uncertainty is drawn at random per seed ("random" mode at the scenario's level). The same seeds give
    the same tables, figures and HTML but for the timing column. ``progress(controller, done, total)`` is
    called after each finished chunk of runs.
    """
    sc = load_scenario(scenario) if isinstance(scenario, (str, Path)) else scenario
    if not isinstance(sc, Scenario):
        raise ConfigError(f"scenario must be a Scenario, a shipped name or a TOML path, got {type(sc).__name__}")
    names = list(controllers) if controllers is not None else default_controllers(sc)
    if not names:
        raise ConfigError(f"controllers: scenario {sc.name!r} has no feedback controller for profile "
                          f"{sc.plant.profile!r}; name some with --controllers")  # fmt: skip
    if len(set(names)) != len(names):
        raise ConfigError(f"controllers must not repeat a name, got {', '.join(names)}")
    made = default_controllers(sc)
    for n in names:
        cfg = sc.controller_config(n)  # unknown names raise, listing the available ones
        if not get_law(cfg.kind).feedback:
            raise ConfigError(f"controllers: {n!r} is an input schedule ({cfg.kind}), not a feedback controller")
        if n not in made:  # a CE 150 preset inherited by a scenario of another profile: gains in the wrong units
            raise ConfigError(f"controllers: {n!r} is a {PRESETS_PROFILE} preset (scenarios/controllers.toml), not "
                              f"made for profile {sc.plant.profile!r}; made for it: {', '.join(made)} (or define "
                              f"[controllers.{n}] in the scenario)")  # fmt: skip
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    ens: dict[str, EnsembleResult] = {}
    for n in names:
        cb = None if progress is None else (lambda done, total, n=n: progress(n, done, total))
        ens[n] = simulate_many(sc, n, seeds=seeds, workers=workers, uncertainty="random", progress=cb)
    run_sc = ens[names[0]].scenario
    seed_list = ens[names[0]].seeds
    ranked, rows, ranking = rank_ensembles(ens)
    figs = _figures(run_sc, ranked, int(seed_list[0]), out) if figures else []
    csv_path = _write_csv(out / CSV_FILE, rows)
    res = CompareOutput(run_sc, ranked, seed_list, ens, rows, ranking, figs, csv_path, out / HTML_FILE)
    unc = run_sc.uncertainty
    notes = [
        f"{len(seed_list)} seeds ({int(seed_list[0])} … {int(seed_list[-1])}), the same for every controller; "
        f"uncertainty {unc.mode} within ±{100 * unc.level:g} % on {', '.join(unc.parameters)}.",
        f"Score: total IAE = iae_psi + iae_phi per run; controllers with unfinished runs rank below; verdicts are "
        f"paired over seeds ({100 * MARGIN_REL:g} % margin, ricsmc.report.verdicts).",
        f"{TIME_COLUMN}: loop wall time per period (plant + law + actuator + metrics), measured; "
        f"{time.perf_counter() - t0:.0f} s for the whole comparison.",
        f"Units as in metrics.csv ({', '.join(f'{k} [{METRIC_UNITS[k]}]' for k in ('iae', 'max_abs_error'))}, …).",
    ]
    _write_html(res.html, run_sc, res, notes)
    return res
