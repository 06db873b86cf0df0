"""``simulate(scenario, controller=...)``: build everything a scenario names and run the closed loop.

Data flows one way: the scenario builds a plant profile's true parameters, a law designed on the nominal
model, the actuator stage, references and disturbances; :func:`prepare` packs them into a :class:`Run`;
:func:`execute` drives the compiled loop (or, for a Python law, a per-period loop over the same compiled
pieces) chunk by chunk and returns a :class:`~ricsmc.sim.result.SimResult`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._config import ConfigError
from .._jit import PLANT_ONLY_LAW, kernel_module
from ..actuator import ActuatorDesign, actuator_params, actuator_state
from ..disturbances import Disturbances, NoiseStream
from ..laws import Design, DesignModel, Law, get_law
from ..laws._spec import ND
from ..metrics import MetricPlan
from ..scenario import Scenario, perturb
from ..status import judge
from ..synthesis.reference import ReferenceStream
from .resources import check_memory
from .result import SimResult, SimulationError

__all__ = ["simulate", "prepare", "execute", "Run", "Controller", "make_controller", "trim", "STATUS_TEXT"]

#: kernel status codes (ricsmc.sim._kernels) -> what stopped the run
STATUS_TEXT = {
    1: "non-finite plant state",
    2: "plant state beyond its divergence bound",
    3: "non-finite controller output",
    4: "non-finite controller state",
    5: "controller state beyond 1e9",
}


@dataclass(frozen=True)
class Controller:
    """A designed law: ``name`` (the scenario's controller name), its law, config, design and sample time.

    :meth:`step` is the pure, copying form of the law's step for Python callers (replay, tests).
    """

    name: str
    law: Law
    config: Any
    design: Design
    Ts: float

    @property
    def kind(self) -> str:
        return self.law.kind

    @property
    def params(self) -> Any:
        return self.design.params

    @property
    def state0(self) -> np.ndarray:
        return self.design.state0

    def init(self) -> np.ndarray:
        """A fresh copy of the initial state."""
        return np.array(self.design.state0, dtype=np.float64, copy=True)

    def step(self, state: np.ndarray, t: float, y: np.ndarray, r: np.ndarray,
             fb: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
        """Return (cmd (3,), new state, diag (2, ND)); ``state`` is not modified."""
        s = np.array(state, dtype=np.float64, copy=True)
        cmd = np.zeros(3)
        r = np.asarray(r, dtype=np.float64)
        cmd[2] = r[2, 0]
        diag = np.zeros((2, ND))
        f = np.zeros((2, 3)) if fb is None else np.asarray(fb, dtype=np.float64)
        self.law.step(self.design.params, s, float(t), np.asarray(y, dtype=np.float64), r, f, cmd, diag)
        return cmd, s, diag


def trim(p: Any, psi: float, u3: float = 0.0) -> tuple[float, float]:
    """Steady inputs (u1, u2) [MU] holding user-frame elevation ``psi`` [rad] at rest (ballast at ``u3``)."""
    from ..plants import get_profile

    _, u0 = get_profile(p.profile).trim(p, psi, 0.0, u3)
    return float(u0[0]), float(u0[1])


def _start(sc: Scenario, plant: Any) -> tuple[np.ndarray, np.ndarray]:
    """Initial state and applied inputs of ``plant`` (trimmed or at rest)."""
    prof = sc.profile
    psi0, phi0 = math.radians(sc.initial.psi_deg), math.radians(sc.initial.phi_deg)
    u3 = sc.ballast.initial if prof.has_ballast else 0.0
    if sc.initial.trim:
        return prof.trim(plant, psi0, phi0, u3)
    return prof.rest(plant, psi0, phi0, u3), np.array([0.0, 0.0, u3])


def make_controller(sc: Scenario, name: str, u0: np.ndarray | None = None) -> Controller:
    """The controller ``name`` of scenario ``sc``, designed on its nominal plant for the scenario's start.

    ``u0`` are the inputs applied at the start (default: those of the true plant's start).
    """
    cfg = sc.controller_config(name)
    law = get_law(cfg.kind, f"controllers.{name}.kind")
    if u0 is None:
        true_p, _ = perturb(sc.plant, sc.uncertainty, sc.seed)
        _, u0 = _start(sc, true_p)
    prof = sc.profile
    model = DesignModel(
        profile=prof,
        params=sc.plant,
        nominal=prof.nominal(sc.plant),
        y0=(math.radians(sc.initial.psi_deg), math.radians(sc.initial.phi_deg)),
        u0=(float(u0[0]), float(u0[1]), float(u0[2])),
    )
    path = "openloop" if name == "open-loop" else f"controllers.{name}"
    design = law.design(cfg, model, sc.Ts, path)
    return Controller(name, law, cfg, design, sc.Ts)


#: bytes of seed-free inputs (references, stage torques) a process keeps for the runs of one scenario; 0 turns
#: the sharing off (benchmarks/bench_inputs.py measures both)
INPUT_CACHE_BYTES = 256 << 20
_INPUTS: dict[tuple[Any, ...], dict[tuple[str, int, int], np.ndarray]] = {}


def input_key(sc: Scenario, limits: tuple[Any, ...]) -> tuple[Any, ...] | None:
    """What a run's references and stage torques depend on (None when a reference reads a CSV file, whose
    contents may change between runs)."""
    if any(getattr(a, "csv_path", "") for a in (sc.reference.psi, sc.reference.phi)):
        return None
    ballast = sc.ballast if sc.profile.has_ballast else None
    return (sc.profile.name, sc.reference, sc.Ts, sc.substeps, sc.n_periods, sc.initial, limits, ballast, sc.wind,
            sc.torque_steps)  # fmt: skip


@dataclass
class Run:
    """Everything a closed loop needs, built from a scenario (shared by :func:`simulate`, benchmarks, the
    ensemble runner and the real-time twin)."""

    scenario: Scenario
    ctrl: Controller
    true_p: Any
    delta: dict[str, float]
    kp: tuple[float, ...]
    xmax: np.ndarray
    x0: np.ndarray
    u0: np.ndarray
    ap: np.ndarray
    ast0: np.ndarray
    fb0: np.ndarray
    n: int
    res: float
    seed: int
    log_every: int
    kmod: Any
    disturbances: Disturbances
    refs: tuple[ReferenceStream, ReferenceStream] = field(repr=False)
    noise: NoiseStream = field(repr=False)
    plan: MetricPlan = field(repr=False)
    #: what the seed-free inputs (references, stage torques) depend on; None: not shared between runs
    input_key: tuple[Any, ...] | None = field(default=None, repr=False)
    _ref_next: int = field(default=0, repr=False)  # the period the reference streams have reached

    def references(self, k0: int, m: int) -> np.ndarray:
        """Reference rows (m, 3, 3) of periods k0 .. k0+m-1: psi and phi (q, dq, ddq), the u3 command in
        ``[:, 2, 0]``; the simulator and the real-time loop both take their references from here.

        They do not depend on the seed, so the runs of an ensemble in one process share them
        (:data:`INPUT_CACHE_BYTES`); the streams carry their prefilter state and are caught up when a run
        computes a chunk after reading cached ones."""
        return self._shared("R", k0, m, self._stream_references)

    def stage_torques(self, k0: int, m: int) -> np.ndarray:
        """External torques (3 m n_sub, 2) at the RK4 stage times of periods k0 .. k0+m-1 (seed-free, shared
        like the references)."""
        sc = self.scenario
        return self._shared("DT", k0, m, lambda a, b: self.disturbances.stage_table(a, b, sc.Ts, sc.substeps,
                                                                                     self.kmod))  # fmt: skip

    def _shared(self, what: str, k0: int, m: int, make: Callable[[int, int], np.ndarray]) -> np.ndarray:
        if self.input_key is None or INPUT_CACHE_BYTES <= 0:
            return make(k0, m)
        store = _INPUTS.setdefault(self.input_key, {})
        if len(_INPUTS) > 1:  # one scenario's inputs at a time: an ensemble's runs come one scenario after another
            for key in [k for k in _INPUTS if k != self.input_key]:
                del _INPUTS[key]
        hit = store.get((what, k0, m))
        if hit is not None:
            return hit
        out = make(k0, m)
        if sum(a.nbytes for a in store.values()) + out.nbytes <= INPUT_CACHE_BYTES:
            store[(what, k0, m)] = out
        return out

    def _stream_references(self, k0: int, m: int) -> np.ndarray:
        if self._ref_next < k0:  # chunks before k0 came from the cache: advance the streams' state to k0
            self._stream_references(self._ref_next, k0 - self._ref_next)
        if self._ref_next != k0:
            raise RuntimeError(f"references requested at period {k0}, the streams are at {self._ref_next}")
        self._ref_next = k0 + m
        sc = self.scenario
        t = np.arange(k0, k0 + m) * sc.Ts
        R = np.zeros((m, 3, 3))
        R[:, 0, :] = self.refs[0].chunk(t)
        R[:, 1, :] = self.refs[1].chunk(t)
        if sc.profile.has_ballast:
            R[:, 2, 0] = sc.ballast.command(t)
        return R

    def inputs(self, k0: int, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """References (m, 3, 3), stage torques (3 m n_sub, 2) and noise (m, 2) of periods k0 .. k0+m-1."""
        return self.references(k0, m), self.stage_torques(k0, m), self.noise.chunk(m)


def prepare(sc: Scenario, controller: str | Controller | None = None, seed: int | None = None,
            log_every: int | None = None) -> Run:  # fmt: skip
    """Build the true plant, the start, the designed law, the actuator stage and the input streams."""
    seed = sc.seed if seed is None else int(seed)
    prof = sc.profile
    true_p, delta = perturb(sc.plant, sc.uncertainty, seed)
    x0, u0 = _start(sc, true_p)
    if isinstance(controller, Controller):
        ctrl = controller
    else:
        ctrl = make_controller(sc, controller or sc.controller, u0)
    if abs(ctrl.Ts - sc.Ts) > 1e-15:
        raise ConfigError(f"controller Ts = {ctrl.Ts:g} s differs from scenario Ts = {sc.Ts:g} s")
    every = int(sc.log_every if log_every is None else log_every)
    if every < 1:
        raise ConfigError(f"log_every must be >= 1, got {every}")
    check_memory(sc, every)
    nominal = prof.nominal(sc.plant)
    act: ActuatorDesign = ctrl.design.actuator
    ap = actuator_params(act, nominal, sc.Ts)
    ast0, fb0 = actuator_state(ap, nominal, u0)
    (plo, phi), (alo, ahi) = prof.output_limits_deg(sc.plant)
    law_module = ctrl.law.module if ctrl.law.compiled else PLANT_ONLY_LAW
    kmod = kernel_module(prof.kernel_module, law_module)
    refs = (
        ReferenceStream(sc.reference.psi, sc.Ts, math.radians(sc.initial.psi_deg), plo, phi, "reference.psi",
                        kmod.prefilter_run),
        ReferenceStream(sc.reference.phi, sc.Ts, math.radians(sc.initial.phi_deg), alo, ahi, "reference.phi",
                        kmod.prefilter_run),
    )  # fmt: skip
    return Run(
        scenario=sc,
        ctrl=ctrl,
        true_p=true_p,
        delta=delta,
        kp=prof.pack(true_p),
        xmax=prof.state_bounds(true_p),
        x0=x0,
        u0=u0,
        ap=ap,
        ast0=ast0,
        fb0=fb0,
        n=sc.n_periods,
        res=sc.sensor.resolution,
        seed=seed,
        log_every=every,
        kmod=kmod,
        disturbances=Disturbances((sc.wind, sc.torque_steps)),
        refs=refs,
        noise=NoiseStream(sc.sensor, seed),
        plan=MetricPlan(sc, sc.n_periods, prof.input_limits(true_p)[:2], ctrl.design.info.get("sigma_band")),
        input_key=input_key(sc, (plo, phi, alo, ahi)),
    )


def _python_chunk(lp: _Loop, m: int, inputs: tuple[np.ndarray, np.ndarray, np.ndarray], r0: int) -> int:
    """The period of :func:`ricsmc.sim._kernels.run_chunk`, with the law's step called from Python: ``m``
    periods from ``lp.done`` with ``inputs`` = (R, DT, NOISE), logged from row ``r0``; the periods completed."""
    run, k0, x, S, ast, fb, M, info = lp.run, lp.done, lp.x, lp.S, lp.ast, lp.fb, lp.M, lp.info
    R, DT, NOISE = inputs
    _LR, LY, LX, LU, LD, LSTOP = (b[r0:] for b in lp.bufs)
    km, sc, law = run.kmod, run.scenario, run.ctrl.law
    P = run.ctrl.design.params
    y, cmd, u = np.zeros(2), np.zeros(3), np.zeros(3)
    diag = np.zeros((2, ND))
    every = run.log_every
    info[0] = 0
    for j in range(m):
        k = k0 + j
        t = k * sc.Ts
        km.sense_py(x, NOISE[j], run.res, y)
        cmd[0] = cmd[1] = 0.0
        cmd[2] = R[j, 2, 0]
        law.step(P, S, t, y, R[j], fb, cmd, diag)
        if km.check_law_py(cmd, S, k, info) != 0:
            return j
        row = j // every
        logged = j % every == 0
        if logged:
            LX[row] = x
            LY[row] = y
            LD[row] = diag
            LSTOP[row] = 0
        x_start = x.copy()
        dt = DT[3 * sc.substeps * j : 3 * sc.substeps * (j + 1)]
        hit = km.actuate_advance_py(x, run.kp, run.xmax, run.ap, ast, cmd, u, fb, dt, t, sc.Ts, sc.substeps, k, info)
        if logged:
            LU[row] = u
        km.metrics_py(M, k, t, x_start, R[j], u, diag, max(hit, 0))
        if hit < 0:
            return j + 1
        LSTOP[row] |= hit
    return m


def _describe_failure(run: Run, info: np.ndarray) -> tuple[str, float]:
    """Message naming the quantity that tripped the check and its value, and the time of the state kept."""
    code, k, idx, val = int(info[0]), int(info[1]), int(info[2]), float(info[3])
    sc, prof = run.scenario, run.scenario.profile
    ts = sc.Ts
    if code in (1, 2):
        name = prof.state_names[idx]
        bound = f" (bound {run.xmax[idx]:g})" if code == 2 else ""
        what = f"plant state {name} = {val:.6g}{bound}"
        t_state = (k + 1) * ts
    elif code == 3:
        what = f"controller output cmd[{idx}] = {val:.6g}"
        t_state = k * ts
    else:
        shape = np.shape(run.ctrl.design.state0)
        where = np.unravel_index(idx, shape) if len(shape) > 1 else (idx,)
        what = f"controller state S{list(map(int, where))} = {val:.6g}"
        t_state = k * ts
    msg = (
        f"simulation of {sc.name!r} with {run.ctrl.name!r} stopped at t = {t_state:.4f} s: "
        f"{STATUS_TEXT.get(code, 'failure')}: {what} (try a smaller Ts or more substeps, or check the gains)"
    )
    return msg, t_state


def _rows(run: Run, lo: int, hi: int, bufs: tuple[np.ndarray, ...], t: np.ndarray | None = None) -> SimResult:
    """A :class:`SimResult` of log rows [lo, hi) of the buffers (LR, LY, LX, LU, LD, LSTOP) at times ``t``
    (default: the rows' k Ts), status "ok"."""
    sc, prof, ctrl = run.scenario, run.scenario.profile, run.ctrl
    LR, LY, LX, LU, LD, LSTOP = bufs
    if t is None:
        t = np.arange(lo, hi) * (run.log_every * sc.Ts)
    X, U = LX[lo:hi], LU[lo:hi]
    return SimResult(
        t=t, ref=LR[lo:hi], y=LY[lo:hi], x=X, u=U, diag=LD[lo:hi],
        torques=prof.torques(run.true_p, t, X, U, run.disturbances.torque(t)), stops=LSTOP[lo:hi], scenario=sc,
        controller=ctrl.name, seed=run.seed, true_plant=run.true_p, delta=run.delta, log_every=run.log_every,
        law=ctrl.kind, torque_names=prof.torque_names, law_info=ctrl.design.info,
    )  # fmt: skip


def execute(run: Run, chunk_periods: int | None = None, on_chunk: Callable[[int, int], None] | None = None,
            on_rows: Callable[[SimResult], None] | None = None) -> SimResult:  # fmt: skip
    """Run the prepared closed loop chunk by chunk; ``on_chunk(done, total)`` is called after each chunk.

    ``on_rows(part)`` receives a :class:`SimResult` of the rows logged by each completed chunk (and one of
    zero rows before the first), so that a log writer can stream them (:class:`ricsmc.io.stream.LogStream`);
    its arrays are views of the run's buffers, never written again. A KeyboardInterrupt between chunks ends
    the run with status ``interrupted`` (the partial result is returned, not raised). The status of a
    finished run is then judged (:func:`ricsmc.status.judge`).
    """
    lp = _Loop.start(run, chunk_periods)
    wall0 = time.perf_counter()
    try:
        if on_rows is not None:
            on_rows(_rows(run, 0, 0, lp.bufs))
        while lp.done < run.n:
            r0 = lp.advance()
            if lp.info[0] != 0:
                lp.status = "diverged"
                lp.message, lp.t_fail = _describe_failure(run, lp.info)
                break
            if on_rows is not None:
                on_rows(_rows(run, r0, (lp.done + lp.every - 1) // lp.every, lp.bufs))
            if on_chunk is not None:
                on_chunk(lp.done, run.n)
    except KeyboardInterrupt:
        lp.status = "interrupted"
        lp.message = f"interrupted by the user at t = {lp.done * run.scenario.Ts:.4f} s of {run.scenario.duration:g} s"
    return lp.finish(time.perf_counter() - wall0)


@dataclass
class _Loop:
    """The state of one :func:`execute`: the log buffers (LR, LY, LX, LU, LD, LSTOP, one spare row for the state
    that tripped a check), the plant, law and actuator states, the metrics accumulators, and how far it got."""

    run: Run
    chunk: int
    bufs: tuple[np.ndarray, ...]
    x: np.ndarray
    S: np.ndarray
    ast: np.ndarray
    fb: np.ndarray
    info: np.ndarray
    M: Any
    done: int = 0
    status: str = "ok"
    message: str = ""
    t_fail: float = math.nan

    @classmethod
    def start(cls, run: Run, chunk_periods: int | None) -> _Loop:
        sc, every = run.scenario, run.log_every
        if chunk_periods is None:  # ~10 s simulated, at most ~2e6 RK4 steps (well under a second of wall time)
            chunk_periods = max(1, min(int(round(10.0 / sc.Ts)), 2_000_000 // sc.substeps))
        chunk = max(every, (int(chunk_periods) + every - 1) // every * every)
        rows = (run.n + every - 1) // every + 1  # +1: room for the state that tripped a check
        bufs = (np.zeros((rows, 3, 3)), np.zeros((rows, 2)), np.zeros((rows, sc.profile.nx)), np.zeros((rows, 3)),
                np.zeros((rows, 2, ND)), np.zeros(rows, dtype=np.int64))  # fmt: skip
        S = np.array(run.ctrl.design.state0, dtype=np.float64, copy=True)
        return cls(run, chunk, bufs, run.x0.copy(), S, run.ast0.copy(), run.fb0.copy(), np.zeros(4),
                   run.plan.arrays())  # fmt: skip

    @property
    def every(self) -> int:
        """Periods per log row (the run's)."""
        return self.run.log_every

    def advance(self) -> int:
        """Run the next chunk (compiled, or the Python loop of a Python law); the chunk's first log row."""
        run, every, sc, ctrl = self.run, self.every, self.run.scenario, self.run.ctrl
        LR, LY, LX, LU, LD, LSTOP = self.bufs
        m = min(self.chunk, run.n - self.done)
        R, DT, NOISE = run.inputs(self.done, m)
        r0, r1 = self.done // every, (self.done + m + every - 1) // every
        LR[r0:r1] = R[::every]
        if ctrl.law.compiled:
            ran = run.kmod.run_chunk(self.done, m, sc.Ts, sc.substeps, self.x, run.kp, run.xmax, ctrl.design.params,
                                     self.S, run.ap, self.ast, self.fb, R, DT, NOISE, run.res, every, LX[r0:r1],
                                     LY[r0:r1], LU[r0:r1], LD[r0:r1], LSTOP[r0:r1], self.M, self.info)  # fmt: skip
        else:
            ran = _python_chunk(self, m, (R, DT, NOISE), r0)
        self.done += int(ran)
        return r0

    def finish(self, wall: float) -> SimResult:
        """The result of the rows run: events, metrics, the law's final state and the judged status."""
        run, sc, ctrl = self.run, self.run.scenario, self.run.ctrl
        LR, LY, LX, LU, LD, LSTOP = self.bufs
        nrows = (self.done + self.every - 1) // self.every
        t = np.arange(nrows) * (self.every * sc.Ts)
        events: list[tuple[float, str]] = []
        if self.status == "diverged":  # keep the state that tripped the check as a last row
            LX[nrows] = self.x
            LY[nrows] = LU[nrows] = np.nan
            LD[nrows] = np.nan
            LR[nrows] = np.nan
            t = np.append(t, self.t_fail)
            nrows += 1
        result = _rows(run, 0, nrows, self.bufs, t)
        if sc.profile.has_ballast and 0 <= sc.ballast.move_time < sc.duration:
            events.append((sc.ballast.move_time,
                           f"ballast command {sc.ballast.initial:g} -> {sc.ballast.target:g} MU"))  # fmt: skip
        contact = np.flatnonzero(np.diff(np.concatenate([[0], LSTOP[:nrows]])) > 0)
        for k in contact[:50]:
            events.append((float(t[k]), "mechanical stop contact"))
        result.status, result.message, result.events, result.wall_time = self.status, self.message, events, wall
        result.metrics = run.plan.finalize(self.M, sc.name, ctrl.name, self.status)
        result.window_metrics = run.plan.finalize_windows(self.M, sc.name, ctrl.name)
        result.step_metrics = run.plan.finalize_steps(self.M, sc.name, ctrl.name)
        result.law_state = self.S.copy()
        judge(result, ctrl.law, self.S)
        if result.message:
            result.events.append((float(t[-1]) if t.size else 0.0, result.message))
        return result


def simulate(sc: Scenario, controller: str | Controller | None = None, seed: int | None = None,
             raise_on_failure: bool = True, log_every: int | None = None) -> SimResult:  # fmt: skip
    """Simulate scenario ``sc`` in closed loop with ``controller`` (name or object; default sc.controller).

    The true plant is the scenario's nominal plant perturbed by ``sc.uncertainty``; the controller is
    designed on the nominal one. Deterministic for a given seed. On divergence or non-finite values a
    :class:`SimulationError` carrying the partial result is raised (or the result returned with ``status``
    "diverged", when ``raise_on_failure`` is false). ``log_every`` (default ``sc.log_every``) keeps every
    N-th period in the result.
    """
    result = execute(prepare(sc, controller, seed, log_every))
    if result.status == "diverged" and raise_on_failure:
        raise SimulationError(result.message, result)
    return result
