"""How a real-time run ends: the last line of the safe path, the watchdog stopped, the result built from the
streamed log (:func:`ricsmc.rt.run_realtime`)."""

from __future__ import annotations

import os
import signal
import time
from typing import Any

import numpy as np

from ..io.stream import LogStream
from ..laws._spec import ND
from ..status import judge
from .backends import Backend
from .logger import LogRing, RtResult, rt_result
from .timing import TIMING_COLUMNS, summarize
from .watchdog import DONE, SAFE_WRITES, TRIP_NOW, TRIP_T, TRIPPED

__all__ = ["final_safe", "stop_watchdog", "finish_files", "build_result"]


def final_safe(be: Backend, hb: Any, notes: list[str]) -> None:
    """``backend.safe()``; on failure ``backend.close()``; on failure the watchdog trips (TRIP_NOW)."""
    try:
        be.safe()
        if hb is not None and hb.a[0] != TRIPPED:
            hb.a[0] = DONE  # outputs safe: disarm before close (which may wait, e.g. for the UDP server's counters)
        be.close()
        return
    except Exception as exc:
        notes.append(f"safe stop: backend.safe() failed ({type(exc).__name__}: {exc})")
    try:
        be.close()
        return
    except Exception as exc:
        notes.append(f"safe stop: backend.close() failed ({type(exc).__name__}: {exc})")
    if hb is not None:
        hb.a[0] = TRIP_NOW
        t_end = time.monotonic() + 1.0
        while hb.a[0] != TRIPPED and time.monotonic() < t_end:
            time.sleep(0.001)
        notes.append("safe stop: the watchdog drove the outputs safe" if hb.a[0] == TRIPPED
                     else "safe stop: the watchdog did not answer: CHECK THE OUTPUTS")  # fmt: skip


def stop_watchdog(proc: Any, hb: Any) -> dict[str, Any]:
    if proc is None or hb is None:
        return {"running": False}
    info = {"running": True, "tripped": hb.a[0] == TRIPPED or hb.a[TRIP_T] != 0, "trip_time_ns": int(hb.a[TRIP_T]),
            "safe_writes": int(hb.a[SAFE_WRITES])}  # fmt: skip
    hb.a[0] = DONE
    try:
        proc.wait(timeout=5.0)
    except Exception:
        proc.kill()
    info["exit_code"] = proc.returncode
    hb.close(unlink=True)
    return info


def finish_files(ring: LogRing, stream: LogStream, grants: Any, old: dict[int, Any], proc: Any, hb: Any,
                  tmpdir: Any) -> None:  # fmt: skip
    if grants is not None:
        grants.release()
    for s, h in old.items():
        signal.signal(s, h)
    stop_watchdog(proc, hb)
    try:
        ring.close(5.0)
    finally:
        stream.close()


def build_result(run: Any, cols: dict[str, np.ndarray], ring: LogRing, M: Any, kind: str, reason: str,
            ran: int) -> RtResult:  # fmt: skip
    """The run's :class:`RtResult` from the streamed columns, the metrics accumulators and the stop."""
    sc, prof = run.scenario, run.scenario.profile
    if cols:
        nrow = cols["t"].size
        R = np.zeros((nrow, 3, 3))
        for i, ax in enumerate(("psi", "phi")):
            R[:, i, 0], R[:, i, 1], R[:, i, 2] = cols[f"{ax}_ref"], cols[f"d{ax}_ref"], cols[f"dd{ax}_ref"]
        R[:, 2, 0] = cols["u3_ref"]
        D = np.zeros((nrow, 2, ND))
        for j, name in enumerate(("sigma", "dhat", "tau_cmd", "rate_hat")):
            D[:, 0, j], D[:, 1, j] = cols[f"{name}_psi"], cols[f"{name}_phi"]
        X = np.column_stack([cols[f"x_{s}"] for s in prof.state_names])
        Y = np.column_stack([cols["psi_meas"], cols["phi_meas"]])
        U = np.column_stack([cols["u1"], cols["u2"], cols["u3"]])
        timing = {c: np.asarray(cols[c], dtype=np.float64) for c in TIMING_COLUMNS}
        res = rt_result(run, np.asarray(cols["t"]), R, Y, X, U, D, np.asarray(cols["stop"], dtype=np.int64),
                        timing, ring.external)  # fmt: skip
    else:
        z = np.zeros(0)
        res = rt_result(run, z, np.zeros((0, 3, 3)), np.zeros((0, 2)), np.zeros((0, prof.nx)), np.zeros((0, 3)),
                        np.zeros((0, 2, ND)), np.zeros(0, dtype=np.int64), {c: z for c in TIMING_COLUMNS},
                        ring.external)  # fmt: skip
    sim = res.sim
    status = {"completed": "ok", "signal": "interrupted"}.get(kind, "diverged")
    sim.status = status
    sim.message = "" if kind == "completed" else f"safe stop ({kind}): {reason}"
    ctrl = run.ctrl
    sim.metrics = run.plan.finalize(M, sc.name, ctrl.name, status)
    sim.window_metrics = run.plan.finalize_windows(M, sc.name, ctrl.name)
    sim.step_metrics = run.plan.finalize_steps(M, sc.name, ctrl.name)
    if kind == "completed":
        judge(sim, ctrl.law, None)
    else:
        judge(sim, ctrl.law, None)
        sim.events.append((ran * sc.Ts, sim.message))
    tm = res.timing
    res.realtime = {"stop_kind": kind, "stop_reason": reason,
                    "timing": summarize(tm["rt_wake_ns"], tm["rt_compute_ns"], tm["rt_io_ns"], tm["rt_overrun"],
                                        tm["rt_mode"]),
                    "pid": os.getpid()}  # fmt: skip
    return res
