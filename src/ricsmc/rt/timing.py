"""Clocks of the real-time loop and the timing summary.

:class:`WallClock` paces on an absolute schedule: it sleeps with ``clock_nanosleep(CLOCK_MONOTONIC,
TIMER_ABSTIME)`` to ``spin_s`` before the deadline, then spins on the monotonic clock to the deadline; the
deadline is computed from the start (``t0 + k Ts``), never by sleeping Ts, so errors never accumulate.
:class:`SimClock` is a simulated clock for tests: sleeping jumps to the deadline and time advances only when
told (:meth:`SimClock.advance`), so a run is deterministic and an overrun can be staged exactly.
Times are integer nanoseconds of ``CLOCK_MONOTONIC`` (the same clock in every process of the machine, which
the watchdog, the UDP server and the MF624 emulator share).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
import time
from typing import Any

import numpy as np

__all__ = ["WallClock", "SimClock", "summarize", "TIMING_COLUMNS"]

#: per-period timing columns of a real-time log, in nanoseconds (float64 for the log format)
TIMING_COLUMNS = ("rt_wake_ns", "rt_compute_ns", "rt_io_ns", "rt_overrun", "rt_mode")

CLOCK_MONOTONIC = 1
TIMER_ABSTIME = 1


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


def _libc_nanosleep() -> Any:
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        fn = libc.clock_nanosleep
        fn.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.POINTER(_Timespec), ctypes.c_void_p]
        fn.restype = ctypes.c_int
        return fn
    except (OSError, AttributeError):
        return None


class WallClock:
    """Monotonic wall clock with absolute-deadline sleeps (see the module docstring)."""

    simulated = False

    def __init__(self, spin_s: float = 1e-4):
        self.spin_ns = int(spin_s * 1e9)
        self._sleep = _libc_nanosleep()
        self._ts = _Timespec()  # preallocated: no allocation per sleep
        self._ref = ctypes.byref(self._ts)
        self.now = time.monotonic_ns

    def sleep_until(self, deadline: int) -> None:
        """Return at ``deadline`` [ns] or just after it (immediately when it has passed)."""
        now = time.monotonic_ns
        target = deadline - self.spin_ns
        if target > now():
            if self._sleep is not None:
                self._ts.tv_sec, self._ts.tv_nsec = divmod(target, 1_000_000_000)
                while self._sleep(CLOCK_MONOTONIC, TIMER_ABSTIME, self._ref, None) == 4:  # EINTR: sleep on
                    pass
            else:
                time.sleep((target - now()) * 1e-9)
        while now() < deadline:
            pass


class SimClock:
    """Simulated clock: :meth:`sleep_until` jumps to the deadline; :meth:`advance` models work that takes time."""

    simulated = True

    def __init__(self, start_ns: int = 0):
        self.t = int(start_ns)

    def now(self) -> int:
        return self.t

    def sleep_until(self, deadline: int) -> None:
        self.t = max(self.t, int(deadline))

    def advance(self, ns: float) -> None:
        """Let ``ns`` nanoseconds pass (e.g. a staged slow law step)."""
        self.t += int(ns)


def _pct(a: np.ndarray) -> dict[str, float]:
    if a.size == 0:
        return {"p50": math.nan, "p99": math.nan, "p99.9": math.nan, "max": math.nan, "mean": math.nan}
    q = np.percentile(a, [50.0, 99.0, 99.9])
    return {"p50": float(q[0]), "p99": float(q[1]), "p99.9": float(q[2]), "max": float(a.max()),
            "mean": float(a.mean())}  # fmt: skip


def summarize(wake: np.ndarray, compute: np.ndarray, io: np.ndarray, overrun: np.ndarray,
              mode: np.ndarray) -> dict[str, Any]:  # fmt: skip
    """Percentiles (ns) of wake latency, compute and I/O time over the periods the law ran (mode 0), and the
    overrun and skipped-period counts."""
    ran = mode == 0
    runs = np.diff(np.concatenate([[0], (overrun > 0).astype(np.int8), [0]]))
    longest = int((np.flatnonzero(runs < 0) - np.flatnonzero(runs > 0)).max()) if (overrun > 0).any() else 0
    return {
        "periods": int(mode.size),
        "law_periods": int(ran.sum()),
        "wake_latency_ns": _pct(wake[ran]),
        "compute_ns": _pct(compute[ran]),
        "io_ns": _pct(io[ran]),
        "overruns": int((overrun > 0).sum()),
        "max_consecutive_overruns": longest,
        "skipped_periods": int((mode == 1).sum()),
    }
