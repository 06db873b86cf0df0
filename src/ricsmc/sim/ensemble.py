"""``simulate_many``: Monte Carlo over the parametric uncertainty and the sensor noise of a scenario.

Each run is ``prepare(scenario, controller, seed)`` + ``execute`` with a log rate of one row per run, so no
trajectory is kept: its metrics are the full-rate accumulators of the compiled loop (``result.metrics``).
A seed draws the true plant (``perturb``) and the sensor noise; wind and torque steps are deterministic in
ricsmc's disturbance model and the same in every run. Runs execute in-process, on a pool of local processes
or on a Dask cluster, in chunks of seeds (:mod:`ricsmc.sim._ensemble_workers`); the table is the same,
bit for bit, whatever the backend, worker count and chunk size (all columns but ``wall_time``). See
``docs/ensemble.md``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._config import ConfigError
from ..scenario import Scenario, UncertaintyConfig, load_scenario
from . import _ensemble_workers as W
from .ensemble_result import EnsembleResult, build_columns

__all__ = ["simulate_many", "EnsembleResult", "UNCERTAINTY_MODES", "MAX_CHUNK", "resolve_seeds"]

#: ``uncertainty=`` choices: the scenario's own [uncertainty] table, or its level and parameters in a mode
UNCERTAINTY_MODES = ("random", "worst", "none", "scenario")
MAX_CHUNK = 32  # runs per task at most (automatic chunking)
DEFAULT_DRAWS = 64  # rows of an lhs or random design when draws is not given
MAX_SEED = 2**63 - 1
MAX_WORKERS = 1024


def resolve_seeds(seeds: int | Sequence[int], base: int) -> np.ndarray:
    """Seeds of the runs: ``base + 0 .. base + N-1`` for an int N, else the sequence as given."""
    if isinstance(seeds, (bool, np.bool_)):
        raise ConfigError(f"seeds must be a number of runs >= 1 or a sequence of seeds, got {seeds!r}")
    if isinstance(seeds, (int, np.integer)):
        n = int(seeds)
        if n < 1:
            raise ConfigError(f"seeds (the number of runs) must be >= 1, got {n}")
        if base + n - 1 > MAX_SEED:
            raise ConfigError(f"seeds: scenario seed {base} + {n} runs passes the largest seed 2**63 - 1")
        return base + np.arange(n, dtype=np.int64)
    try:
        values = list(seeds)
    except TypeError:
        raise ConfigError(f"seeds must be a number of runs >= 1 or a sequence of seeds, got {seeds!r}") from None
    if not values:
        raise ConfigError("seeds must not be an empty sequence")
    for s in values:
        if isinstance(s, (bool, np.bool_)) or not isinstance(s, (int, np.integer)) or not 0 <= int(s) <= MAX_SEED:
            raise ConfigError(f"seeds must be integers in [0, 2**63 - 1], got {s!r}")
    return np.array([int(s) for s in values], dtype=np.int64)


def _uncertainty(sc: Scenario, uncertainty: str | UncertaintyConfig | None) -> UncertaintyConfig:
    if isinstance(uncertainty, UncertaintyConfig):
        return uncertainty
    mode = "random" if uncertainty is None else uncertainty
    if mode not in UNCERTAINTY_MODES:
        raise ConfigError(f"uncertainty must be one of {', '.join(UNCERTAINTY_MODES)} (or an UncertaintyConfig), "
                          f"got {uncertainty!r}")  # fmt: skip
    if mode == "scenario":
        return sc.uncertainty
    return dataclasses.replace(sc.uncertainty, mode=mode)


def _chunks(seeds: np.ndarray, size: int) -> list[W.Chunk]:
    pairs = tuple((i, int(s)) for i, s in enumerate(seeds))
    return [(c, pairs[a : a + size]) for c, a in enumerate(range(0, len(pairs), size))]


def _positive(name: str, value: Any, hi: int) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or not 1 <= value <= hi:
        raise ConfigError(f"{name} must be an integer in [1, {hi}], got {value!r}")
    return int(value)


def simulate_many(
    scenario: Scenario | str | Path,
    controller: str | None = None,
    *,
    seeds: int | Sequence[int],
    workers: int | None = None,
    client: Any = None,
    uncertainty: str | UncertaintyConfig | None = None,
    keep_logs: bool = False,
    log_dir: str | Path | None = None,
    chunk_size: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    worker_init: Callable[[], None] | None = None,
    design: str | None = None,
    design_parameters: Sequence[str] | None = None,
    draws: int | None = None,
) -> EnsembleResult:
    """Run ``scenario`` with ``controller`` once per seed and tabulate the metrics of every run.

    Parameters
    ----------
    scenario
        A scenario, or a shipped name / TOML path for :func:`~ricsmc.scenario.load_scenario`.
    controller
        Controller name (default: the scenario's). Each run designs it on the nominal model for its own start.
    seeds
        Number of runs N (seeds ``scenario.seed + 0 .. N-1``) or an explicit sequence of seeds.
    workers
        Local processes (default: every core this process may use; 1 runs in this process).
    client
        A ``dask.distributed.Client`` or a scheduler address ``"tcp://HOST:PORT"``: run the chunks there.
    uncertainty
        ``"random"`` (default), ``"worst"``, ``"none"`` with the scenario's level and parameters; ``"scenario"``
        for its ``[uncertainty]`` table as it is; or an :class:`~ricsmc.scenario.UncertaintyConfig`.
    keep_logs, log_dir
        Also write each run's Parquet log (at the scenario's ``log_every``) into ``log_dir``; giving
        ``log_dir`` implies ``keep_logs``. On a remote cluster the logs are written on the workers' disks.
    chunk_size
        Runs per task (default: about 8 tasks per worker, at most ``MAX_CHUNK`` runs).
    progress
        ``progress(done_runs, total_runs)``, called in this process after each finished chunk.
    worker_init
        Picklable callable run once in each worker process before its first run (e.g. to register a law);
        not called when running in-process.
    design
        ``None``: each seed draws its plant by ``uncertainty``. Else every row of a design over the box
        (:mod:`ricsmc.sim.designs`) runs once per seed, the seeds giving the sensor noise (rows outer:
        run = row * n_seeds + seed index; column ``design_row``): ``"vertices"`` (all 2^n vertices),
        ``"lhs"`` / ``"random"`` (``draws`` plants of a Latin hypercube / uniform design seeded by the
        scenario's seed).
    design_parameters
        The parameters the design spans (default: the profile's ``vertex_parameters`` for vertices, the
        scenario's ``uncertainty.parameters`` otherwise); the others keep their nominal values.
    draws
        Rows of an ``lhs`` or ``random`` design (default ``DEFAULT_DRAWS``).

    Returns
    -------
    EnsembleResult
        One row per run and axis; a run that diverges or fails is a row with its status and message.
    """
    sc = load_scenario(scenario) if isinstance(scenario, (str, Path)) else scenario
    if not isinstance(sc, Scenario):
        raise ConfigError(f"scenario must be a Scenario, a shipped name or a TOML path, got {type(sc).__name__}")
    sc = dataclasses.replace(sc, uncertainty=_uncertainty(sc, uncertainty))
    if controller is not None and not isinstance(controller, str):
        raise ConfigError(f"controller must be a controller name of the scenario (each run designs it for its "
                          f"drawn plant), got {type(controller).__name__}")  # fmt: skip
    name = controller or sc.controller
    sc.controller_config(name)  # unknown names raise here, listing the available ones
    seed_list = resolve_seeds(seeds, sc.seed)
    n_workers = _check_backend(client, workers)
    if keep_logs and log_dir is None:
        raise ConfigError("keep_logs=True needs log_dir, the folder for the runs' Parquet logs")
    every = sc.log_every if log_dir is not None else sc.n_periods
    params, design_rows, seed_list, rows = _design(sc, design, design_parameters, draws, seed_list)
    spec = W.Spec(sc, name, int(every), params, None if log_dir is None else str(log_dir), worker_init,
                  design_rows)  # fmt: skip

    t0 = time.perf_counter()
    W.probe(spec)
    records: list[W.RunRecord] = []
    total = len(seed_list)

    def collect(recs: list[W.RunRecord]) -> None:
        records.extend(recs)
        if progress is not None:
            progress(len(records), total)

    backend = _dispatch(spec, seed_list, client, n_workers, chunk_size, collect)
    cols = build_columns(records, spec.params, W.window_names(spec))
    if rows is not None:
        cols["design_row"] = np.repeat(rows, 2)
    return EnsembleResult(sc, name, cols, time.perf_counter() - t0, backend, design or "")


def _check_backend(client: Any, workers: int | None) -> int:
    """The local worker count (checked); the client is checked to be a Client or an address."""
    if client is not None and workers is not None:
        raise ConfigError("workers and client are exclusive: the Dask cluster's workers run the chunks")
    if client is not None and not isinstance(client, str) and not hasattr(client, "submit"):
        raise ConfigError(f"client must be a dask.distributed.Client or a scheduler address 'tcp://HOST:PORT', "
                          f"got {type(client).__name__}")  # fmt: skip
    return W.local_cores() if workers is None else _positive("workers", workers, MAX_WORKERS)


def _dispatch(spec: W.Spec, seed_list: np.ndarray, client: Any, n_workers: int, chunk_size: int | None,
              collect: Callable[[list[W.RunRecord]], None]) -> str:  # fmt: skip
    """Run the chunks on the Dask cluster, a local pool or this process; the backend's description."""
    total = len(seed_list)
    if client is not None:
        dc, owned = W.dask_client(client)
        try:
            slots = W.dask_threads(dc)
            size = _chunk_size(chunk_size, total, slots)
            W.run_dask(spec, _chunks(seed_list, size), dc, collect)
            return f"dask ({dc.scheduler.address}, {slots} threads)"
        finally:
            if owned:
                dc.close()
    n_workers = min(n_workers, total)
    size = _chunk_size(chunk_size, total, n_workers)
    if n_workers == 1:
        W.run_inprocess(spec, _chunks(seed_list, size), collect)
        return "in-process"
    W.run_pool(spec, _chunks(seed_list, size), n_workers, collect)
    return f"processes ({n_workers})"


def _design(sc: Scenario, design: str | None, parameters: Sequence[str] | None, draws: int | None,
            seeds: np.ndarray) -> tuple[tuple[str, ...], tuple[UncertaintyConfig, ...] | None, np.ndarray,
                                        np.ndarray | None]:  # fmt: skip
    """(delta columns, per-run uncertainty, per-run seeds, per-run design row) of a design: every row of the
    design once per seed, rows outer (see :func:`simulate_many`)."""
    if design is None:
        if parameters is not None or draws is not None:
            raise ConfigError("design_parameters and draws need a design (vertices, lhs or random)")
        return tuple(sc.uncertainty.parameters), None, seeds, None
    from .designs import design_deltas, design_parameters, design_uncertainties

    params = design_parameters(sc, design, parameters)
    if design == "vertices":
        if draws is not None:
            raise ConfigError("draws: a vertex design has 2^n rows (n parameters); draws is for lhs and random")
        deltas = design_deltas(design, params, sc.uncertainty.level)
    else:
        n = DEFAULT_DRAWS if draws is None else _positive("draws", draws, 10_000_000)
        deltas = design_deltas(design, params, sc.uncertainty.level, n, sc.seed)
    unc = design_uncertainties(sc, deltas, params)
    rows = np.repeat(np.arange(len(deltas), dtype=np.int64), len(seeds))
    return params, tuple(unc[int(r)] for r in rows), np.tile(seeds, len(deltas)).astype(np.int64), rows


def _chunk_size(chunk_size: int | None, total: int, slots: int) -> int:
    if chunk_size is not None:
        return _positive("chunk_size", chunk_size, 1_000_000)
    return max(1, min(MAX_CHUNK, math.ceil(total / (8 * slots))))
