"""The real-time loop: :func:`run_realtime` (``ricsmc rt``).

One period k (deadline t0 + k Ts on an absolute schedule)::

    sleep to the deadline (WallClock: clock_nanosleep to spin_s before it, then spin); wake latency
    y   = backend.read(k)                                  envelope on y and its rate
    cmd = (0, 0, u3_k); law step (P, S, t, y, r_k, fb, cmd, diag)       the simulator's step and pieces
    check cmd and S finite (check_law_py); u = actuator (actuate_py)    envelope on u
    backend.write(k, u); heartbeat to the watchdog
    metrics (metrics_py on the twin's state, else metrics_y_py on y); the row into the log ring
    overrun if the period ends after the next deadline -> policy skip | late | stop

Every way out (the end of the run, SIGINT, SIGTERM, an exception in the law, a non-finite command, the
envelope, a backend error, too many overruns, the watchdog) goes through the safe stop: the main rotor
ramped down over ``safe_ramp_s`` where the backend still works, then ``backend.safe()`` (0 V), in a
``finally`` whose own failure falls back to ``backend.close()`` and, last, to the watchdog (asked to trip).
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from .._config import ConfigError
from ..io.stream import LogStream, read_stream
from ..laws._spec import ND
from ..scenario import Scenario, load_scenario
from ..sim.simulator import Controller, prepare
from ..status import judge
from . import system
from .backends import Backend, BackendError, open_spec
from .logger import MODE_LAW, MODE_SAFE, MODE_SKIPPED, LogRing, RtResult, rt_result
from .safety import Envelope, ramp_value
from .timing import TIMING_COLUMNS, WallClock, summarize
from .watchdog import ARMED, DONE, TRIP_GAP, TRIP_NOW, TRIP_T, TRIPPED, start_watchdog

__all__ = ["run_realtime", "RtResult", "STOP_KINDS"]

#: why a run ended (``realtime.stop_kind`` in the log)
STOP_KINDS = ("completed", "signal", "controller", "nonfinite", "envelope", "backend", "overrun", "watchdog", "estop")
_SIGNAL_NAMES: dict[int, str] = {int(signal.SIGINT): "SIGINT", int(signal.SIGTERM): "SIGTERM"}


class _Stop(Exception):
    def __init__(self, kind: str, reason: str, ramp: bool = True):
        super().__init__(reason)
        self.kind, self.reason, self.ramp = kind, reason, ramp


def _scenario(scenario: str | Path | Scenario, duration: float | None) -> Scenario:
    if isinstance(scenario, Scenario):
        sc = scenario
        if duration is not None:
            if not duration > 0:
                raise ConfigError(f"--duration must be > 0 s, got {duration:g}")
            sc = dataclasses.replace(sc, duration=float(duration))
            sc.check("")
        return sc
    return load_scenario(scenario, {"duration": float(duration)} if duration is not None else None)


def _angle_offset(run: Any) -> np.ndarray:
    """User-frame angles of the zero state (a state for a rig's log: x_psi = y_psi - offset, etc.)."""
    y = np.zeros(2)
    run.kmod.sense_py(np.zeros(run.scenario.profile.nx), np.zeros(2), 0.0, y)
    return y


def _warm(run: Any, step: Any, compiled: bool) -> None:
    """Call every compiled piece once on copies (loads or compiles them before the clock starts)."""
    km = run.kmod
    x, y, u, cmd = run.x0.copy(), np.zeros(2), np.zeros(3), np.zeros(3)
    diag, info, r = np.zeros((2, ND)), np.zeros(4), np.zeros((3, 3))
    S = run.ctrl.init()
    km.sense_py(x, np.zeros(2), run.res, y)
    if compiled:
        step(run.ctrl.design.params, S, 0.0, y, r, run.fb0.copy(), cmd, diag)
    km.check_law_py(cmd, S, 0, info)
    km.actuate_py(run.ap, run.ast0.copy(), cmd, u, run.fb0.copy())
    M = run.plan.arrays()
    km.metrics_py(M, 0, 0.0, x, r, u, diag, 0)
    km.metrics_y_py(M, 0, 0.0, y, r, u, diag, 0)
    L = (np.zeros((1, x.size)), np.zeros((1, 2)), np.zeros((1, 3)), np.zeros((1, 2, ND)), np.zeros((1, 3, 3)))
    km.rt_log_py(0, x, y, u, diag, r, *L)
    km.advance_py(x, u, run.kp, run.xmax, np.zeros((3 * run.scenario.substeps, 2)), 0.0, run.scenario.Ts,
                  run.scenario.substeps, 0, info)  # fmt: skip


class _Refs:
    """References of the run, produced in order in chunks (the prefilter state carried)."""

    def __init__(self, run: Any, chunk: int = 250):
        self.run, self.chunk = run, chunk
        self.k0, self.m, self.next = 0, 0, 0
        self.R = np.zeros((0, 3, 3))

    def row(self, k: int) -> int:
        while not self.k0 <= k < self.k0 + self.m:
            sc, run = self.run.scenario, self.run
            k0, m = self.next, self.chunk
            t = np.arange(k0, k0 + m) * sc.Ts
            R = np.zeros((m, 3, 3))
            R[:, 0, :] = run.refs[0].chunk(t)
            R[:, 1, :] = run.refs[1].chunk(t)
            if sc.profile.has_ballast:
                R[:, 2, 0] = sc.ballast.command(t)
            self.R, self.k0, self.m, self.next = R, k0, m, k0 + m
        return k - self.k0


def run_realtime(scenario: str | Path | Scenario, backend: str | Backend = "twin",
                 controller: str | Controller | None = None, duration: float | None = None,
                 out: str | Path | None = None, *, clock: Any = None, seed: int | None = None,
                 step: Any = None, fmt: str = "parquet", force: bool = False,
                 on_start: Any = None) -> RtResult:  # fmt: skip
    """Run ``controller`` on ``scenario`` in real time against ``backend`` and log it.

    Parameters
    ----------
    scenario : name, TOML path or :class:`~ricsmc.scenario.Scenario`; its ``[realtime]`` table configures the loop.
    backend : ``"twin"``, ``"udp://HOST:PORT"``, ``"mf624[:/dev/uioN]"`` or a :class:`~ricsmc.rt.backends.Backend`.
    controller : controller name or designed :class:`~ricsmc.sim.simulator.Controller` (default: the scenario's).
    duration : run length [s] (default: the scenario's ``duration``).
    out : folder of the log ``{scenario}__{controller}.{fmt}`` (streamed to ``.partial.arrows`` while running);
        None keeps the rows in memory only (the stream goes to a temporary file).
    clock : :class:`~ricsmc.rt.timing.WallClock` (default) or :class:`~ricsmc.rt.timing.SimClock` (tests: no
        watchdog, no real-time scheduling, deterministic).
    seed : seed of the twin's noise and uncertainty (default: the scenario's).
    step : a plain-Python step ``step(P, S, t, y, r, fb, cmd, diag)`` used instead of the law's (tests, a law
        under development); the law's design still provides P, S and the actuator stage.
    on_start : called with the opened backend just before the first period (tests).

    Returns
    -------
    RtResult with the log's rows, the timing columns and ``realtime`` (timing summary, overruns, grants,
    backend counters, ``stop_kind`` and ``stop_reason``); ``status`` is ``ok``/``degraded`` when the run
    completed, ``interrupted`` on SIGINT/SIGTERM, ``diverged`` on any other safe stop.
    """
    from ..io.logs import write_log
    from ..io.paths import log_file, prepare_out

    sc = _scenario(scenario, duration)
    cfg = sc.realtime
    clock = clock if clock is not None else WallClock(cfg.spin_s)
    simulated = bool(getattr(clock, "simulated", False))
    run = prepare(sc, controller, seed)
    ctrl = run.ctrl
    compiled = step is None and ctrl.law.compiled
    law_step = step if step is not None else (run.kmod.law_step_py if compiled else ctrl.law.step)
    be = open_spec(backend, cfg)

    # files
    tmpdir = None
    if out is not None:
        out = prepare_out(Path(out))
        final = log_file(out, sc.name, ctrl.name, fmt)
        partial = final.with_name(final.name.rsplit(".", 1)[0] + ".partial.arrows")
        if not force and (final.exists() or partial.exists()):
            raise ConfigError(f"{final if final.exists() else partial} exists; use --force to overwrite it")
        partial.unlink(missing_ok=True)
    else:
        import tempfile

        tmpdir = tempfile.TemporaryDirectory(prefix="ricsmc-rt-")
        final = None
        partial = Path(tmpdir.name) / "run.partial.arrows"

    _warm(run, law_step, compiled or step is None)
    n, ts = run.n, sc.Ts
    wd_limit_s, wd_key = be.watchdog_limit(cfg, ts)
    ts_ns = int(round(ts * 1e9))
    every = run.log_every
    ramp_steps = int(round(cfg.safe_ramp_s / ts))
    rows_total = (n + every - 1) // every + ramp_steps + 1
    flush_rows = max(1, int(round(cfg.flush_s / ts)) // every)
    cap = max(2 * flush_rows, min(rows_total + 1, int(round(cfg.buffer_s / ts)) // every + 1))
    offset = _angle_offset(run)
    # buffers (preallocated: nothing below allocates arrays per period)
    P, S = ctrl.design.params, ctrl.init()
    ast, fb = run.ast0.copy(), run.fb0.copy()
    y, cmd, u = np.zeros(2), np.zeros(3), np.zeros(3)
    u[:] = run.u0
    diag, info = np.zeros((2, ND)), np.zeros(4)
    xs = np.full(sc.profile.nx, np.nan)
    M = run.plan.arrays()
    km = run.kmod
    refs = _Refs(run)
    env = Envelope(cfg.envelope, sc)
    stream = LogStream(partial)
    external = be.applies_disturbances
    ring = LogRing(run, cap, stream, external, offset)
    notes: list[str] = []
    stop_kind, stop_reason = "completed", ""
    signals: list[int] = []
    wd_proc, hb = None, None
    grants = None
    old_handlers: dict[int, Any] = {}
    t_start = time.time()
    k = 0
    ran = 0
    blocks = [0]  # net growth of the interpreter's allocated blocks over the periods (a completed run)

    def on_signal(signum: int, _frame: Any) -> None:
        signals.append(signum)

    def put_row(kk: int, mode: int, wake: int, comp: int, io: int, ovr: int, hit: int) -> None:
        if kk % every and mode == MODE_LAW:
            return
        if ring.full():
            if simulated:  # no deadline to keep: wait for the writer instead of losing rows
                ring.flush()
                while ring.full() and ring.writer_alive():
                    time.sleep(0.0002)
            if ring.full():
                ring.dropped += 1
                return
        row = ring.head % ring.cap
        km.rt_log_py(row, xs, y, u, diag, refs.R[refs.row(kk)], ring.X, ring.Y, ring.U, ring.D, ring.R)
        ring.K[row] = kk
        ring.STOP[row] = hit
        T = ring.T
        T[row, 0], T[row, 1], T[row, 2], T[row, 3], T[row, 4] = wake, comp, io, ovr, mode
        ring.head += 1
        if ring.head - ring.flushed >= flush_rows:
            ring.flush()

    def fill_state() -> None:
        if be.state is not None:
            xs[: be.state.size] = be.state
        else:
            xs[:] = np.nan
            xs[0], xs[2] = y[0] - offset[0], y[1] - offset[1]

    try:
        be.open(run, clock)
        ring.start()
        if cfg.watchdog and not simulated:
            wd_proc, hb = start_watchdog(be.watchdog_action(), ts, wd_limit_s / ts,
                                         cfg.priority + 1 if cfg.scheduling != "off" else 0)  # fmt: skip
        if threading.current_thread() is threading.main_thread():
            for s in _SIGNAL_NAMES:
                old_handlers[s] = signal.signal(s, on_signal)
        else:
            notes.append("not in the main thread: SIGINT/SIGTERM not handled by the loop")
        grants = system.acquire("off" if simulated else cfg.scheduling, cfg.priority, cfg.cpu)
        notes += grants.notes
        ring.start_writer(max(1, cfg.priority - 20) if grants.fifo else 0)
        refs.row(0)
        if on_start is not None:
            on_start(be)
        be.arm()
        now = clock.now
        t0 = now() + 2 * ts_ns  # the first deadline: time to settle after the set-up
        if hb is not None:
            hb.beat(t0, -1)  # period 0 is due by t0 + timeout
            hb.a[0] = ARMED
        shift = 0
        consecutive = 0
        policy = cfg.overrun
        blocks0 = sys.getallocatedblocks()
        while k < n:
            deadline = t0 + k * ts_ns + shift
            j = refs.row(k)  # a new chunk of references is made here, before the sleep
            r = refs.R[j]
            clock.sleep_until(deadline)
            wake = now()
            if signals:
                raise _Stop("signal", f"{_SIGNAL_NAMES.get(signals[0], str(signals[0]))} received")
            t = k * ts
            try:
                be.read(k, y)
            except BackendError as exc:
                raise _Stop("backend", f"backend read failed at t = {t:.4f} s: {exc}", ramp=False) from None
            t_read = now()
            fill_state()
            why = env.check_y(y)
            if why:
                raise _Stop("envelope", f"t = {t:.4f} s: {why}")
            cmd[0] = cmd[1] = 0.0
            cmd[2] = r[2, 0]
            try:
                law_step(P, S, t, y, r, fb, cmd, diag)
            except Exception as exc:
                raise _Stop("controller", f"controller raised {type(exc).__name__} at t = {t:.4f} s: {exc}") from exc
            if km.check_law_py(cmd, S, k, info) != 0:
                what = "output cmd" if int(info[0]) == 3 else "state S"
                raise _Stop("nonfinite", f"controller {what}[{int(info[2])}] = {info[3]:.6g} at t = {t:.4f} s "
                            "(non-finite or beyond 1e9)")  # fmt: skip
            km.actuate_py(run.ap, ast, cmd, u, fb)
            why = env.check_u(u)
            if why:
                raise _Stop("envelope", f"t = {t:.4f} s: {why}")
            t_comp = now()
            if hb is not None and hb.a[0] == TRIPPED:
                gap_ms = int(hb.a[TRIP_GAP]) / 1e6  # the stall the watchdog saw when it tripped
                raise _Stop("watchdog", f"the watchdog drove the outputs safe before t = {t:.4f} s: this machine "
                            f"did not hold the period: no period completed for {gap_ms:.2f} ms "
                            f"({gap_ms / (ts * 1e3):.1f} periods of {ts * 1e3:g} ms), beyond the limit of "
                            f"{wd_limit_s * 1e3:g} ms ({wd_key}); on a virtual machine the host can stall the vCPU "
                            "that long: raise the limit or lower the rate (docs/realtime.md)", ramp=False)  # fmt: skip
            try:
                be.write(k, u)
            except BackendError as exc:
                raise _Stop("backend", f"backend write failed at t = {t:.4f} s: {exc}", ramp=False) from None
            end = now()
            if hb is not None:
                hb.beat(end, k)
            hit = be.hit
            if be.state is not None:
                km.metrics_py(M, k, t, xs, r, u, diag, hit)
            else:
                km.metrics_y_py(M, k, t, y, r, u, diag, hit)
            ran = k + 1
            late = end - (deadline + ts_ns)
            ovr = 1 if late > 0 else 0
            put_row(k, MODE_LAW, wake - deadline, t_comp - t_read, (t_read - wake) + (end - t_comp), ovr, hit)
            k += 1
            if ovr:
                consecutive += 1
                if policy == "skip":
                    nxt = (now() - t0 - shift) // ts_ns + 1
                    while k < min(nxt, n):  # the missed periods: logged as skipped, inputs held
                        y[:] = np.nan
                        xs[:] = np.nan
                        diag[:] = np.nan
                        put_row(k, MODE_SKIPPED, 0, 0, 0, 0, 0)
                        k += 1
                else:
                    shift += late
                    if policy == "stop" and consecutive >= cfg.max_overruns:
                        raise _Stop("overrun", f"{consecutive} consecutive overruns at t = {t:.4f} s "
                                    f"(realtime.max_overruns = {cfg.max_overruns})")  # fmt: skip
            else:
                consecutive = 0
        blocks[0] = sys.getallocatedblocks() - blocks0
    except _Stop as exc:
        stop_kind, stop_reason = exc.kind, exc.reason
        _safe_stop(exc.ramp, be, clock, run, cfg, u, y, xs, diag, put_row, fill_state, hb, k, ts_ns, signals, notes)
    except BaseException as exc:  # an error of the loop itself (or of the set-up): safe at once, then re-raise
        stop_kind, stop_reason = "backend", f"{type(exc).__name__}: {exc}"
        _final_safe(be, hb, notes)
        _finish_files(ring, stream, grants, old_handlers, wd_proc, hb, tmpdir)
        raise
    else:
        _safe_stop(True, be, clock, run, cfg, u, y, xs, diag, put_row, fill_state, hb, k, ts_ns, signals, notes)
    finally:
        if grants is not None:
            grants.release()
            grants_summary = grants.summary()
        else:
            grants_summary = {}
    wd_info = _stop_watchdog(wd_proc, hb)
    for s, h in old_handlers.items():
        signal.signal(s, h)
    ring.close()
    stream.close()
    try:
        cols, _, _ = read_stream(partial)
    except ValueError:
        cols = {}
    result = _result(run, cols, ring, M, stop_kind, stop_reason, ran)
    result.realtime.update(
        backend=be.describe(), overrun_policy=cfg.overrun, scheduling=grants_summary, notes=notes,
        watchdog=wd_info, counters=be.counters(), clock="simulated" if simulated else "monotonic",
        started_at=t_start, log_rows_dropped=ring.dropped, writer_errors=ring.errors, periods_run=ran,
        allocated_blocks_growth=blocks[0],
    )  # fmt: skip
    if final is not None:
        result.path = write_log(result, final, fmt)
        stream.discard()
    if tmpdir is not None:
        tmpdir.cleanup()
    return result


def _safe_stop(ramp: bool, be: Backend, clock: Any, run: Any, cfg: Any, u: np.ndarray, y: np.ndarray,
               xs: np.ndarray, diag: np.ndarray, put_row: Any, fill_state: Any, hb: Any, k: int, ts_ns: int,
               signals: list[int], notes: list[str]) -> None:  # fmt: skip
    """Ramp the main rotor down (when ``ramp`` and the backend works), then outputs to 0 V, whatever fails."""
    steps = int(round(cfg.safe_ramp_s / run.scenario.Ts)) if ramp else 0
    n_sig = len(signals)
    try:
        u1 = float(u[0]) if math.isfinite(float(u[0])) else 0.0
        u[1] = u[2] = 0.0
        diag[:] = np.nan
        t0 = clock.now()
        for i in range(1, steps + 1):
            if hb is not None and hb.a[0] == TRIPPED:
                notes.append("safe stop: the watchdog tripped during the ramp")
                break
            if len(signals) > n_sig:
                notes.append("safe stop: a second signal cut the ramp short")
                break
            due = t0 + (i - 1) * ts_ns  # the first step at once: the deadline that saw the stop has passed
            clock.sleep_until(due)
            wake = clock.now()
            try:
                be.read(k, y)
                fill_state()
            except BackendError:
                y[:] = np.nan
            u[0] = ramp_value(u1, i, steps)
            be.write(k, u)
            if hb is not None:
                hb.beat(clock.now(), k)
            put_row(k, MODE_SAFE, wake - due, 0, clock.now() - wake, 0, be.hit)
            k += 1
    except Exception as exc:
        notes.append(f"safe stop: the ramp failed ({type(exc).__name__}: {exc}); outputs cut")
    u[:] = 0.0
    _final_safe(be, hb, notes)


def _final_safe(be: Backend, hb: Any, notes: list[str]) -> None:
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


def _stop_watchdog(proc: Any, hb: Any) -> dict[str, Any]:
    if proc is None or hb is None:
        return {"running": False}
    info = {"running": True, "tripped": hb.a[0] == TRIPPED or hb.a[TRIP_T] != 0, "trip_time_ns": int(hb.a[TRIP_T]),
            "safe_writes": int(hb.a[7])}  # fmt: skip
    hb.a[0] = DONE
    try:
        proc.wait(timeout=5.0)
    except Exception:
        proc.kill()
    info["exit_code"] = proc.returncode
    hb.close(unlink=True)
    return info


def _finish_files(ring: LogRing, stream: LogStream, grants: Any, old: dict[int, Any], proc: Any, hb: Any,
                  tmpdir: Any) -> None:  # fmt: skip
    if grants is not None:
        grants.release()
    for s, h in old.items():
        signal.signal(s, h)
    _stop_watchdog(proc, hb)
    try:
        ring.close(5.0)
    finally:
        stream.close()


def _result(run: Any, cols: dict[str, np.ndarray], ring: LogRing, M: Any, kind: str, reason: str,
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
