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

import math
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..io.stream import LogStream, read_stream
from ..laws._spec import ND
from ..scenario import Scenario
from ..sim.simulator import Controller, prepare
from . import system
from .backends import Backend, BackendError, open_spec
from .ending import build_result, final_safe, finish_files, stop_watchdog
from .logger import MODE_LAW, MODE_SAFE, MODE_SKIPPED, LogRing, RtResult
from .prelude import LogFiles, References, angle_offset, open_log_files, run_scenario, warm
from .safety import Envelope, ramp_value
from .timing import WallClock
from .watchdog import ARMED, TRIP_GAP, TRIPPED, start_watchdog

__all__ = ["run_realtime", "RtResult", "STOP_KINDS"]

#: why a run ended (``realtime.stop_kind`` in the log)
STOP_KINDS = ("completed", "signal", "controller", "nonfinite", "envelope", "backend", "overrun", "watchdog", "estop")
_SIGNAL_NAMES: dict[int, str] = {int(signal.SIGINT): "SIGINT", int(signal.SIGTERM): "SIGTERM"}


class _Stop(Exception):
    def __init__(self, kind: str, reason: str, ramp: bool = True):
        super().__init__(reason)
        self.kind, self.reason, self.ramp = kind, reason, ramp


def run_realtime(scenario: str | Path | Scenario, backend: str | Backend = "twin",
                 controller: str | Controller | None = None, duration: float | None = None,
                 out: str | Path | None = None, *, clock: Any = None, seed: int | None = None,
                 step: Any = None, fmt: str = "parquet", force: bool = False,
                 on_start: Any = None) -> RtResult:  # fmt: skip
    """Run ``controller`` on ``scenario`` in real time against ``backend`` and log it.

    Parameters
    ----------
    scenario : name, TOML path or :class:`~ricsmc.scenario.Scenario`; its ``[realtime]`` table configures the loop.
    backend : a spec (``"twin"``, ``"udp://HOST:PORT"``, ``"mf624[:/dev/uioN]"``, or that of a backend added by
        :func:`~ricsmc.rt.backends.register_backend`) or an object satisfying :class:`~ricsmc.rt.backends.Backend`.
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
    sc = run_scenario(scenario, duration)
    clock = clock if clock is not None else WallClock(sc.realtime.spin_s)
    run = prepare(sc, controller, seed)
    ctrl = run.ctrl
    compiled = step is None and ctrl.law.compiled
    law_step = step if step is not None else (run.kmod.law_step_py if compiled else ctrl.law.step)
    be = open_spec(backend, sc.realtime)
    files = open_log_files(out, sc.name, ctrl.name, fmt, force)
    warm(run, law_step, compiled or step is None)
    lp = _Loop(run, be, clock, law_step, files.partial)
    try:
        lp.start(on_start)
        lp.periods()
    except _Stop as exc:
        lp.stop_kind, lp.stop_reason = exc.kind, exc.reason
        lp.safe_stop(exc.ramp)
    except BaseException as exc:  # an error of the loop itself (or of the set-up): safe at once, then re-raise
        lp.stop_kind, lp.stop_reason = "backend", f"{type(exc).__name__}: {exc}"
        final_safe(be, lp.hb, lp.notes)
        lp.finish_files(files.tmpdir)
        raise
    else:
        lp.safe_stop(True)
    finally:
        grants_summary = lp.release_grants()
    return lp.finish(grants_summary, files, fmt)


class _Loop:
    """One run's state: the prepared run and backend, the preallocated buffers (nothing below allocates arrays
    per period), the log ring, and what the end of the run needs (watchdog, grants, handlers, notes, the stop)."""

    def __init__(self, run: Any, be: Backend, clock: Any, law_step: Any, partial: Path):
        sc = run.scenario
        cfg = self.cfg = sc.realtime
        self.sc, self.run, self.be, self.clock, self.law_step = sc, run, be, clock, law_step
        self.simulated = bool(getattr(clock, "simulated", False))
        self.n, self.ts = run.n, sc.Ts
        self.wd_limit_s, self.wd_key = be.watchdog_limit(cfg, self.ts)
        self.ts_ns = int(round(self.ts * 1e9))
        self.every = every = run.log_every
        ramp_steps = int(round(cfg.safe_ramp_s / self.ts))
        rows_total = (self.n + every - 1) // every + ramp_steps + 1
        self.flush_rows = max(1, int(round(cfg.flush_s / self.ts)) // every)
        cap = max(2 * self.flush_rows, min(rows_total + 1, int(round(cfg.buffer_s / self.ts)) // every + 1))
        self.offset = angle_offset(run)
        ctrl = run.ctrl
        self.P, self.S = ctrl.design.params, ctrl.init()
        self.ast, self.fb = run.ast0.copy(), run.fb0.copy()
        self.y, self.cmd, self.u = np.zeros(2), np.zeros(3), np.zeros(3)
        self.u[:] = run.u0
        self.diag, self.info = np.zeros((2, ND)), np.zeros(4)
        self.xs = np.full(sc.profile.nx, np.nan)
        self.M = run.plan.arrays()
        self.km = run.kmod
        self.refs = References(run)
        self.env = Envelope(cfg.envelope, sc)
        self.partial = partial
        self.stream = LogStream(partial)
        self.ring = LogRing(run, cap, self.stream, be.applies_disturbances, self.offset)
        self.notes: list[str] = []
        self.stop_kind, self.stop_reason = "completed", ""
        self.signals: list[int] = []
        self.wd_proc: Any = None
        self.hb: Any = None
        self.grants: Any = None
        self.old_handlers: dict[int, Any] = {}
        self.t_start = time.time()
        self.t0 = 0
        self.k = 0
        self.ran = 0
        self.blocks = 0  # net growth of the interpreter's allocated blocks over the periods (a completed run)
        self.put_row = _row_writer(self)
        self.fill_state = _state_filler(self)

    def on_signal(self, signum: int, _frame: Any) -> None:
        self.signals.append(signum)

    def start(self, on_start: Any) -> None:
        """Open the backend, start the writer and the watchdog, take the signals and the grants, arm."""
        be, cfg, ts = self.be, self.cfg, self.ts
        be.open(self.run, self.clock)
        self.ring.start()
        if cfg.watchdog and not self.simulated:
            self.wd_proc, self.hb = start_watchdog(be.watchdog_action(), ts, self.wd_limit_s / ts,
                                                   cfg.priority + 1 if cfg.scheduling != "off" else 0)  # fmt: skip
        if threading.current_thread() is threading.main_thread():
            for s in _SIGNAL_NAMES:
                self.old_handlers[s] = signal.signal(s, self.on_signal)
        else:
            self.notes.append("not in the main thread: SIGINT/SIGTERM not handled by the loop")
        grants = self.grants = system.acquire("off" if self.simulated else cfg.scheduling, cfg.priority, cfg.cpu)
        self.notes += grants.notes
        self.ring.start_writer(max(1, cfg.priority - 20) if grants.fifo else 0)
        self.refs.row(0)
        if on_start is not None:
            on_start(be)
        be.arm()
        self.t0 = self.clock.now() + 2 * self.ts_ns  # the first deadline: time to settle after the set-up
        if self.hb is not None:
            self.hb.beat(self.t0, -1)  # period 0 is due by t0 + timeout
            self.hb.a[0] = ARMED

    def periods(self) -> None:
        """Periods 0 .. n-1 on the absolute schedule (the module's docstring); a fault raises :class:`_Stop`."""
        be, clock, km, env, hb, refs, run, law_step = (self.be, self.clock, self.km, self.env, self.hb, self.refs,
                                                       self.run, self.law_step)  # fmt: skip
        P, S, fb, ast, y, cmd, u = self.P, self.S, self.fb, self.ast, self.y, self.cmd, self.u
        diag, info, xs, M, put_row, fill_state = self.diag, self.info, self.xs, self.M, self.put_row, self.fill_state
        signals, n, ts, ts_ns, t0 = self.signals, self.n, self.ts, self.ts_ns, self.t0
        max_overruns = self.cfg.max_overruns
        now = clock.now
        k = ran = shift = consecutive = 0
        policy = self.cfg.overrun
        blocks0 = sys.getallocatedblocks()
        try:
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
                    raise _Stop("controller", f"controller raised {type(exc).__name__} at t = {t:.4f} s: "
                                f"{exc}") from exc  # fmt: skip
                if km.check_law_py(cmd, S, k, info) != 0:
                    raise _nonfinite(info, t)
                km.actuate_py(run.ap, ast, cmd, u, fb)
                why = env.check_u(u)
                if why:
                    raise _Stop("envelope", f"t = {t:.4f} s: {why}")
                t_comp = now()
                if hb is not None and hb.a[0] == TRIPPED:
                    raise self.tripped(t)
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
                        k = self.skip(k, min((now() - t0 - shift) // ts_ns + 1, n))
                    else:
                        shift += late
                        if policy == "stop" and consecutive >= max_overruns:
                            raise _Stop("overrun", f"{consecutive} consecutive overruns at t = {t:.4f} s "
                                        f"(realtime.max_overruns = {max_overruns})")  # fmt: skip
                else:
                    consecutive = 0
            self.blocks = sys.getallocatedblocks() - blocks0
        finally:
            self.k, self.ran = k, ran

    def skip(self, k: int, upto: int) -> int:
        """The missed periods ``k .. upto - 1`` (overrun policy skip): logged as skipped, inputs held."""
        while k < upto:
            self.y[:] = np.nan
            self.xs[:] = np.nan
            self.diag[:] = np.nan
            self.put_row(k, MODE_SKIPPED, 0, 0, 0, 0, 0)
            k += 1
        return k

    def tripped(self, t: float) -> _Stop:
        """The stop of a watchdog that drove the outputs safe before the period at ``t`` wrote them."""
        ts = self.ts
        gap_ms = int(self.hb.a[TRIP_GAP]) / 1e6  # the stall the watchdog saw when it tripped
        return _Stop("watchdog", f"the watchdog drove the outputs safe before t = {t:.4f} s: this machine "
                     f"did not hold the period: no period completed for {gap_ms:.2f} ms "
                     f"({gap_ms / (ts * 1e3):.1f} periods of {ts * 1e3:g} ms), beyond the limit of "
                     f"{self.wd_limit_s * 1e3:g} ms ({self.wd_key}); on a virtual machine the host can stall the "
                     "vCPU that long: raise the limit or lower the rate (docs/realtime.md)", ramp=False)  # fmt: skip

    def safe_stop(self, ramp: bool) -> None:
        """Ramp the main rotor down (when ``ramp`` and the backend works), then outputs to 0 V, whatever fails."""
        be, clock, hb, notes, signals = self.be, self.clock, self.hb, self.notes, self.signals
        u, y, diag, k = self.u, self.y, self.diag, self.k
        steps = int(round(self.cfg.safe_ramp_s / self.ts)) if ramp else 0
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
                due = t0 + (i - 1) * self.ts_ns  # the first step at once: the deadline that saw the stop has passed
                clock.sleep_until(due)
                wake = clock.now()
                try:
                    be.read(k, y)
                    self.fill_state()
                except BackendError:
                    y[:] = np.nan
                u[0] = ramp_value(u1, i, steps)
                be.write(k, u)
                if hb is not None:
                    hb.beat(clock.now(), k)
                self.put_row(k, MODE_SAFE, wake - due, 0, clock.now() - wake, 0, be.hit)
                k += 1
        except Exception as exc:
            notes.append(f"safe stop: the ramp failed ({type(exc).__name__}: {exc}); outputs cut")
        u[:] = 0.0
        final_safe(be, hb, notes)

    def release_grants(self) -> dict[str, Any]:
        if self.grants is None:
            return {}
        self.grants.release()
        return self.grants.summary()

    def finish_files(self, tmpdir: Any) -> None:
        """After an error of the loop itself: grants, handlers and watchdog released, the stream closed."""
        finish_files(self.ring, self.stream, self.grants, self.old_handlers, self.wd_proc, self.hb, tmpdir)

    def finish(self, grants_summary: dict[str, Any], files: LogFiles, fmt: str) -> RtResult:
        """Stop the watchdog and the writer, read the stream back, write the log: the run's :class:`RtResult`."""
        from ..io.logs import write_log

        wd_info = stop_watchdog(self.wd_proc, self.hb)
        for s, h in self.old_handlers.items():
            signal.signal(s, h)
        ring, stream, be, cfg = self.ring, self.stream, self.be, self.cfg
        ring.close()
        stream.close()
        try:
            cols, _, _ = read_stream(self.partial)
        except ValueError:
            cols = {}
        result = build_result(self.run, cols, ring, self.M, self.stop_kind, self.stop_reason, self.ran)
        result.realtime.update(
            backend=be.describe(), overrun_policy=cfg.overrun, scheduling=grants_summary, notes=self.notes,
            watchdog=wd_info, counters=be.counters(), clock="simulated" if self.simulated else "monotonic",
            started_at=self.t_start, log_rows_dropped=ring.dropped, writer_errors=ring.errors, periods_run=self.ran,
            allocated_blocks_growth=self.blocks,
        )  # fmt: skip
        if files.final is not None:
            result.path = write_log(result, files.final, fmt)
            stream.discard()
        if files.tmpdir is not None:
            files.tmpdir.cleanup()
        return result


def _row_writer(lp: _Loop) -> Any:
    """``put_row(k, mode, wake, comp, io, ovr, hit)``: period ``k``'s row into the log ring (closed over the
    loop's buffers: no attribute look-up per period)."""
    ring, km, refs, every, flush_rows, simulated = lp.ring, lp.km, lp.refs, lp.every, lp.flush_rows, lp.simulated
    xs, y, u, diag = lp.xs, lp.y, lp.u, lp.diag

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

    return put_row


def _state_filler(lp: _Loop) -> Any:
    """``fill_state()``: the logged state, the backend's (twins) or built from the measured angles."""
    be, xs, y, offset = lp.be, lp.xs, lp.y, lp.offset

    def fill_state() -> None:
        if be.state is not None:
            xs[: be.state.size] = be.state
        else:
            xs[:] = np.nan
            xs[0], xs[2] = y[0] - offset[0], y[1] - offset[1]

    return fill_state


def _nonfinite(info: np.ndarray, t: float) -> _Stop:
    what = "output cmd" if int(info[0]) == 3 else "state S"
    return _Stop("nonfinite", f"controller {what}[{int(info[2])}] = {info[3]:.6g} at t = {t:.4f} s "
                 "(non-finite or beyond 1e9)")  # fmt: skip
