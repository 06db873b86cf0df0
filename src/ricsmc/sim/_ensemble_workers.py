"""Where the runs of :func:`ricsmc.sim.ensemble.simulate_many` execute: in-process, a local process pool, Dask.

Every backend calls :func:`run_chunk` on chunks of ``(run index, seed)`` pairs and hands back one
:class:`RunRecord` per run, so the backends cannot drift apart: a run is ``prepare`` + ``execute`` of its
seed wherever it executes, and the same seeds give bit-identical records (but for ``wall_time`` and
``loop_time``).

Local pool: start method ``forkserver`` (``spawn`` where the platform has no forkserver). Plain ``fork``
copies the caller's threads' locks in whatever state they are (a rich progress bar, a Dask client or the
pool's own manager thread may hold one) and any numba threading layer the caller started, neither of which
is fork-safe. The fork server is a fresh, single-threaded interpreter that has imported this module (hence
numpy, numba and ricsmc) and nothing else, and compiled nothing: forking workers from it is safe and cheap,
and each worker loads the generated kernels once from the disk cache of :mod:`ricsmc._jit`, then reuses
them for every run of every chunk it is given. (This sets the process-wide forkserver preload list to this
module.) As with any spawn or forkserver pool, each worker re-imports the caller's main script: a script
that calls ``simulate_many`` with workers needs the ``if __name__ == "__main__":`` guard.

Worker crashes: each worker reports the chunk it starts on a queue. When a worker dies (segfault,
``os._exit``, the OOM killer) the pool is broken; the chunks that had started and not finished are rerun
alone in a fresh process that streams its records one by one, so the run the process died in is known
exactly: it becomes a row with status ``crashed`` naming the exit code, and the other runs of the chunk are
rerun. Chunks not yet started go to a new pool. A crash that does not recur alone (e.g. the OOM killer
picking a busy worker) leaves no trace in the table.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import pickle
import signal
import time
import uuid
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..metrics import METRIC_KEYS, WINDOW_KEYS, default_windows
from ..scenario import Scenario, UncertaintyConfig, perturb
from .simulator import execute, prepare

__all__ = ["Spec", "RunRecord", "run_chunk", "run_inprocess", "run_pool", "run_dask", "draw_deltas", "probe"]

Pairs = tuple[tuple[int, int], ...]  # ((run index, seed), ...)
Chunk = tuple[int, Pairs]  # (chunk id, pairs)
OnRecords = Callable[[list["RunRecord"]], None]


@dataclass(frozen=True)
class Spec:
    """What every run of an ensemble shares (pickled once per worker process)."""

    scenario: Scenario
    controller: str
    log_every: int
    params: tuple[str, ...]  # uncertain parameters, in the order of the delta columns
    log_dir: str | None = None
    worker_init: Callable[[], None] | None = None
    #: per run index, the uncertainty of a design (vertices, LHS draws: ``mode = "given"``); None: the scenario's
    draws: tuple[UncertaintyConfig, ...] | None = None
    #: laws registered from outside the package in the caller (:func:`ricsmc.laws.register_law`), registered
    #: again in each worker process before its first run
    laws: tuple[tuple[str, str], ...] = field(default_factory=lambda: _registrations())

    def scenario_of(self, run: int) -> Scenario:
        """The scenario of run ``run``: the ensemble's, with the run's design row as its uncertainty."""
        if self.draws is None:
            return self.scenario
        return replace(self.scenario, uncertainty=self.draws[run])


@dataclass(frozen=True)
class RunRecord:
    """One run: status, metrics (2 axes x METRIC_KEYS), drawn deltas, wall time [s] and log path."""

    run: int
    seed: int
    status: str
    message: str
    metrics: np.ndarray  # (2, len(METRIC_KEYS)): psi, phi
    delta: np.ndarray  # (len(params),)
    wall_time: float
    log: str = ""
    windows: np.ndarray | None = None  # (n_windows, 2, len(WINDOW_KEYS)): the evaluation windows' metrics
    loop_time: float = math.nan  # s, the compiled loop of ``execute`` alone (SimResult.wall_time)


def window_names(spec: Spec) -> tuple[str, ...]:
    """Names of the evaluation windows of the ensemble's scenario (:func:`ricsmc.metrics.default_windows`)."""
    return tuple(w[0] for w in default_windows(spec.scenario))


def draw_deltas(spec: Spec, seed: int, run: int = 0) -> np.ndarray:
    """The deltas ``perturb`` draws for ``seed`` (0 where not perturbed; NaN if the draw itself fails)."""
    sc = spec.scenario_of(run)
    try:
        _, delta = perturb(sc.plant, sc.uncertainty, seed)
    except Exception:  # an invalid perturbed record: the run's own row says why
        return np.full(len(spec.params), np.nan)
    return np.array([delta.get(p, 0.0) for p in spec.params], dtype=np.float64)


def _failed(spec: Spec, run: int, seed: int, status: str, message: str, wall: float = 0.0) -> RunRecord:
    nan = np.full((2, len(METRIC_KEYS)), np.nan)
    win = np.full((len(window_names(spec)), 2, len(WINDOW_KEYS)), np.nan)
    return RunRecord(run, seed, status, message, nan, draw_deltas(spec, seed, run), wall, windows=win)


def log_path(spec: Spec, seed: int, run: int = 0) -> Path:
    """Parquet log of run ``seed`` in ``spec.log_dir`` (of design row ``run`` when the ensemble has a design)."""
    assert spec.log_dir is not None
    tag = f"seed{seed}" if spec.draws is None else f"row{run}__seed{seed}"
    return Path(spec.log_dir) / f"{spec.scenario.name}__{spec.controller}__{tag}.parquet"


def run_one(spec: Spec, run: int, seed: int) -> RunRecord:
    """``prepare`` + ``execute`` of one seed; a failure of the run (not of the ensemble) is a record."""
    t0 = time.perf_counter()
    try:
        r = prepare(spec.scenario_of(run), spec.controller, seed, spec.log_every)
        res = execute(r)
    except Exception as exc:  # e.g. a drawn plant that cannot hover, or a design that fails for it
        return _failed(spec, run, seed, "error", f"{type(exc).__name__}: {exc}", time.perf_counter() - t0)
    if res.status == "interrupted":  # Ctrl-C in-process (workers ignore SIGINT): stop the ensemble
        raise KeyboardInterrupt
    metrics = np.array([[row[k] for k in METRIC_KEYS] for row in res.metrics], dtype=np.float64)
    names = window_names(spec)
    win = np.full((len(names), 2, len(WINDOW_KEYS)), np.nan)
    for row in res.window_metrics:
        win[names.index(row["window"]), ("psi", "phi").index(row["axis"])] = [row[k] for k in WINDOW_KEYS]
    delta = np.array([r.delta.get(p, 0.0) for p in spec.params], dtype=np.float64)
    status, message, log = res.status, res.message, ""
    if spec.log_dir is not None:
        from ..io.logs import write_log

        try:
            log = str(write_log(res, log_path(spec, seed, run)))
        except OSError as exc:
            status, message = "error", f"log not written: {exc}" + (f"; {message}" if message else "")
    return RunRecord(run, seed, status, message, metrics, delta, time.perf_counter() - t0, log, win, res.wall_time)


_WARM: set[tuple[str, str]] = set()


def _warm(spec: Spec) -> None:
    """Load the run's kernels in this process once, before any timed run (``loop_time`` then measures the loop,
    not the loading of the compiled kernels); a failure is left to the runs themselves to report."""
    from ..laws import get_law

    try:
        key = (
            spec.scenario.profile.kernel_module,
            get_law(spec.scenario.controller_config(spec.controller).kind).module,
        )
        if key not in _WARM:
            probe(spec)
            _WARM.add(key)
    except Exception:  # the run's own record says what is wrong
        return


def _registrations() -> tuple[tuple[str, str], ...]:
    from ..laws import registrations

    return registrations()


def run_chunk(spec: Spec, pairs: Pairs) -> list[RunRecord]:
    """The records of one chunk, in order."""
    if spec.laws:
        from ..laws import restore_registrations

        restore_registrations(spec.laws)
    _warm(spec)
    return [run_one(spec, run, seed) for run, seed in pairs]


def probe(spec: Spec) -> None:
    """Two periods on the nominal plant: loads (or compiles) the kernels into the disk cache before any
    worker starts, and raises configuration errors once instead of as one row per run."""
    sc = spec.scenario
    short = replace(sc, duration=2 * sc.Ts, uncertainty=replace(sc.uncertainty, mode="none"))
    execute(prepare(short, spec.controller, sc.seed, 1))


# ----------------------------------------------------------------------------------------------- in-process
def run_inprocess(spec: Spec, chunks: Sequence[Chunk], on_records: OnRecords) -> None:
    """Every chunk in this process, in order (``worker_init`` is not called)."""
    for _, pairs in chunks:
        on_records(run_chunk(spec, pairs))


# ---------------------------------------------------------------------------------------- worker processes
_SPEC: Spec | None = None
_STARTED: Any = None
_INIT_DONE: set[bytes] = set()


def _ensure_init(spec: Spec) -> None:
    """Run ``spec.worker_init`` once per process."""
    if spec.worker_init is None:
        return
    key = pickle.dumps(spec.worker_init)
    if key not in _INIT_DONE:
        spec.worker_init()
        _INIT_DONE.add(key)


def _worker_start(spec: Spec, started: Any) -> None:
    global _SPEC, _STARTED
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: it stops the pool
    _SPEC, _STARTED = spec, started
    _ensure_init(spec)


def _pool_task(cid: int, pairs: Pairs) -> tuple[int, list[RunRecord]]:
    assert _SPEC is not None
    _STARTED.put(cid)
    return cid, run_chunk(_SPEC, pairs)


def _isolated_main(spec: Spec, pairs: Pairs, conn: Any) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _ensure_init(spec)
    for run, seed in pairs:
        conn.send(run_one(spec, run, seed))
    conn.close()


def _context() -> Any:
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload([__name__])
        return ctx
    return mp.get_context("spawn")


def _exit_text(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


def _isolate(ctx: Any, spec: Spec, pairs: Pairs) -> list[RunRecord]:
    """Rerun ``pairs`` in fresh processes, one record at a time; the run a process dies in is ``crashed``."""
    out: list[RunRecord] = []
    todo = list(pairs)
    while todo:
        recv, send = ctx.Pipe(duplex=False)
        proc = ctx.Process(target=_isolated_main, args=(spec, tuple(todo), send), daemon=True)
        proc.start()
        send.close()
        got: list[RunRecord] = []
        try:
            while len(got) < len(todo):
                got.append(recv.recv())
        except EOFError:
            pass
        finally:
            recv.close()
        proc.join()
        out += got
        todo = todo[len(got) :]
        if todo:
            run, seed = todo.pop(0)
            msg = (f"worker process died ({_exit_text(proc.exitcode)}) while running seed {seed}, also when "
                   f"rerun alone; the other runs of its chunk were rerun")  # fmt: skip
            out.append(_failed(spec, run, seed, "crashed", msg))
    return out


def _pool_pass(ctx: Any, spec: Spec, pending: dict[int, Pairs], workers: int,
               on_records: OnRecords) -> tuple[set[int], set[int], str]:  # fmt: skip
    """One pool over ``pending``: (chunks done, chunks in flight when the pool broke, break message)."""
    started = ctx.SimpleQueue()
    ex = ProcessPoolExecutor(min(workers, len(pending)), mp_context=ctx, initializer=_worker_start,
                             initargs=(spec, started))  # fmt: skip
    done: set[int] = set()
    broken = ""
    try:
        futures = [ex.submit(_pool_task, cid, pairs) for cid, pairs in pending.items()]
        for f in as_completed(futures):
            try:
                cid, records = f.result()
            except BrokenProcessPool as exc:
                broken = str(exc)
                continue
            done.add(cid)
            on_records(records)
    except BaseException:
        ex.shutdown(wait=False, cancel_futures=True)
        raise
    ex.shutdown(wait=True)
    in_flight: set[int] = set()
    if broken:
        while not started.empty():
            in_flight.add(started.get())
        in_flight -= done
    started.close()
    return done, in_flight, broken


def run_pool(spec: Spec, chunks: Sequence[Chunk], workers: int, on_records: OnRecords) -> None:
    """Every chunk on a pool of ``workers`` local processes, crashes isolated (module docstring)."""
    ctx = _context()
    pending = dict(chunks)
    while pending:
        done, in_flight, broken = _pool_pass(ctx, spec, pending, workers, on_records)
        for cid in done:
            del pending[cid]
        if not pending:
            break
        if not in_flight:
            raise RuntimeError(f"the worker processes died before running any chunk ({broken}); check worker_init "
                               f"and the memory available")  # fmt: skip
        for cid in sorted(in_flight):
            on_records(_isolate(ctx, spec, pending.pop(cid)))


# ------------------------------------------------------------------------------------------------- Dask
def _dask_task(spec: Spec, pairs: Pairs) -> list[RunRecord]:
    _ensure_init(spec)
    return run_chunk(spec, pairs)


def run_dask(spec: Spec, chunks: Sequence[Chunk], client: Any, on_records: OnRecords) -> None:
    """Every chunk as one task on the Dask cluster of ``client``; a chunk whose workers kept dying
    (``KilledWorker``) becomes ``crashed`` rows for each of its seeds."""
    from distributed import as_completed as dask_completed
    from distributed.scheduler import KilledWorker

    token = uuid.uuid4().hex[:12]
    spec_f = client.scatter(spec, broadcast=True, hash=False)
    futures = {
        client.submit(_dask_task, spec_f, pairs, key=f"ricsmc-mc-{token}-{cid}", pure=False): pairs
        for cid, pairs in chunks
    }
    try:
        # loop=: a Client made with set_as_default=False is not the default client, which as_completed would
        # otherwise look up (ValueError "No clients found" against a real scheduler)
        for f in dask_completed(list(futures), loop=client.loop):
            pairs = futures[f]
            try:
                records = f.result()
            except KilledWorker as exc:
                seeds = ", ".join(str(s) for _, s in pairs)
                msg = f"Dask worker died running the chunk of seeds {seeds} ({exc})"
                records = [_failed(spec, run, seed, "crashed", msg) for run, seed in pairs]
            on_records(records)
            f.release()
    except BaseException:
        client.cancel(list(futures))
        raise
    finally:
        client.cancel([spec_f])


def dask_client(client: Any) -> tuple[Any, bool]:
    """``(Client, owned)`` for a Client or a scheduler address (``owned``: close it when done)."""
    if isinstance(client, str):
        try:
            from distributed import Client
        except ImportError:
            raise ImportError("the Dask backend needs the optional extra: pip install 'ricsmc[mc]'") from None
        return Client(client, set_as_default=False), True
    return client, False


def dask_threads(client: Any) -> int:
    """Total worker threads of the cluster (at least 1)."""
    return max(1, int(sum(client.nthreads().values())))


def local_cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1
