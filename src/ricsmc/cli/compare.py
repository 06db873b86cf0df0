"""``ricsmc compare``: several controllers on one scenario over the same seeds (:mod:`ricsmc.studies.compare`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, TaskID, TextColumn, TimeElapsedColumn

from .._config import ConfigError
from ..io.paths import OutputError, prepare_out
from ._common import (
    EXIT_INTERRUPTED,
    FitTable,
    _fail,
    _num,
    _shown,
    app,
    check_scenario,
    console,
    parse_overrides,
    progress_bar,
)
from .mc import MAX_WORKERS, _int_option

MAX_SEEDS = 100_000


@app.command()
def compare(
    scenario: Annotated[str, typer.Argument(help="shipped scenario name or path of a TOML file")],
    controllers: Annotated[
        str | None,
        typer.Option(
            "--controllers",
            "-c",
            help="comma-separated controller names (default: every feedback "
            "controller made for the scenario's profile)",
        ),
    ] = None,  # fmt: skip
    seeds: Annotated[
        str, typer.Option("--seeds", "-n", metavar="N", help=f"seeds per controller, 1..{MAX_SEEDS}")
    ] = "8",
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder")] = Path("out/compare"),
    workers: Annotated[
        str | None, typer.Option("--workers", "-w", metavar="W", help="local processes (default: every core)")
    ] = None,
    no_figures: Annotated[bool, typer.Option("--no-figures", help="skip the overlay runs and figures")] = False,
    overrides: Annotated[
        list[str] | None, typer.Option("--set", help="override KEY=VALUE, e.g. --set duration=60")
    ] = None,
) -> None:
    """Run every named controller on SCENARIO over N paired seeds; write a ranked table, overlays and HTML."""
    check_scenario(scenario)  # a typo fails before the heavy imports (cold start, issue 15)
    from ..scenario import load_scenario
    from ..studies.compare import TIME_COLUMN
    from ..studies.compare import compare as run_compare

    n = _int_option("--seeds", seeds, 1, MAX_SEEDS)
    w = None if workers is None else _int_option("--workers", workers, 1, MAX_WORKERS)
    names = None
    if controllers is not None:
        names = [c.strip() for c in controllers.split(",") if c.strip()]
        if not names:
            raise _fail(f"--controllers must name at least one controller, got {controllers!r}")
    try:
        sc = load_scenario(scenario, parse_overrides(overrides))
        prepare_out(out)  # a file, an unwritable or a NUL-containing --out fails here, before any run
        columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
        with progress_bar(*columns, transient=True) as bar:
            tasks: dict[str, TaskID] = {}

            def progress(name: str, done: int, total: int) -> None:
                if name not in tasks:
                    tasks[name] = bar.add_task(f"{sc.name} / {name}", total=total)
                bar.update(tasks[name], completed=done)

            res = run_compare(sc, names, seeds=n, out_dir=out, workers=w, figures=not no_figures,
                              progress=progress)  # fmt: skip
    except (ConfigError, OutputError) as exc:
        raise _fail(str(exc)) from None
    except KeyboardInterrupt:
        raise _fail(f"the comparison was stopped; nothing was written to {out} for the unfinished controllers",
                    EXIT_INTERRUPTED) from None  # fmt: skip
    except OSError as exc:  # writing the results (a full disk, a folder removed meanwhile)
        raise _fail(f"--out {str(out)!r}: {exc.strerror or exc}") from None
    table = FitTable(title=f"{res.scenario.name}: {len(res.seeds)} seeds, uncertainty {res.scenario.uncertainty.mode} "
                        "(medians over the finished runs)")  # fmt: skip
    table.add_column("#", justify="right")
    table.add_column("controller", no_wrap=True)
    unit = sc.profile.input_unit
    heads = ("IAE total [deg·s]", "unfinished", "IAE psi [deg·s]", "IAE phi [deg·s]", f"hf psi [{unit}]",
             f"hf phi [{unit}]", "loop [us/Ts]")  # fmt: skip
    for head in heads:
        table.add_column(escape(head), justify="right")  # rich would read "[deg·s]" as markup
    by = {(r["controller"], r["axis"]): r for r in res.rows}
    for item in res.ranking:
        c = item["controller"]
        p, f = by[(c, "psi")], by[(c, "phi")]
        table.add_row(
            str(item["rank"]),
            escape(c),
            _num(_shown(item["score"], "rad*s")),
            f"{item['n_unfinished']}/{item['n_runs']}",
            _num(_shown(p["iae"], "rad*s")),
            _num(_shown(f["iae"], "rad*s")),
            _num(p["hf_rms"]),
            _num(f["hf_rms"]),
            _num(p[TIME_COLUMN]),
        )
    console.print(table)
    console.print(f"table: {res.csv}\nreport: {res.html}", highlight=False, soft_wrap=True)
