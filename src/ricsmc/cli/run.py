"""``ricsmc run``, ``ricsmc scenarios`` and ``ricsmc version``.

``run`` validates everything before it simulates (scenario, output folder, memory), streams the rows of each
completed chunk to ``NAME.partial.arrows`` while it runs, then writes the final log atomically and removes the
stream. Ctrl-C stops it between chunks (within about a second), writes the partial log with status
``interrupted`` and exits 130.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.markup import escape
from rich.table import Table

from .._config import ConfigError, short_repr
from ._common import (
    _SUFFIX,
    EXIT_INTERRUPTED,
    _fail,
    _metrics_table,
    app,
    check_scenario,
    console,
    err_console,
    parse_overrides,
)

_COLOUR = {"ok": "green", "degraded": "yellow", "diverged": "red", "interrupted": "yellow"}


def _preset_names() -> str:
    """Controller presets of ``controllers.toml`` (read without importing the simulator)."""
    try:
        text = (resources.files("ricsmc") / "scenarios" / "controllers.toml").read_text(encoding="utf-8")
        return ", ".join([*tomllib.loads(text), "open-loop"])
    except (OSError, tomllib.TOMLDecodeError):
        return "see `ricsmc scenarios`"


def _print_status(result: Any) -> None:
    colour = _COLOUR.get(result.status, "white")
    console.print(
        f"status [{colour}]{result.status}[/{colour}], {result.t.size} samples, wall time {result.wall_time:.2f} s",
        highlight=False,
    )
    if result.status == "degraded":
        for why in result.status_reasons:
            console.print(f"  [yellow]- {escape(why)}[/yellow]", highlight=False, soft_wrap=True)


@app.command()
def run(
    scenario: Annotated[str, typer.Argument(metavar="SCENARIO", hidden=True)],
    controller: Annotated[
        str | None,
        typer.Option(
            "--controller",
            "-c",
            metavar="NAME",
            help=f"controller name (default: the scenario's); presets: {_preset_names()}",
        ),
    ] = None,
    out: Annotated[Path, typer.Option("--out", "-o", metavar="DIR", help="output folder of the log")] = Path("out"),
    fmt: Annotated[str, typer.Option("--format", "-f", metavar="FMT", help="log format: parquet | csv | mat")] = (
        "parquet"
    ),
    log_every: Annotated[int, typer.Option("--log-every", min=1, metavar="N", help="log every N-th period")] = 1,
    overrides: Annotated[
        list[str] | None,
        typer.Option("--set", metavar="KEY=VALUE", help="override a scenario key, e.g. --set plant.T1=0.25"),
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="overwrite an existing log of the same run")] = False,
    plant: Annotated[
        Path | None,
        typer.Option("--plant", metavar="FILE", help="parameter file ([plant] table, e.g. from `ricsmc ident`)"),
    ] = None,
) -> None:
    """Simulate one scenario, write its log and print the metrics and the run status.

    SCENARIO is a shipped scenario name (`ricsmc scenarios`) or the path of a TOML file. The log goes to
    DIR/{scenario}__{controller}.{format}; an existing one is kept unless --force is given.
    """
    check_scenario(scenario)  # a typo fails before the heavy imports below (cold start, issue 15)
    from ..io.logs import FORMATS, write_log
    from ..io.paths import OutputError, log_file, prepare_out
    from ..io.stream import LogStream
    from ..metrics import compute_metrics
    from ..scenario import load_scenario
    from ..sim.simulator import execute, prepare

    if fmt not in FORMATS:
        raise _fail(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    try:
        over = parse_overrides(overrides)
        if plant is not None:
            from ..ident._output import read_plant_file

            given = over.get("plant", {})
            if not isinstance(given, dict):
                raise ConfigError(f"--set plant must name a parameter (e.g. --set plant.T1=0.25) beside --plant "
                                  f"{plant}; got plant = {short_repr(given)}")  # fmt: skip
            over = {**over, "plant": {**read_plant_file(plant), **given}}
        sc = load_scenario(scenario, over)
        name = controller or sc.controller
        sc.controller_config(name)
        prepare_out(out)
        log_path = log_file(out, sc.name, name, _SUFFIX[fmt])
        partial = log_path.with_name(log_path.name.rsplit(".", 1)[0] + ".partial.arrows")
        existing = [p for p in (log_path, partial) if p.exists()]
        if existing and not force:
            raise OutputError(f"{existing[0]} exists; use --force to overwrite it or choose another --out")
        partial.unlink(missing_ok=True)
        r = prepare(sc, name, log_every=log_every * sc.log_every)
    except (ConfigError, OutputError) as exc:
        raise _fail(str(exc)) from None
    except KeyboardInterrupt:
        raise _fail("before the simulation started; nothing written", EXIT_INTERRUPTED) from None

    stream = LogStream(partial)
    stream_error: list[str] = []

    def on_rows(part: Any) -> None:
        if stream_error:
            return
        try:
            stream.append_result(part)
        except OSError as exc:  # e.g. a full disk: keep simulating, report at the end
            stream_error.append(f"{partial}: {exc.strerror or exc}")

    try:
        with console.status(f"simulating {escape(sc.name)} with {escape(name)} ({sc.duration:g} s)"):
            result = execute(r, on_rows=on_rows)
    except KeyboardInterrupt:  # outside the chunk loop (between the last chunk and the result)
        stream.close()
        raise _fail(f"the rows streamed so far are in {partial}", EXIT_INTERRUPTED) from None
    stream.close()
    if stream_error:
        err_console.print(f"[yellow]warning: streaming the log failed: {escape(stream_error[0])}[/yellow]")
    try:
        path = write_log(result, log_path, fmt)
    except (OSError, KeyboardInterrupt) as exc:
        stop = isinstance(exc, KeyboardInterrupt)
        why = "interrupted" if stop else (getattr(exc, "strerror", None) or exc)
        kept = f"; the streamed rows are in {partial}" if partial.exists() else ""
        code = EXIT_INTERRUPTED if stop else 1
        raise _fail(f"the log {log_path} could not be written ({why}){kept}", code) from None
    stream.discard()
    if result.status == "interrupted":
        raise _fail(f"{result.message}; partial log written to {path}", EXIT_INTERRUPTED)
    if result.status == "diverged":
        raise _fail(f"{result.message}\npartial log written to {path}")
    console.print(_metrics_table(compute_metrics(result), f"{escape(sc.name)} / {escape(result.controller)}"))
    _print_status(result)
    console.print(f"log: {escape(str(path))}", highlight=False, soft_wrap=True)


@app.command()
def scenarios() -> None:
    """List the shipped scenarios, the controllers they offer and the law kinds."""
    from ..laws import get_law, law_kinds
    from ..scenario import list_scenarios, load_scenario

    table = Table(title="shipped scenarios")
    table.add_column("name")
    table.add_column("duration [s]", justify="right")
    table.add_column("controller", overflow="fold")
    table.add_column("description")
    first = None
    for name in list_scenarios():
        try:
            sc = load_scenario(name)
            first = first or sc
            table.add_row(escape(name), f"{sc.duration:g}", escape(sc.controller), escape(sc.description))
        except ConfigError as exc:
            table.add_row(escape(name), "", "", f"[red]invalid: {escape(str(exc))}[/red]")
    console.print(table)
    ctrl = Table(title=escape("controllers (presets of controllers.toml; a scenario may add [controllers.NAME])"))
    ctrl.add_column("name")
    ctrl.add_column("kind")
    if first is not None:
        for n, cfg in first.controllers:
            ctrl.add_row(escape(n), escape(cfg.kind))
    ctrl.add_row("open-loop", escape("open-loop ([openloop] schedule)"))
    console.print(ctrl)
    kinds = Table(title=escape("law kinds (kind = ... in [controllers.NAME])"))
    kinds.add_column("kind")
    kinds.add_column("law")
    for k in law_kinds():
        kinds.add_row(escape(k), escape(get_law(k).summary))
    console.print(kinds)


@app.command()
def version() -> None:
    """Print the ricsmc version."""
    from .._version import __version__

    console.print(f"ricsmc {__version__}", highlight=False)
