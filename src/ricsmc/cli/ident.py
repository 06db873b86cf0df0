"""``ricsmc ident``: staged parameter identification from experiment logs (docs/identification.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.progress import BarColumn, TaskID, TextColumn, TimeElapsedColumn

from .._config import ConfigError
from ._common import FitTable, _fail, app, console, progress_bar


def _expand(paths: list[Path]) -> list[Path]:
    out: list[Path] = []
    for p in paths:
        out += sorted(p.glob("*.parquet")) if p.is_dir() else [p]
    return out


def _fixes(items: list[str] | None) -> dict[str, float]:
    out = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ConfigError(f"--fix expects NAME=NUMBER, got {item!r}") from None
        if not sep:
            raise ConfigError(f"--fix expects NAME=NUMBER, got {item!r}")
    return out


@app.command()
def ident(
    logs: Annotated[list[Path], typer.Argument(metavar="LOGS...", help="experiment logs (or folders of .parquet)")],
    out: Annotated[Path, typer.Option("--out", "-o", help="parameter file to write (TOML [plant])")] = Path(
        "params.toml"
    ),
    stage: Annotated[
        list[str] | None, typer.Option("--stage", help="motors | body | coupling | joint (repeat; default all)")
    ] = None,
    optimizer: Annotated[str, typer.Option("--optimizer", help="global search: ga | de")] = "ga",
    validate: Annotated[list[Path] | None, typer.Option("--validate", help="held-out log (repeat)")] = None,
    report: Annotated[Path | None, typer.Option("--report", help="report folder (default OUT_report)")] = None,
    population: Annotated[int, typer.Option("--population", min=4, help="GA population (DE: x n)")] = 32,
    generations: Annotated[int, typer.Option("--generations", min=1, help="generations per stage at most")] = 30,
    seed: Annotated[int, typer.Option("--seed", min=0, help="optimizer seed")] = 0,
    workers: Annotated[int | None, typer.Option("--workers", min=1, help="local processes (default: cores)")] = None,
    dask: Annotated[str | None, typer.Option("--dask", metavar="ADDR", help="Dask scheduler tcp://HOST:PORT")] = None,
    fix: Annotated[list[str] | None, typer.Option("--fix", metavar="NAME=VALUE", help="hold a parameter")] = None,
    free: Annotated[str | None, typer.Option("--free", metavar="A,B,...", help="estimate only these")] = None,
    prior: Annotated[Path | None, typer.Option("--prior", help="parameter file of starting values")] = None,
    span: Annotated[float, typer.Option("--span", min=1.0001, help="search box [p0/span, p0*span]")] = 3.0,
    polish: Annotated[bool, typer.Option("--polish/--no-polish", help="least-squares polish per stage")] = True,
) -> None:
    """Identify plant parameters from experiment logs; write a parameter file and a validation report.

    LOGS are the standard experiments' logs (`ricsmc run ident-ce150-static` ...; the held-out `*-validate`
    experiments are predicted, not fitted). The parameter file is a [plant] table: `ricsmc paper --plant OUT`.
    """
    from ..ident import DEConfig, GAConfig, identify, read_plant_file, write_params
    from ..ident._report import write_report
    from ..sim._ensemble_workers import local_cores

    try:
        if optimizer not in ("ga", "de"):
            raise ConfigError(f"--optimizer must be ga or de, got {optimizer!r}")
        stages = None if not stage or "all" in stage else stage
        prior_rec = None
        if prior is not None:
            from .._config import build
            from ..plants import DEFAULT_PROFILE, get_profile

            table = read_plant_file(prior)
            prior_rec = build(get_profile(table.get("profile", DEFAULT_PROFILE)).params_type, table, "prior")
        ga = GAConfig(population=population, generations=generations, seed=seed)
        de = DEConfig(popsize=max(1, population // 8), generations=generations, seed=seed)
        nw = 1 if dask else (workers or local_cores())
        columns = (TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[info]}"),
                   TimeElapsedColumn())  # fmt: skip
        with progress_bar(*columns, transient=False) as bar:
            tasks: dict[str, TaskID] = {}

            def hook(st: str, phase: str, gen: int, best: float, evals: int) -> None:
                if st not in tasks:
                    tasks[st] = bar.add_task(st, total=generations if phase != "ls" else None, info="")
                tid = tasks[st]
                if phase in ("ga", "de"):
                    bar.update(tid, completed=gen)
                bar.update(tid, info=f"{phase} gen {gen}: J = {best:.5g}, {evals} evaluations")

            res = identify(_expand(logs), stages=stages, optimizer=optimizer, ga=ga, de=de, prior=prior_rec,
                           free=tuple(s.strip() for s in free.split(",") if s.strip()) if free else None,
                           fix=_fixes(fix), span=span, workers=nw, client=dask, use_polish=polish,
                           validate=_expand(validate or []), progress=hook)  # fmt: skip
        path = write_params(res, out)
        md, page = write_report(res, report or out.with_name(out.stem + "_report"))
    except ConfigError as exc:
        raise _fail(str(exc)) from None
    ptable = FitTable(title=f"identified parameters ({res.profile})")
    for h in ("parameter", "prior", "identified", "95 % ±", "status"):
        ptable.add_column(h)
    for n in res.free:
        r = res.row(n)
        hw = r.get("rel_half95", float("inf"))
        ptable.add_row(n, f"{r['prior']:.4g}", f"{r['value']:.4g}", f"{100 * hw:.2g} %" if hw < 1e9 else "∞",
                      r.get("status", ""))  # fmt: skip
    console.print(ptable)
    held = [f for f in res.fits if f["role"] == "held out" and f["model"] == "identified"]
    for f in held:
        console.print(f"held out {escape(f['experiment'])} {f['channel']}: fit {f['fit']:.1f} %", highlight=False)
    console.print(f"{res.evals} evaluations in {res.wall:.1f} s ({res.backend})", highlight=False)
    console.print(f"parameters: {escape(str(path))}\nreport: {escape(str(page))} ({escape(md.name)})", highlight=False)
