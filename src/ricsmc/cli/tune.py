"""``ricsmc tune``: search a controller's gains over seeded draws of the uncertainty box (:mod:`ricsmc.tune`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from .._config import ConfigError
from ._common import EXIT_INTERRUPTED, _fail, app, console

MAX_SEEDS = 100_000


def _ints(name: str, raw: str) -> tuple[int, ...]:
    """'0..7' or '0,3,5' as a tuple of seeds."""
    try:
        if ".." in raw:
            a, b = raw.split("..", 1)
            lo, hi = int(a), int(b)
            if hi - lo >= MAX_SEEDS:
                raise _fail(f"{name} names {hi - lo + 1} seeds; allowed 1..{MAX_SEEDS}, got {raw!r}")
            seeds = tuple(range(lo, hi + 1))
        else:
            seeds = tuple(int(v) for v in raw.split(",") if v.strip())
    except ValueError:
        raise _fail(f"{name} must be 'A..B' or a comma-separated list of integers, got {raw!r}") from None
    if len(seeds) > MAX_SEEDS:
        raise _fail(f"{name} names {len(seeds)} seeds; allowed 1..{MAX_SEEDS}")
    if not seeds or min(seeds) < 0:
        raise _fail(f"{name} must name at least one seed >= 0, got {raw!r}")
    return seeds


@app.command()
def tune(
    controller: Annotated[
        str, typer.Argument(help="controller name (a preset or [controllers.NAME] of the scenarios)")
    ],
    scenarios: Annotated[
        list[str] | None, typer.Argument(help="scenarios of the cost (default: paper-sim paper-ballast-robust)")
    ] = None,
    seeds: Annotated[str, typer.Option("--seeds", help="tuning seeds, 'A..B' or 'a,b,c'")] = "0..7",
    budget: Annotated[int, typer.Option("--budget", help="candidate evaluations, 1..100000")] = 120,
    popsize: Annotated[int, typer.Option("--popsize", help="CMA-ES population, 2..1000")] = 10,
    w_hf: Annotated[float, typer.Option("--w-hf", help="weight of the high-frequency input term, >= 0")] = 1.0,
    seed: Annotated[int, typer.Option("--seed", help="seed of the optimiser")] = 1,
    reference: Annotated[
        str, typer.Option("--reference", help="controller normalising the cost; 'start' for the starting point")
    ] = "ric-ismc-retuned",
    workers: Annotated[
        int | None, typer.Option("--workers", "-w", help="local processes (default: every core)")
    ] = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder: tune.json, preset.toml")] = Path("out/tune"),
) -> None:
    """Tune a controller's declared gains with CMA-ES; the cost and the procedure are in docs/tuning.md."""
    from ..tune import TuneSettings, write_outputs
    from ..tune import tune as run_tune

    st_kwargs = {
        "seeds": _ints("--seeds", seeds),
        "budget": budget,
        "popsize": popsize,
        "w_hf": w_hf,
        "seed": seed,
        "reference": None if reference == "start" else reference,
    }
    if scenarios:
        st_kwargs["scenarios"] = tuple(scenarios)
    try:
        st = TuneSettings(**st_kwargs)  # type: ignore[arg-type]
        res = run_tune(controller, st, workers=workers, progress=lambda m: console.print(escape(m), highlight=False))
    except ConfigError as exc:
        raise _fail(str(exc)) from None
    except KeyboardInterrupt:
        raise _fail("tuning stopped before its budget; nothing written (the candidates so far were printed above)",
                    EXIT_INTERRUPTED) from None  # fmt: skip
    paths = write_outputs(res, out)
    console.print(f"cost {res.cost_start:.4g} -> {res.cost_best:.4g} in {res.wall_time:.0f} s", highlight=False)
    console.print(escape(res.preset_toml(f"{controller}-tuned")), highlight=False)
    console.print(f"wrote {paths['json']} and {paths['preset']}", highlight=False)
