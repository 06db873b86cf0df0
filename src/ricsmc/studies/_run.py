"""The paper study's run phase, step by step: the detailed and zoom runs, the seeded ensembles, the vertex
ensembles, the literature baselines, the loops and the map; each reuses its file when resuming.

The simulator and the ensembles are called through their modules (``simulator.simulate``,
``ensemble.simulate_many``), so that a test that replaces them there sees every call."""

from __future__ import annotations

import dataclasses
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..io.logs import write_log
from ..report.build import is_vertex_entry
from ..report.inputs import EnsembleEntry, RunEntry
from ..sim import ensemble, simulator
from ..sim.result import SimResult
from ._loops import _loops
from ._runlog import RunContext


def detailed_runs(
    ctx: RunContext,
) -> tuple[dict[tuple[str, str], SimResult], dict[tuple[str, str, str], Path], list[dict[str, Any]]]:
    """Every detailed and zoom run of the plan: the results as simulated (detailed runs), the logs written or
    reused, and a row per run simulated."""
    results: dict[tuple[str, str], SimResult] = {}
    logs: dict[tuple[str, str, str], Path] = {}
    runs: list[dict[str, Any]] = []
    zoom_of = {sec.ballast: sec.zoom for sec in ctx.plan.sections if sec.zoom is not None}
    for i, entry in enumerate(ctx.plan.runs, 1):
        path = ctx.log_dir / entry.log
        key = (entry.scenario, entry.controller, entry.kind)
        what = f"{entry.scenario} / {entry.controller}" + (" (zoom)" if entry.kind == "zoom" else "")
        if ctx.resume and path.is_file():
            logs[key] = path
            ctx.event(f"reused {what}: {path.relative_to(ctx.out).as_posix()}")
            continue
        r = _simulate_entry(ctx, i, entry, what, path)
        if entry.kind == "zoom":
            t0, t1 = zoom_of[entry.scenario]
            written = write_log(_slice(r, t0, t1), path, "parquet")
        else:
            written = write_log(r, path, "parquet")
            results[(entry.scenario, entry.controller)] = r
        logs[key] = written
        rel = written.relative_to(ctx.out).as_posix()
        if r.status == "ok":
            msg = f"ok {what} in {r.wall_time:.2f} s wall, log {rel}"
        elif r.status == "degraded":
            msg = f"degraded {what} in {r.wall_time:.2f} s wall: {'; '.join(r.status_reasons)}; log {rel}"
        else:
            msg = f"{r.status} {what}: {r.message}; partial log {rel}"
        ctx.event(msg)
        runs.append({"scenario": entry.scenario, "controller": entry.controller, "kind": entry.kind,
                     "status": r.status, "message": r.message, "log": rel})  # fmt: skip
    return results, logs, runs


def _simulate_entry(ctx: RunContext, i: int, entry: RunEntry, what: str, path: Path) -> SimResult:
    """Simulate run ``i`` of the plan; a Ctrl-C inside the compiled loop keeps its rows (not as a finished run)
    and raises KeyboardInterrupt."""
    sc = ctx.scenarios[entry.scenario]
    ctx.event(f"start {what} ({i}/{len(ctx.plan.runs)}, {sc.duration:g} s simulated)")
    try:
        every = 1 if entry.kind == "zoom" else ctx.log_every
        r = simulator.simulate(sc, controller=entry.controller, raise_on_failure=False, log_every=every)
    except Exception as exc:
        ctx.log(f"error {what}: {type(exc).__name__}: {exc}")
        raise
    if r.status == "interrupted":  # Ctrl-C inside the compiled loop: keep the rows, not as a finished run
        part = write_log(r, path.with_name(path.name.replace(".parquet", ".interrupted.parquet")), "parquet")
        ctx.log(f"interrupted {what} at t = {r.t[-1] if r.t.size else 0.0:g} s; its rows: "
                f"{part.relative_to(ctx.out).as_posix()}")  # fmt: skip
        raise KeyboardInterrupt
    return r


def _slice(r: SimResult, t0: float, t1: float) -> SimResult:
    """The rows of ``r`` with t in [t0, t1] (the last row alone when the run stopped before t0)."""
    idx = np.flatnonzero((r.t >= t0 - 1e-9) & (r.t <= t1 + 1e-9))
    if idx.size == 0:
        idx = np.array([r.t.size - 1])
    k = slice(int(idx[0]), int(idx[-1]) + 1)
    return dataclasses.replace(r, t=r.t[k], ref=r.ref[k], y=r.y[k], x=r.x[k], u=r.u[k], diag=r.diag[k],
                               torques=r.torques[k], stops=r.stops[k])  # fmt: skip


def seeded_ensembles(ctx: RunContext) -> dict[tuple[str, str], Path]:
    """(scenario, controller) -> table of every seeded ensemble of the plan (vertex ensembles aside)."""
    return {(e.scenario, e.controller): _seeded_ensemble(ctx, e) for e in ctx.plan.ensembles
            if not is_vertex_entry(e)}  # fmt: skip


def _seeded_ensemble(ctx: RunContext, e: EnsembleEntry) -> Path:
    """Run (or, resuming, reuse) the seeded ensemble of plan entry ``e``: random uncertainty, the plan's seeds,
    its runs' logs at the plan's band rate; the table written to ``log_dir / e.table``."""
    table = ctx.log_dir / e.table
    what = f"{e.scenario} / {e.controller}"
    if ctx.resume and table.is_file():
        ctx.event(f"reused ensemble {what}: {table.relative_to(ctx.out).as_posix()}")
        return table
    sc = ctx.scenarios[e.scenario]
    every = max(1, round(1.0 / (ctx.plan.band_hz * sc.Ts)))
    sc = dataclasses.replace(sc, log_every=int(every))
    folder = ctx.log_dir / e.logs
    if folder.is_dir():
        shutil.rmtree(folder)  # an interrupted ensemble's logs
    done = [0]

    def on_chunk(n_done: int, total: int) -> None:
        ctx.notify(f"runs {n_done - done[0]} {what} ({n_done}/{total})")
        done[0] = n_done

    ctx.log(f"start ensemble {what}: {len(ctx.plan.seeds)} seeds, random uncertainty, logs at "
            f"{ctx.plan.band_hz:g} Hz")  # fmt: skip
    try:
        ens = ensemble.simulate_many(sc, e.controller, seeds=list(ctx.plan.seeds), workers=ctx.workers,
                                     uncertainty="random", log_dir=folder, progress=on_chunk)  # fmt: skip
    except KeyboardInterrupt:
        ctx.log(f"interrupted ensemble {what} (its runs are redone on resume)")
        raise
    ens.to_parquet(table)
    fails = ens.failures()
    ctx.event(f"ensemble {what}: {ens.n_runs} runs in {ens.wall_time:.1f} s ({ens.backend}), "
              f"{len(fails)} did not finish, {100 * ens.degraded_rate:.0f} % degraded; "
              f"{table.relative_to(ctx.out).as_posix()}")  # fmt: skip
    return table


def vertex_ensembles(ctx: RunContext) -> dict[tuple[str, str], Path]:
    """(scenario, controller) -> table of every vertex ensemble of the plan."""
    return {(e.scenario, e.controller): _vertex_ensemble(ctx, e) for e in ctx.plan.ensembles if is_vertex_entry(e)}


def _vertex_ensemble(ctx: RunContext, e: EnsembleEntry) -> Path:
    """Run (or, resuming, reuse) the vertex ensemble of plan entry ``e``: every vertex of the box once, at the
    scenario's seed; the table written to ``log_dir / e.table``."""
    table = ctx.log_dir / e.table
    what = f"{e.scenario} / {e.controller}"
    sc = ctx.scenarios[e.scenario]
    if ctx.resume and table.is_file():
        ctx.event(f"reused vertices {what}: {table.relative_to(ctx.out).as_posix()}")
        return table

    def on_chunk(n_done: int, total: int) -> None:
        ctx.notify(f"vertices {what}: {n_done}/{total} runs")

    ctx.log(f"start vertices {what}: every vertex of the ±{100 * sc.uncertainty.level:g} % box over "
            f"{', '.join(sc.profile.vertex_parameters)}, noise seed {sc.seed}")  # fmt: skip
    try:
        ens = ensemble.simulate_many(sc, e.controller, seeds=[sc.seed], workers=ctx.workers, uncertainty="scenario",
                                     design="vertices", progress=on_chunk)  # fmt: skip
    except KeyboardInterrupt:
        ctx.log(f"interrupted vertices {what} (its runs are redone on resume)")
        raise
    ens.to_parquet(table)
    from ..report.vertices import vertex_map

    vmap = vertex_map(ens)
    ctx.event(f"vertices {what}: {ens.n_runs} runs in {ens.wall_time:.1f} s ({ens.backend}), {len(ens.failures())} "
              f"did not finish, {vmap.n_rows - vmap.n_failing} of {vmap.n_rows} vertices meet every judged target; "
              f"{table.relative_to(ctx.out).as_posix()}")  # fmt: skip
    return table


def baselines(ctx: RunContext, seeds: tuple[int, ...]) -> None:
    """The literature baselines (:func:`ricsmc.studies.literature.run_baselines`) on ``seeds``."""
    from .literature import run_baselines

    t0 = time.perf_counter()
    run_baselines(ctx.log_dir, ctx.plan.sections, ctx.scenarios, seeds, workers=ctx.workers, resume=ctx.resume,
                  log=ctx.log, notify=ctx.notify)  # fmt: skip
    ctx.event(f"baselines written in {time.perf_counter() - t0:.1f} s ({len(seeds)} seeds per controller)")


def write_loops(ctx: RunContext) -> None:
    """``loops.json`` when the plan has it (reused when resuming)."""
    if ctx.plan.loops is None:
        return
    path = ctx.log_dir / ctx.plan.loops
    if ctx.resume and path.is_file():
        ctx.event(f"reused loops {path.relative_to(ctx.out).as_posix()}")
        return
    t0 = time.perf_counter()
    _loops(ctx.plan, ctx.scenarios, path, ctx.workers, ctx.log)
    ctx.event(f"loops written: {path.relative_to(ctx.out).as_posix()} in {time.perf_counter() - t0:.1f} s")


def write_map(ctx: RunContext) -> None:
    """The map (:func:`ricsmc.analysis.paper_map.map_section`) when the plan has it."""
    if ctx.plan.map_dir is None:
        return
    from ..analysis.paper_map import map_section

    t0 = time.perf_counter()
    folder = (ctx.log_dir / ctx.plan.map_dir).resolve()
    section = map_section(folder, quick=ctx.plan.map_quick)
    ctx.event(f"map written: {len(section['figures'])} figures in {folder.name}/ in {time.perf_counter() - t0:.1f} s")
