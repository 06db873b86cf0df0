"""``ricsmc mc``: a Monte Carlo ensemble of one scenario and controller (:func:`ricsmc.simulate_many`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from .._config import ConfigError
from ._common import FitTable, _fail, _num, _shown, app, check_scenario, console, parse_overrides, progress_bar

MAX_RUNS = 10_000_000
DEFAULT_RUNS = 100
DEFAULT_DRAWS = 64  # = ricsmc.sim.ensemble.DEFAULT_DRAWS (not imported at module load: the CLI starts fast)
MAX_WORKERS = 1024
#: (metric, header) printed per axis
#: (metric, header, SI unit) printed per axis, in the units a person reads (docs/logs.md, "Units")
SHOWN = (("iae", "IAE [deg·s]", "rad*s"), ("max_abs_error", "max|e| [deg]", "rad"),
         ("hf_rms", "hf_rms [MU]", "MU"), ("sat_fraction", "sat [%]", "1"))  # fmt: skip
RUNS_HELP = (f"number of runs, 1..{MAX_RUNS} (default {DEFAULT_RUNS}); with --design lhs|random the number of "
             f"draws (default {DEFAULT_DRAWS})")  # fmt: skip
DESIGN_HELP = ("vertices | lhs | random: every row of a design over the box +-uncertainty.level, once per noise "
               "seed; writes the vertex map OUT/vertices.csv, .md, .html")  # fmt: skip
PARAMS_HELP = ("with --design: the parameters it spans (default: the profile's vertex parameters for vertices, "
               "uncertainty.parameters for lhs and random)")  # fmt: skip
NOISE_SEEDS_HELP = "with --design: noise seeds per row, scenario seed + 0..K-1 (default 1); the map takes the worst"
SCHEMES = ("tcp://", "tls://", "ws://", "wss://", "inproc://", "ucx://")


def _int_option(name: str, raw: str, lo: int, hi: int) -> int:
    """``raw`` as an integer in [lo, hi], else a one-line error naming option ``name`` and the range."""
    try:
        value = int(raw.strip())
    except ValueError:
        raise _fail(f"{name} must be an integer in [{lo}, {hi}], got {raw!r}") from None
    if not lo <= value <= hi:
        raise _fail(f"{name} must be an integer in [{lo}, {hi}], got {value}")
    return value


@app.command()
def mc(
    scenario: Annotated[str, typer.Argument(help="shipped scenario name or path of a TOML file")],
    runs: Annotated[str | None, typer.Option("--runs", "-n", metavar="N", help=RUNS_HELP)] = None,
    controller: Annotated[
        str | None, typer.Option("--controller", "-c", help="controller name (default: the scenario's)")
    ] = None,
    workers: Annotated[
        str | None, typer.Option("--workers", "-w", metavar="W", help="local processes (default: every core)")
    ] = None,
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Dask scheduler address tcp://HOST:PORT (needs ricsmc[mc])")
    ] = None,
    uncertainty: Annotated[
        str | None,
        typer.Option("--uncertainty", "-u", help="random (default) | worst | none | scenario ([uncertainty] as is)"),
    ] = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder of runs.parquet")] = Path("out"),
    keep_logs: Annotated[bool, typer.Option("--keep-logs", help="also write every run's log into OUT/logs")] = False,
    overrides: Annotated[
        list[str] | None, typer.Option("--set", help="override KEY=VALUE, e.g. --set duration=60")
    ] = None,
    design: Annotated[str | None, typer.Option("--design", help=DESIGN_HELP)] = None,
    params: Annotated[str | None, typer.Option("--params", metavar="P1,P2,...", help=PARAMS_HELP)] = None,
    noise_seeds: Annotated[str | None, typer.Option("--noise-seeds", metavar="K", help=NOISE_SEEDS_HELP)] = None,
    check: Annotated[
        bool, typer.Option("--check", help="with --design: exit 1 when a row fails a judged target (for CI)")
    ] = False,
) -> None:
    """Run SCENARIO once per seed (scenario seed + 0 .. N-1); print percentiles and the failure rate.

    With --design, run every row of a design over the uncertainty box once per noise seed and write the vertex
    map (vertices.csv, vertices.md, vertices.html) beside runs.parquet. Exit 0 when the runs ran, whether or
    not rows meet the targets (with --check: 1 when a row fails one).
    """
    check_scenario(scenario)  # a typo fails before the heavy imports (cold start, issue 15)
    from ..scenario import load_scenario
    from ..sim.ensemble import UNCERTAINTY_MODES, simulate_many

    _check_design_options(design, uncertainty, runs, params, noise_seeds, check)
    n = _int_option("--runs", runs if runs is not None else str(DEFAULT_RUNS), 1, MAX_RUNS)
    k = 1 if noise_seeds is None else _int_option("--noise-seeds", noise_seeds, 1, MAX_RUNS)
    w = None if workers is None else _int_option("--workers", workers, 1, MAX_WORKERS)
    if uncertainty is not None and uncertainty not in UNCERTAINTY_MODES:
        raise _fail(f"--uncertainty must be one of {', '.join(UNCERTAINTY_MODES)}, got {uncertainty!r}")
    if scheduler is not None:
        if w is not None:
            raise _fail("--workers and --scheduler are exclusive (the Dask cluster's workers run the chunks)")
        if not scheduler.startswith(SCHEMES) or len(scheduler.split("://", 1)[1]) == 0:
            raise _fail(f"--scheduler must be an address like tcp://HOST:PORT, got {scheduler!r}")
    try:
        sc = load_scenario(scenario, parse_overrides(overrides))
        name = controller or sc.controller
        sc.controller_config(name)
    except ConfigError as exc:
        raise _fail(str(exc)) from None
    if design is None:
        kw: dict[str, Any] = {"seeds": n, "uncertainty": uncertainty or "random"}
        total = n
    else:  # the design gives each run its plant; the seeds only the noise
        spans, rows = _design_plan(sc, design, params, None if runs is None else n, k)
        kw = {"seeds": k, "uncertainty": "scenario", "design": design, "design_parameters": spans,
              "draws": None if design == "vertices" else rows}  # fmt: skip
        total = rows * k
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
               TimeRemainingColumn())  # fmt: skip
    try:
        with progress_bar(*columns, transient=False) as bar:
            task = bar.add_task(f"{sc.name} / {name}: runs", total=total)
            res = simulate_many(sc, name, workers=w, client=scheduler, log_dir=out / "logs" if keep_logs else None,
                                progress=lambda done, _total: bar.update(task, completed=done), **kw)  # fmt: skip
    except ConfigError as exc:
        raise _fail(str(exc)) from None
    except ImportError as exc:
        raise _fail(f"--scheduler: {exc}") from None
    except OSError as exc:  # e.g. no scheduler at the address
        raise _fail(f"--scheduler {scheduler}: {exc}" if scheduler else str(exc)) from None
    try:
        path = res.to_parquet(out / "runs.parquet")
        vmap = None if design is None else _write_vertex_map(res, out)
    except OSError as exc:
        raise _fail(f"--out {out}: {exc}", code=1) from None
    if vmap is None:
        _print_percentiles(res, sc.name, name)
    failed = res.failures()
    colour = "green" if not failed else "yellow"
    console.print(f"failure rate [{colour}]{100 * res.failure_rate:.2f} %[/{colour}] ({len(failed)} of {res.n_runs} "
                  f"runs not ok); wall time {res.wall_time:.1f} s on {res.backend}")  # fmt: skip
    for f in failed[:5]:
        where = f"seed {f['seed']}" if vmap is None else f"row {f['run'] // k} seed {f['seed']}"
        console.print(f"  {where}: {f['status']}: {escape(f['message'])}", highlight=False)
    if len(failed) > 5:
        console.print(f"  ... {len(failed) - 5} more in the table (column status)", highlight=False)
    console.print(f"table: {path}", highlight=False, soft_wrap=True)
    if vmap is not None:
        console.print(f"vertex map: {out / 'vertices.md'} (also .csv, .html)", highlight=False, soft_wrap=True)
        if check and vmap.n_failing:
            console.print(f"check: {vmap.n_failing} of {vmap.n_rows} rows fail a judged target", highlight=False)
            raise typer.Exit(code=1)
    if math.isnan(res.failure_rate):  # pragma: no cover - n >= 1 always
        raise typer.Exit(code=1)


def _check_design_options(design: str | None, uncertainty: str | None, runs: str | None, params: str | None,
                          noise_seeds: str | None, check: bool) -> None:  # fmt: skip
    """The combinations of --design with the other options, before anything is loaded (one-line errors)."""
    from ..sim.designs import DESIGNS

    if design is None:
        for opt, given in (("--params", params), ("--noise-seeds", noise_seeds), ("--check", check or None)):
            if given is not None:
                raise _fail(f"{opt} needs --design ({', '.join(DESIGNS)})")
        return
    if design not in DESIGNS:
        raise _fail(f"--design must be one of {', '.join(DESIGNS)}, got {design!r}")
    if uncertainty is not None:
        raise _fail("--uncertainty and --design are exclusive: a design gives each run its plant (the box is "
                    "+-uncertainty.level, e.g. --set uncertainty.level=0.2)")  # fmt: skip
    if design == "vertices" and runs is not None:
        raise _fail("--runs is the number of draws of --design lhs or random; a vertex design has 2^n rows for the n "
                    "--params")  # fmt: skip


def _design_plan(sc: Any, design: str, params: str | None, draws: int | None, k: int) -> tuple[tuple[str, ...], int]:
    """(parameters, rows) of a design on scenario ``sc``, checked (one-line errors naming the option)."""
    from ..sim.designs import MAX_VERTEX_PARAMETERS, design_parameters

    names = None
    if params is not None:
        names = [p.strip() for p in params.split(",")]
        if not all(names):
            raise _fail(f"--params must be parameter names separated by commas, got {params!r}")
    try:
        spans = design_parameters(sc, design, names)
    except ConfigError as exc:
        raise _fail(f"--params: {str(exc).removeprefix('design parameters: ')}") from None
    if sc.uncertainty.level <= 0.0:
        raise _fail("--design needs a box: uncertainty.level must be in (0, 0.9] (e.g. --set uncertainty.level=0.3), "
                    "got 0")  # fmt: skip
    if design == "vertices":
        if len(spans) > MAX_VERTEX_PARAMETERS:
            raise _fail(f"--params: a vertex design spans 1..{MAX_VERTEX_PARAMETERS} parameters, got {len(spans)}")
        rows = 2 ** len(spans)
    else:
        rows = DEFAULT_DRAWS if draws is None else draws
    if rows * k > MAX_RUNS:
        what = f"{rows} vertices" if design == "vertices" else f"--runs {rows}"
        raise _fail(f"--noise-seeds must be in [1, {MAX_RUNS // rows}] with {what} (at most {MAX_RUNS} runs), got {k}")
    return spans, rows


def _print_percentiles(res: Any, scenario: str, name: str) -> None:
    table = FitTable(title=f"{scenario} / {name}: {res.n_runs} runs, uncertainty {res.scenario.uncertainty.mode} "
                        f"(p5 / p50 / p95 over the runs with status ok)")  # fmt: skip
    table.add_column("metric")
    for axis in ("psi", "phi"):
        table.add_column(f"{axis} p5", justify="right")
        table.add_column(f"{axis} p50", justify="right")
        table.add_column(f"{axis} p95", justify="right")
    for key, head, unit in SHOWN:
        cells = []
        for axis in ("psi", "phi"):
            cells += [_num(_shown(v, unit)) for v in res.percentiles(key, axis).values()]
        table.add_row(escape(head), *cells)
    console.print(table)


def _write_vertex_map(res: Any, out: Path) -> Any:
    """Write OUT/vertices.csv, .md, .html of a design ensemble, print the per-target summary; the VertexMap."""
    from ..report import vertices as V

    vmap = V.vertex_map(res)
    for fname, text in (("vertices.csv", V.csv_text(V.map_rows(vmap))), ("vertices.md", V.render_markdown(vmap)),
                        ("vertices.html", V.render_html(vmap))):  # fmt: skip
        (out / fname).write_text(text, encoding="utf-8")
    console.print(f"{vmap.design}: {vmap.n_rows} rows over +-{100 * vmap.level:g} % of {', '.join(vmap.params)}, "
                  f"{vmap.n_seeds} noise seed(s) each (worst over them); {vmap.n_rows - vmap.n_failing} of "
                  f"{vmap.n_rows} rows meet every judged target", highlight=False)  # fmt: skip
    table = Table(title=f"label = {vmap.label_head}", title_justify="left")
    table.add_column("target", overflow="fold")
    table.add_column("failing", justify="right", no_wrap=True)
    table.add_column("worst row", justify="right", no_wrap=True)
    table.add_column("label", overflow="fold")
    table.add_column("value", justify="right", no_wrap=True)
    for title, failing, row, label, value in V.summary_rows(vmap):
        table.add_row(escape(title), failing.replace(" / ", "/").replace("not judged", "–"), row, escape(label), value)
    console.print(table)
    nan = [tr.target.title for tr in vmap.judged if all(math.isnan(v) for v in tr.values)]
    if nan:
        console.print(f"note: NaN on every row, which fails: {', '.join(nan)} (a law without a sliding band, or no "
                      f"period outside 2 s after the reference steps)", highlight=False)  # fmt: skip
    return vmap
