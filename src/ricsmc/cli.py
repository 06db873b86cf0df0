"""Command line: ``ricsmc run | scenarios | paper | version`` (typer + rich).

Configuration and simulation errors are printed in red and exit with code 2; a diverged run still writes
its partial log.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from ._config import ConfigError
from .sim.result import SimulationError

app = typer.Typer(
    name="ricsmc",
    help="RIC-based integral sliding mode control on a Humosoft CE 150 digital twin.",
    no_args_is_help=True,
    add_completion=False,
)
console = Console()
err_console = Console(stderr=True)

_SUFFIX = {"parquet": "parquet", "csv": "csv", "mat": "mat"}


def parse_overrides(items: list[str] | None) -> dict[str, Any]:
    """``["duration=5", "plant.T1=0.25"]`` -> ``{"duration": 5, "plant": {"T1": 0.25}}``.

    Values are read as TOML scalars (numbers, booleans, quoted strings, arrays); anything else is a string.
    """
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"--set expects key=value, got {item!r}")
        try:
            value: Any = tomllib.loads(f"v = {raw.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw.strip()
        node = out
        parts = key.split(".")
        for p in parts[:-1]:
            nxt = node.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise ConfigError(f"--set {key}: {p!r} is set both as a value and as a table")
            node = nxt
        node[parts[-1]] = value
    return out


def _fail(msg: str) -> typer.Exit:
    err_console.print(f"[bold red]error:[/bold red] [red]{escape(msg)}[/red]", highlight=False)
    return typer.Exit(code=2)


def _num(v: Any) -> str:
    if isinstance(v, float):
        return "–" if math.isnan(v) else ("∞" if math.isinf(v) else f"{v:.3g}")
    return str(v)


_SHOW = (
    ("max_abs_error", "max|e| [rad]"),
    ("rms_error", "rms e [rad]"),
    ("iae", "IAE [rad s]"),
    ("overshoot", "OS [%]"),
    ("ss_error", "ss [rad]"),
    ("control_tv", "TV [MU/s]"),
    ("sat_fraction", "sat"),
)


def _metrics_table(rows: list[dict[str, Any]], title: str, with_run: bool = False) -> Table:
    table = Table(title=title)
    keys = (("scenario", "scenario"), ("controller", "controller")) if with_run else ()
    for _, head in keys:
        table.add_column(head, overflow="fold")
    table.add_column("axis")
    for _, head in _SHOW:
        table.add_column(head, justify="right")
    for r in rows:
        table.add_row(*(str(r[k]) for k, _ in keys), str(r["axis"]), *(_num(r.get(k, "")) for k, _ in _SHOW))
    return table


@app.command()
def run(
    scenario: Annotated[str, typer.Argument(help="shipped scenario name or path of a TOML file")],
    controller: Annotated[
        str | None, typer.Option("--controller", "-c", help="controller name (default: the scenario's)")
    ] = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder of the log")] = Path("out"),
    fmt: Annotated[str, typer.Option("--format", "-f", help="log format: parquet | csv | mat")] = "parquet",
    log_every: Annotated[int, typer.Option("--log-every", min=1, help="write every N-th sample")] = 1,
    overrides: Annotated[
        list[str] | None, typer.Option("--set", help="override KEY=VALUE, e.g. --set plant.T1=0.25")
    ] = None,
) -> None:
    """Simulate one scenario, write its log and print the metrics."""
    from .io.logs import FORMATS, write_log
    from .metrics import compute_metrics
    from .scenario import load_scenario
    from .sim.simulator import simulate

    if fmt not in FORMATS:
        raise _fail(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    try:
        sc = load_scenario(scenario, parse_overrides(overrides))
        name = controller or sc.controller
        log_path = out / f"{sc.name}__{name}.{_SUFFIX[fmt]}"
        with console.status(f"simulating {sc.name} with {name} ({sc.duration:g} s)"):
            try:
                result = simulate(sc, controller=name)
            except SimulationError as exc:
                path = write_log(exc.result, log_path, fmt, every=log_every)
                raise _fail(f"{exc}\npartial log written to {path}") from None
    except ConfigError as exc:
        raise _fail(str(exc)) from None
    path = write_log(result, log_path, fmt, every=log_every)
    console.print(_metrics_table(compute_metrics(result), f"{sc.name} / {result.controller}"))
    console.print(f"status [green]{result.status}[/green], {result.t.size} samples, wall time {result.wall_time:.2f} s")
    console.print(f"log: {path}", highlight=False, soft_wrap=True)


@app.command()
def scenarios() -> None:
    """List the shipped scenarios."""
    from .scenario import list_scenarios, load_scenario

    table = Table(title="shipped scenarios")
    table.add_column("name")
    table.add_column("duration [s]", justify="right")
    table.add_column("description")
    for name in list_scenarios():
        try:
            sc = load_scenario(name)
            table.add_row(name, f"{sc.duration:g}", sc.description)
        except ConfigError as exc:
            table.add_row(name, "", f"[red]invalid: {escape(str(exc))}[/red]")
    console.print(table)


@app.command()
def paper(
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder")] = Path("paper-study"),
    log_every: Annotated[int, typer.Option("--log-every", min=1, help="decimation of the logs")] = 10,
    duration_scale: Annotated[
        float, typer.Option("--duration-scale", min=1e-6, help="factor on every scenario's duration")
    ] = 1.0,
) -> None:
    """Run the paper study (Figs. 8-12, metrics.csv, report.html)."""
    from .report.study import PAPER_CONFIGS, PAPER_SCENARIOS, plan_runs, run_paper_study

    total = len(plan_runs(PAPER_SCENARIOS, PAPER_CONFIGS)) + 2
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    try:
        with Progress(*columns, console=console, transient=False) as bar:
            task = bar.add_task("paper study", total=total)

            def hook(msg: str) -> None:
                event = msg.split(" ", 1)[0]
                if event in ("ok", "diverged", "figures", "report"):
                    bar.advance(task)
                if event == "diverged":
                    bar.console.print(f"[yellow]{escape(msg)}[/yellow]", highlight=False)
                bar.update(task, description=escape(msg[:60]))

            res = run_paper_study(out, progress=hook, log_every=log_every, duration_scale=duration_scale)
    except ConfigError as exc:
        raise _fail(f"{exc} (see {out / 'run.log'})") from None
    console.print(_metrics_table(res.rows, "paper study metrics", with_run=True))
    claims = Table(title="claims")
    claims.add_column("claim")
    claims.add_column("reproduces")
    colour = {"yes": "green", "no": "red", "partly": "yellow"}
    for f in res.findings:
        claims.add_row(escape(f["claim"]), f"[{colour.get(f['reproduces'], 'white')}]{f['reproduces']}[/]")
    console.print(claims)
    console.print(f"report: {res.report}\nmetrics: {res.metrics_csv}\nrun log: {res.run_log}", highlight=False)


@app.command()
def version() -> None:
    """Print the ricsmc version."""
    from . import __version__

    console.print(f"ricsmc {__version__}", highlight=False)


if __name__ == "__main__":  # pragma: no cover
    app()
