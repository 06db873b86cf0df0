"""The real-time log: a preallocated ring the loop fills, and a writer thread that streams it to disk.

The loop copies each logged period into the ring (:meth:`LogRing.put`, no allocation) and every ``flush_s``
hands the writer thread the range of new rows (:meth:`LogRing.flush`, one queue item). The writer thread turns
the rows into the simulator's columns plus the timing columns and appends them to a
:class:`ricsmc.io.stream.LogStream` (Arrow IPC, written through on every batch), so the loop never waits
for the disk and a ``kill -9`` loses at most the rows of the current flush interval. When the writer falls
behind by the ring's capacity, the loop drops rows rather than block, and counts them.
"""

from __future__ import annotations

import queue
import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..laws._spec import ND
from ..sim.result import SimResult
from .timing import TIMING_COLUMNS

__all__ = ["LogRing", "RtResult", "rt_result"]

#: rt_mode values: the law ran, the period was skipped (overrun policy "skip"), safe stop (ramp or hold)
MODE_LAW, MODE_SKIPPED, MODE_SAFE = 0, 1, 2


@dataclass
class RtResult:
    """A real-time run: the simulator's :class:`SimResult` of the logged rows plus the timing columns and the
    ``realtime`` summary (stored in the log's metadata under ``ricsmc.realtime``)."""

    sim: SimResult
    timing: dict[str, np.ndarray]
    realtime: dict[str, Any] = field(default_factory=dict)
    path: Any = None  # the final log, once written

    def __getattr__(self, name: str) -> Any:
        if name in ("sim", "timing", "realtime", "path"):
            raise AttributeError(name)
        return getattr(self.sim, name)

    @property
    def extra_metadata(self) -> dict[str, Any]:
        return {"realtime": self.realtime}

    def columns(self) -> dict[str, np.ndarray]:
        """The simulator's columns, then the timing columns."""
        cols = self.sim.columns()
        cols.update(self.timing)
        return cols


def rt_result(run: Any, t: np.ndarray, R: np.ndarray, Y: np.ndarray, X: np.ndarray, U: np.ndarray, D: np.ndarray,
              STOP: np.ndarray, timing: dict[str, np.ndarray], external: bool) -> RtResult:  # fmt: skip
    """An :class:`RtResult` of rows; ``external``: the scenario's disturbances act on this plant (twins)."""
    sc, prof, ctrl = run.scenario, run.scenario.profile, run.ctrl
    dt = run.disturbances.torque(t) if external else np.zeros((t.size, 2))
    sim = SimResult(
        t=t, ref=R, y=Y, x=X, u=U, diag=D, torques=prof.torques(run.true_p, t, X, U, dt), stops=STOP, scenario=sc,
        controller=ctrl.name, seed=run.seed, true_plant=run.true_p, delta=run.delta, log_every=run.log_every,
        law=ctrl.kind, torque_names=prof.torque_names, law_info=ctrl.design.info,
    )  # fmt: skip
    return RtResult(sim, timing)


class LogRing:
    """Ring of ``cap`` log rows and the writer thread that streams them to ``stream`` (a LogStream)."""

    def __init__(self, run: Any, cap: int, stream: Any, external: bool, angle_offset: np.ndarray):
        nx = run.scenario.profile.nx
        self.run, self.cap, self.stream, self.external = run, int(cap), stream, external
        self.K = np.zeros(cap, dtype=np.int64)
        self.X = np.zeros((cap, nx))
        self.Y = np.zeros((cap, 2))
        self.U = np.zeros((cap, 3))
        self.D = np.zeros((cap, 2, ND))
        self.R = np.zeros((cap, 3, 3))
        self.STOP = np.zeros(cap, dtype=np.int64)
        self.T = np.zeros((cap, len(TIMING_COLUMNS)))  # wake, compute, io, overrun, mode
        self.head = 0  # rows put (monotonic)
        self.flushed = 0  # rows handed to the writer
        self.taken = 0  # rows the writer has copied out of the ring
        self.dropped = 0
        self.errors: list[str] = []
        self.angle_offset = angle_offset
        self._q: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._work, name="ricsmc-rt-writer", daemon=True)

    def start(self) -> None:
        """Write the header (zero rows)."""
        self.stream.append_result(self._result(0, 0))

    def start_writer(self, fifo_priority: int = 0) -> None:
        """Start the writer thread. Started after the loop's scheduling grants, it inherits the loop's CPU and,
        with ``fifo_priority`` > 0, runs SCHED_FIFO at that (lower) priority: a writer preempted by other
        processes while it holds the interpreter lock would stall the loop for a time slice."""
        self._prio = int(fifo_priority)
        self._thread.start()

    def full(self) -> bool:
        return self.head - self.taken >= self.cap

    def writer_alive(self) -> bool:
        return self._thread.is_alive()

    def flush(self) -> None:
        """Hand the rows put since the last flush to the writer (the loop calls this every flush_s)."""
        if self.head > self.flushed:
            self._q.put((self.flushed, self.head))
            self.flushed = self.head

    def close(self, timeout: float = 30.0) -> None:
        """Flush, let the writer finish and stop it."""
        self.flush()
        if self._thread.is_alive():
            self._q.put(None)
            self._thread.join(timeout)
        elif self._thread.ident is None:  # never started: write what the loop put, here
            self._thread = threading.Thread(target=self._work, daemon=True)
            self._q.put(None)
            self._thread.start()
            self._thread.join(timeout)

    def _result(self, a: int, b: int) -> RtResult:
        idx = np.arange(a, b) % self.cap
        run = self.run
        K = self.K[idx]
        t = K * run.scenario.Ts
        timing = {name: self.T[idx, i].copy() for i, name in enumerate(TIMING_COLUMNS)}
        return rt_result(run, t, self.R[idx], self.Y[idx], self.X[idx], self.U[idx], self.D[idx], self.STOP[idx],
                         timing, self.external)  # fmt: skip

    def _work(self) -> None:
        import os

        if getattr(self, "_prio", 0) > 0:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self._prio))
            except OSError:
                pass
        while True:
            item = self._q.get()
            if item is None:
                return
            a, b = item
            try:
                part = self._result(a, b)  # fancy indexing copies: the ring rows may be reused from here on
                self.taken = b
                self.stream.append(part.columns())
            except Exception as exc:  # a full disk must not stop the loop; reported at the end
                self.taken = b
                if len(self.errors) < 5:
                    self.errors.append(f"{type(exc).__name__}: {exc}")
