"""``ricsmc paper``: the paper study over seeds."""

from __future__ import annotations

import signal
import threading
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn

from .._config import ConfigError
from ._common import EXIT_INTERRUPTED, _claims_table, _fail, _metrics_table, app, console, progress_bar


@app.command()
def paper(
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder")] = Path("out/paper"),
    seeds: Annotated[
        int, typer.Option("--seeds", "-n", min=1, max=100_000, help="seeded runs per scenario and controller")
    ] = 32,
    workers: Annotated[
        int | None, typer.Option("--workers", "-w", min=1, help="processes of the ensembles (default: all cores)")
    ] = None,
    log_every: Annotated[int, typer.Option("--log-every", min=1, help="decimation of the detailed logs")] = 10,
    duration_scale: Annotated[
        float, typer.Option("--duration-scale", min=1e-6, help="factor on every scenario's duration and ballast move")
    ] = 1.0,
    plant: Annotated[
        Path | None,
        typer.Option("--plant", help="parameter file ([plant] table, e.g. from `ricsmc ident`) for twin and models"),
    ] = None,
    quick_map: Annotated[bool, typer.Option("--quick-map", help="the map on its CI-scale grids")] = False,
    force: Annotated[bool, typer.Option("--force", help="replace a study of another plan in --out")] = False,
    baseline_seeds: Annotated[
        int,
        typer.Option(
            "--baseline-seeds",
            min=0,
            help="seeds of the literature baselines (every controller ranked on each sim scenario); 0: none",
        ),
    ] = 8,
) -> None:
    """Run the paper study, then build its report from the files alone.

    Run phase: detailed runs at each scenario's seed, full-rate zoom logs of the ballast test, seeded
    ensembles (the same seeds for both controllers), loop margins and the map. Report phase: Figs. 8-12,
    sigma, bands over seeds, Bode plots, claims.csv with intervals, metrics.csv, report.html. A folder
    holding the same plan is resumed; 200 seeds: --seeds 200 (about 6 times the ensemble time of 32).
    """
    from ..studies.paper import paper_sections, run_paper_study

    try:
        from ..ident._output import read_plant_file

        plant_table = None if plant is None else read_plant_file(plant)
    except ConfigError as exc:
        raise _fail(str(exc)) from None

    sections = paper_sections()
    n_runs = sum(len(s.scenarios) * len(s.controllers) + (len(s.controllers) if s.ballast else 0) for s in sections)
    n_ens = sum(len(s.ensembles) * len(s.controllers) for s in sections) * seeds
    total = n_runs + n_ens + 4  # loops, map, figures, report
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    # Ctrl-C raises KeyboardInterrupt where it lands; one that lands in a finaliser (e.g. llvmlite's while numba
    # compiles) is swallowed, so it is also remembered and raised again at the study's next event
    requested: list[bool] = []

    def on_sigint(_signum: int, _frame: Any) -> None:
        requested.append(True)
        raise KeyboardInterrupt

    previous = (
        signal.signal(signal.SIGINT, on_sigint) if threading.current_thread() is threading.main_thread() else None
    )
    try:
        with progress_bar(*columns, transient=False) as bar:
            task = bar.add_task("paper study", total=total)

            def hook(msg: str) -> None:
                if requested:
                    raise KeyboardInterrupt
                event, _, rest = msg.partition(" ")
                if event == "runs":
                    bar.advance(task, int(rest.split(" ", 1)[0]))
                elif event == "reused" and rest.startswith("ensemble"):
                    bar.advance(task, seeds)
                elif event in ("ok", "degraded", "diverged", "reused", "loops", "map", "figures", "report"):
                    bar.advance(task)
                if event == "diverged":
                    bar.console.print(f"[yellow]{escape(msg)}[/yellow]", highlight=False)
                bar.update(task, description=escape(msg[:60]))

            res = run_paper_study(out, progress=hook, seeds=seeds, workers=workers, log_every=log_every,
                                  duration_scale=duration_scale, map_quick=quick_map, force=force,
                                  plant=plant_table, baseline_seeds=baseline_seeds)  # fmt: skip
    except ConfigError as exc:
        raise _fail(f"{exc} (see {out / 'run.log'})") from None
    except KeyboardInterrupt:
        raise _fail(f"the finished runs are kept in {out / 'logs'}; the same command resumes from them (see "
                    f"{out / 'run.log'})", EXIT_INTERRUPTED) from None  # fmt: skip
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    console.print(_metrics_table(res.rows, "detailed runs (each scenario's seed)", with_run=True))
    console.print(_claims_table(res.claims))
    console.print(
        f"report: {res.report}\nclaims: {res.claims_csv}\nmetrics: {res.metrics_csv}\nrun log: {res.run_log}\n"
        f"wall time: run phase {res.run_wall_time:.0f} s, report phase {res.report_wall_time:.0f} s",
        highlight=False,
    )
