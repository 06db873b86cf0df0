"""``ricsmc replay LOG``: does a log reproduce, bit for bit? Exit 0 if yes, 1 if not, 2 if it cannot tell."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from .._config import ConfigError
from ._common import EXIT_INTERRUPTED, _cannot, _fail, app, console, err_console


@app.command()
def replay(
    log: Annotated[Path, typer.Argument(metavar="LOG", hidden=True)],
    measurements: Annotated[
        bool,
        typer.Option(
            "--measurements",
            help="replay the logged measurements and references through the law and "
            "the actuator stage and compare the commands with the logged u (any log with the standard "
            "columns, every period logged)",
        ),
    ] = False,
    scenario: Annotated[
        str | None,
        typer.Option(
            "--scenario",
            metavar="SCENARIO",
            help="with --measurements: scenario to design on (default: the one embedded in the log)",
        ),
    ] = None,
    controller: Annotated[
        str | None,
        typer.Option(
            "--controller",
            "-c",
            metavar="NAME",
            help="replay the measurements through this controller "
            "(default: the log's); another law than the logged one reports the difference (exit 0)",
        ),
    ] = None,
) -> None:
    """Re-run a simulated log from its embedded scenario, controller and seed and compare every column.

    A real-time log (`ricsmc rt`), or --controller, replays the logged measurements through the law instead.
    LOG is a log file (.parquet, .csv, .mat, or the .partial.arrows stream of an unfinished run). Exit 0 when
    it reproduces bit for bit, 1 with the first differing column and row when not, 2 when it cannot be read.
    """
    from ..replay import is_realtime_log, replay_log, replay_measurements

    try:
        realtime = is_realtime_log(log)
        if measurements or realtime or controller:  # a real-time log cannot be re-simulated: its measurements
            measurements = True
            report = replay_measurements(log, scenario, controller)
        else:
            if scenario:
                raise ConfigError("--scenario applies to --measurements (or --controller) only")
            report = replay_log(log)
    except (ConfigError, ValueError, OSError, KeyError) as exc:
        raise _fail(_cannot("replay", log, exc)) from None
    except KeyboardInterrupt:
        raise _fail("replay stopped", EXIT_INTERRUPTED) from None
    for note in report.notes:
        console.print(f"note: {escape(note)}", highlight=False, soft_wrap=True)
    for warning in report.warnings:
        err_console.print(f"[bold yellow]warning:[/bold yellow] {escape(warning)}", highlight=False, soft_wrap=True)
    if report.other_law:  # another law on the same measurements: the difference is the finding, not a failure
        console.print(f"{escape(str(log))}: {escape(report.controller)} against the logged "
                      f"{escape(report.logged_controller)} on the logged measurements: "
                      f"{escape(report.difference_summary())}", highlight=False, soft_wrap=True)  # fmt: skip
        return
    what = "commands from the measurements" if measurements else "simulation"
    colour = "green" if report.ok else "red"
    console.print(f"{escape(str(log))}: {what} [{colour}]{escape(report.summary())}[/{colour}]", highlight=False,
                  soft_wrap=True)  # fmt: skip
    if not report.ok:
        raise typer.Exit(code=1)
