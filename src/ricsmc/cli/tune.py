"""``ricsmc tune``: search a controller's gains over seeded draws of the uncertainty box (:mod:`ricsmc.tune`).

``--objective max|quantile:Q|cvar:A`` and ``--design vertices+random`` tune for the worst case over a tuning
set of vertices and draws; the start and the result are then judged on the held-out vertices and draws
(``holdout.md``; docs/tuning.md "Worst-case tuning")."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from .._config import ConfigError
from ._common import EXIT_INTERRUPTED, _fail, app, console, parse_overrides

MAX_SEEDS = 100_000
DEFAULT_OUT = Path("out/tune")
#: TuneSettings fields and the options that set them (a settings error names the option)
OPTION_OF = {"seeds": "--seeds", "budget": "--budget", "popsize": "--popsize", "w_hf": "--w-hf",
             "tune_fraction": "--tune-fraction", "tune_draws": "--tune-draws", "split_seed": "--split-seed",
             "holdout_draws": "--holdout-draws", "holdout_seeds": "--holdout-seeds",
             "slide_target": "--slide-target", "w_target": "--w-target", "design": "--design",
             "quantile": "--objective quantile:Q", "cvar_alpha": "--objective cvar:A"}  # fmt: skip


def _option_error(msg: str) -> str:
    """A settings error of :mod:`ricsmc.tune` with the option's name in place of the field's."""
    for fld, opt in OPTION_OF.items():
        if msg.startswith(f"tune: {fld} "):
            return opt + msg[len(f"tune: {fld}") :]
    if msg.startswith("design parameters:"):
        return "--design-parameters:" + msg[len("design parameters:") :]
    if msg.startswith("tune: the "):  # an empty tuning or held-out set: name the options that make it
        for fld in ("tune_fraction", "tune_draws", "holdout_draws"):
            msg = msg.replace(fld, OPTION_OF[fld])
    return msg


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
    objective: Annotated[
        str, typer.Option("--objective", help="median (default), max, quantile:Q or cvar:A (Q, A in (0, 1])")
    ] = "median",
    design: Annotated[
        str, typer.Option("--design", help="none (one random plant per seed) or vertices+random")
    ] = "none",
    design_parameters: Annotated[
        str | None,
        typer.Option(
            "--design-parameters", help="the box's parameters, 'a_psi,T1' (default: the profile's vertex set)"
        ),
    ] = None,
    tune_fraction: Annotated[
        float, typer.Option("--tune-fraction", help="fraction of the vertices in the tuning set, 0..1")
    ] = 0.5,
    tune_draws: Annotated[int, typer.Option("--tune-draws", help="random interior draws tuned on, 0..100000")] = 8,
    split_seed: Annotated[int, typer.Option("--split-seed", help="seed of the vertex split and the draws, >= 0")] = 0,
    holdout_draws: Annotated[
        int, typer.Option("--holdout-draws", help="random interior draws held out, 0..100000")
    ] = 0,
    holdout_seeds: Annotated[
        str, typer.Option("--holdout-seeds", help="noise seeds of the held-out evaluation, disjoint from --seeds")
    ] = "1000",
    targets: Annotated[
        str,
        typer.Option("--targets", help="none, issue14, or 'iae=PSI/PHI,hf=U1/U2,slide=PSI/PHI,stop' (hinge penalties)"),
    ] = "none",
    w_target: Annotated[float, typer.Option("--w-target", help="weight of the target hinges, >= 0")] = 10.0,
    slide_target: Annotated[
        float | None,
        typer.Option(
            "--slide-target", help="sliding-fraction target, 0..1 (default 0.9; 0.98 with a robust objective)"
        ),
    ] = None,
    overrides: Annotated[
        list[str] | None, typer.Option("--set", help="override KEY=VALUE in every scenario, e.g. --set duration=60")
    ] = None,
    out: Annotated[
        Path, typer.Option("--out", "-o", help="output folder: tune.json, preset.toml, holdout.md")
    ] = DEFAULT_OUT,
) -> None:
    """Tune a controller's declared gains with CMA-ES; the cost and the procedure are in docs/tuning.md."""
    from ..tune import TuneSettings, holdout_markdown, parse_objective, parse_targets, write_outputs
    from ..tune import tune as run_tune

    if design not in ("none", "vertices+random"):
        raise _fail(f"--design must be none or vertices+random, got {design!r}")
    st_kwargs = {
        "seeds": _ints("--seeds", seeds),
        "budget": budget,
        "popsize": popsize,
        "w_hf": w_hf,
        "seed": seed,
        "reference": None if reference == "start" else reference,
        "design": None if design == "none" else design,
        "tune_fraction": tune_fraction,
        "tune_draws": tune_draws,
        "split_seed": split_seed,
        "holdout_draws": holdout_draws,
        "holdout_seeds": _ints("--holdout-seeds", holdout_seeds),
        "w_target": w_target,
        "slide_target": slide_target,
    }
    if design_parameters is not None:
        names = tuple(p.strip() for p in design_parameters.split(",") if p.strip())
        if not names:
            raise _fail(f"--design-parameters must name at least one parameter, got {design_parameters!r}")
        st_kwargs["design_parameters"] = names
    if scenarios:
        st_kwargs["scenarios"] = tuple(scenarios)
    try:
        st_kwargs.update(parse_objective(objective))
        st_kwargs["targets"] = parse_targets(targets)
        over = parse_overrides(overrides) or None
        st = TuneSettings(**st_kwargs)  # type: ignore[arg-type]
        st.check()
    except ConfigError as exc:
        raise _fail(_option_error(str(exc))) from None
    try:
        res = run_tune(controller, st, scenario_overrides=over, workers=workers,
                       progress=lambda m: console.print(escape(m), highlight=False))  # fmt: skip
    except ConfigError as exc:
        raise _fail(_option_error(str(exc))) from None
    except KeyboardInterrupt:
        raise _fail("tuning stopped before its budget; nothing written (the candidates so far were printed above)",
                    EXIT_INTERRUPTED) from None  # fmt: skip
    paths = write_outputs(res, out)
    console.print(f"cost {res.cost_start:.4g} -> {res.cost_best:.4g} in {res.wall_time:.0f} s", highlight=False)
    console.print(escape(res.preset_toml(f"{controller}-tuned")), highlight=False)
    if res.holdout is not None:
        console.print(escape(holdout_markdown(res)), highlight=False, soft_wrap=True)
    console.print(f"wrote {', '.join(str(p) for p in paths.values())}", highlight=False)
