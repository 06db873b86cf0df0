"""``ricsmc twin-server``: the twin of a scenario as a rig on the loopback network (docs/realtime.md)."""

from __future__ import annotations

import json
import signal
from typing import Annotated, Any

import typer

from .._config import ConfigError
from ._common import _fail, app, parse_overrides


@app.command("twin-server")
def twin_server(
    scenario: Annotated[str, typer.Argument(metavar="SCENARIO", help="scenario of the twin (plant, noise, Ts)")] = (
        "nominal"
    ),
    port: Annotated[int, typer.Option("--port", "-p", min=0, max=65535, help="UDP port (0: any free one)")] = 9150,
    host: Annotated[str, typer.Option("--host", help="loopback address to bind (127.0.0.0/8)")] = "127.0.0.1",
    seed: Annotated[int | None, typer.Option("--seed", help="seed of the twin and the faults")] = None,
    loss: Annotated[float, typer.Option("--loss", help="probability of dropping a measurement")] = 0.0,
    duplicate: Annotated[float, typer.Option("--duplicate", help="probability of sending one twice")] = 0.0,
    reorder: Annotated[float, typer.Option("--reorder", help="probability of sending one after the next")] = 0.0,
    spike: Annotated[float, typer.Option("--spike", help="probability of a delay spike")] = 0.0,
    spike_ms: Annotated[float, typer.Option("--spike-ms", help="length of a delay spike [ms]")] = 5.0,
    scheduling: Annotated[str, typer.Option("--scheduling", help="SCHED_FIFO and pinning: auto | off | require")] = (
        "auto"
    ),
    max_s: Annotated[float | None, typer.Option("--max-s", help="stop after this many seconds")] = None,
    overrides: Annotated[
        list[str] | None, typer.Option("--set", metavar="KEY=VALUE", help="override a scenario key")
    ] = None,  # fmt: skip
) -> None:
    """Serve the twin over UDP with seeded fault injection; prints the port, and the counters on exit.

    The first line printed is `listening on udp://HOST:PORT`. SIGINT or SIGTERM stops the server; its last
    line is the JSON of its counters.
    """
    from ..rt.server import Faults, TwinServer
    from ..scenario import load_scenario
    from ..sim.simulator import prepare

    try:
        sc = load_scenario(scenario, parse_overrides(overrides))
        seed_ = sc.seed if seed is None else seed
        faults = Faults(loss, duplicate, reorder, spike, spike_ms * 1e-3, seed_)
        faults.check()
        if scheduling not in ("auto", "off", "require"):
            raise ConfigError(f"--scheduling must be one of auto, off, require; got {scheduling!r}")
        server = TwinServer(prepare(sc, "open-loop", seed_), host, port, faults)
    except (ConfigError, ValueError, OSError) as exc:
        raise _fail(str(exc)) from None

    def stop(_signum: int, _frame: Any) -> None:
        server.stop()

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)

    def ready() -> None:  # a plain line, flushed: scripts wait for it
        print(f"listening on udp://{host}:{server.port}", flush=True)

    try:
        server.serve(max_s, scheduling, on_ready=ready)
    except PermissionError as exc:
        raise _fail(str(exc)) from None
    finally:
        server.close()
    print(json.dumps(server.counters), flush=True)
