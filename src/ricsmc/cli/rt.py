"""``ricsmc rt``: run a controller in real time against the twin, a UDP twin server or an MF624 card."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from .._config import ConfigError
from ._common import EXIT_INTERRUPTED, _fail, _metrics_table, app, check_scenario, console, parse_overrides

EXIT_SIGTERM = 143  # 128 + SIGTERM


def _us(v: float) -> str:
    return f"{v / 1e3:.1f}" if v == v else "–"


@app.command("rt")
def rt(
    scenario: Annotated[str, typer.Argument(metavar="SCENARIO", hidden=True)],
    backend: Annotated[
        str, typer.Option("--backend", "-b", metavar="BACKEND", help="twin | udp://HOST:PORT | mf624[:/dev/uioN]")
    ] = "twin",  # fmt: skip
    controller: Annotated[
        str | None, typer.Option("--controller", "-c", metavar="NAME", help="controller name (default: the scenario's)")
    ] = None,  # fmt: skip
    duration: Annotated[
        float | None, typer.Option("--duration", metavar="S", help="run length [s] (default: the scenario's duration)")
    ] = None,  # fmt: skip
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            "-o",
            metavar="DIR",
            help="output folder of the log [default: out/rt/KIND, KIND the backend's: twin, udp, mf624]",
        ),  # fmt: skip
    ] = None,
    overrides: Annotated[
        list[str] | None,
        typer.Option("--set", metavar="KEY=VALUE", help="override a scenario key, e.g. --set realtime.overrun=late"),
    ] = None,  # fmt: skip
    force: Annotated[bool, typer.Option("--force", help="overwrite an existing log of the same run")] = False,
) -> None:
    """Run one scenario's controller in real time, log it with per-period timing, stop safely on any fault.

    SCENARIO is a shipped scenario name or a TOML file; its [realtime] table sets the pacing, the overrun
    policy, the safety envelope and the backend's wiring (docs/realtime.md). The log goes to
    DIR/{scenario}__{controller}.parquet (streamed to .partial.arrows while running). Exit 0 when the run
    completed, 2 on bad input or a safe stop on a fault, 130 on SIGINT, 143 on SIGTERM; the inputs are at 0
    (the card's outputs at 0 V) on every exit.
    """
    check_scenario(scenario)  # a typo fails before the heavy imports (cold start, issue 15)
    from ..io.paths import OutputError
    from ..rt.backends import BackendError
    from ..rt.loop import run_realtime
    from ..scenario import load_scenario

    try:
        sc = load_scenario(scenario, parse_overrides(overrides))
        if out is None:  # one folder per backend kind: a twin run and a UDP run of the README do not collide
            from ..rt.backends import parse_spec

            out = Path("out/rt") / parse_spec(backend)[0]
        result = run_realtime(sc, backend, controller, duration, out, force=force)
    except (ConfigError, OutputError, BackendError, PermissionError, OSError) as exc:
        raise _fail(str(exc)) from None
    info = result.realtime
    tm = info["timing"]
    w, c, io = tm["wake_latency_ns"], tm["compute_ns"], tm["io_ns"]
    console.print(f"backend {escape(info['backend'])}: {tm['law_periods']} periods, overruns {tm['overruns']}, "
                  f"skipped {tm['skipped_periods']}", highlight=False)  # fmt: skip
    console.print(
        f"wake latency [us] p50 {_us(w['p50'])} p99 {_us(w['p99'])} p99.9 {_us(w['p99.9'])} max "
        f"{_us(w['max'])}; compute p99 {_us(c['p99'])}; I/O p99 {_us(io['p99'])}",
        highlight=False,
    )
    for note in info["notes"]:
        console.print(f"note: {escape(note)}", highlight=False, soft_wrap=True)
    console.print(f"log: {escape(str(result.path))}", highlight=False, soft_wrap=True)
    kind, reason = info["stop_kind"], info["stop_reason"]
    safe = f"inputs at their safe value 0 {sc.profile.input_unit}"
    if kind == "signal":
        code = EXIT_SIGTERM if "SIGTERM" in reason else EXIT_INTERRUPTED
        raise _fail(f"safe stop: {reason}; {safe}; log written to {result.path}", code)
    if kind != "completed":
        raise _fail(f"safe stop ({kind}): {reason}; {safe}; log written to {result.path}")
    console.print(_metrics_table(result.metrics, f"{escape(sc.name)} / {escape(result.controller)} (real time)"))
    console.print(f"status {result.status}", highlight=False)
