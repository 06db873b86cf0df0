"""``simulate(scenario, controller=...)``: build everything a scenario names and run the closed loop."""

from __future__ import annotations

import csv
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._config import ConfigError
from ..control._layout import ND
from ..control.actuator import inverse_propeller, propeller
from ..control.controllers import Controller, build_controller, open_loop_controller
from ..control.reference import axis_reference
from ..plant.ce150 import NX, PHI, PSI, W1, W1A, W2, W2A, XB, ZR
from ..plant.params import CE150Params, KernelParams, kernel_params
from ..scenario import Scenario, perturb
from .loop import DIVERGED, MAX_MOTOR, MAX_RATE, NONFINITE, closed_loop
from .result import SimResult, SimulationError

__all__ = ["simulate", "prepare", "Prepared", "trim", "build_references", "make_controller"]


def trim(p: CE150Params, psi_table: float, u3: float) -> tuple[float, float]:
    """Steady inputs (u1, u2) [MU] holding ``psi_table`` [rad] at rest with the ballast at ``u3``.

    tau1(u1) = tau_g sin psi - K_b u3 sin psi (psi from the vertical); tau2(u2) = K u1 (tau_r at steady state).
    """
    psi = psi_table + math.pi / 2
    need = (p.tau_g - p.K_b * u3) * math.sin(psi)
    u1 = inverse_propeller(need, p.a1, p.b1, 0.0)
    if not (p.u1_min <= u1 <= p.u1_max):
        raise ConfigError(
            f"initial.psi_deg = {math.degrees(psi_table):g} deg cannot be trimmed: needs u1 = {u1:.3f} MU, "
            f"outside [{p.u1_min:g}, {p.u1_max:g}]"
        )
    u2 = inverse_propeller(p.K * u1, p.a2, p.b2, 1.0)
    return u1, u2


def build_references(sc: Scenario, t: np.ndarray, q0: tuple[float, float]) -> np.ndarray:
    """(N, 3, 3) reference: psi and phi (q, dq, ddq) plus the ballast command u3 in R[:, 2, 0]."""
    p = sc.plant
    R = np.zeros((t.size, 3, 3))
    R[:, 0, :] = axis_reference(sc.reference.psi, t, sc.Ts, q0[0], p.psi_min_deg, p.psi_max_deg, "reference.psi")
    R[:, 1, :] = axis_reference(sc.reference.phi, t, sc.Ts, q0[1], p.phi_min_deg, p.phi_max_deg, "reference.phi")
    b = sc.ballast
    R[:, 2, 0] = b.initial
    if b.move_time >= 0:
        R[t >= b.move_time, 2, 0] = b.target
    return R


def _openloop_table(sc: Scenario) -> np.ndarray:
    ol = sc.openloop
    if ol.csv_path:
        path = Path(ol.csv_path)
        if not path.is_file():
            raise ConfigError(f"openloop.csv_path {ol.csv_path!r} does not exist")
        with path.open(newline="") as fh:
            rows = [[float(r[c]) for c in ("t", "u1", "u2", "u3")] for r in csv.DictReader(fh)]
        return np.asarray(rows, dtype=np.float64)
    n = len(ol.times)
    for key in ("u1", "u2", "u3"):
        if len(getattr(ol, key)) != n:
            raise ConfigError(
                f"openloop.{key} must have {n} elements (one per openloop.times), got {len(getattr(ol, key))}"
            )
    return np.column_stack([ol.times, ol.u1, ol.u2, ol.u3]).astype(np.float64)


def make_controller(sc: Scenario, name: str) -> Controller:
    """The controller ``name`` of scenario ``sc``, designed on its nominal plant."""
    if name == "open-loop":
        return open_loop_controller(_openloop_table(sc), sc.Ts)
    return build_controller(name, sc.controller_config(name), sc.plant, sc.Ts)


@dataclass(frozen=True)
class Prepared:
    """Everything a closed loop needs, built from a scenario (shared by :func:`simulate` and benchmarks)."""

    ctrl: Controller
    true_p: CE150Params
    delta: dict[str, float]
    kp: KernelParams
    t: np.ndarray  # (N,) s
    x0: np.ndarray  # (NX,) initial plant state
    R: np.ndarray  # (N, 3, 3) references
    noise: np.ndarray  # (N, 2) rad
    res: float  # encoder resolution [rad], 0 = no quantisation
    cs0: np.ndarray  # initial controller state
    seed: int


def prepare(sc: Scenario, controller: str | Controller | None = None, seed: int | None = None) -> Prepared:
    """Build the true plant, initial state (trimmed or at rest), references, noise and controller state."""
    seed = sc.seed if seed is None else int(seed)
    ctrl = controller if isinstance(controller, Controller) else make_controller(sc, controller or sc.controller)
    if abs(ctrl.Ts - sc.Ts) > 1e-15:
        raise ConfigError(f"controller Ts = {ctrl.Ts:g} s differs from scenario Ts = {sc.Ts:g} s")
    true_p, delta = perturb(sc.plant, sc.uncertainty, seed)
    kp = kernel_params(true_p, sc.wind)
    n = int(round(sc.duration / sc.Ts))
    t = np.arange(n) * sc.Ts
    psi0 = math.radians(sc.initial.psi_deg)
    phi0 = math.radians(sc.initial.phi_deg)
    x = np.zeros(NX)
    x[PSI] = psi0 + math.pi / 2
    x[PHI] = phi0
    x[XB] = sc.ballast.initial
    tau0 = np.zeros(2)
    if sc.initial.trim:
        u1, u2 = trim(true_p, psi0, sc.ballast.initial)
        x[W1A] = x[W1] = x[ZR] = u1
        x[W2A] = x[W2] = u2
        # the controller's view of the trim torque: its nominal propeller curve at the trim voltage
        tau0 = np.array([propeller(u1, sc.plant.a1, sc.plant.b1), propeller(u2, sc.plant.a2, sc.plant.b2)])
    R = build_references(sc, t, (psi0, phi0))
    rng = np.random.default_rng(seed)
    noise = rng.normal(0.0, math.radians(sc.sensor.noise_std_deg), size=(n, 2)) if sc.sensor.noise_std_deg > 0 \
        else np.zeros((n, 2))  # fmt: skip
    res = 2.0 * math.pi / sc.sensor.counts_per_rev if sc.sensor.quantize else 0.0
    cs = ctrl.init(np.array([psi0, phi0]), tau0)
    return Prepared(ctrl, true_p, delta, kp, t, x, R, noise, res, cs, seed)


def simulate(sc: Scenario, controller: str | Controller | None = None, seed: int | None = None,
             raise_on_failure: bool = True) -> SimResult:  # fmt: skip
    """Simulate scenario ``sc`` in closed loop with ``controller`` (name or object; default sc.controller).

    The true plant is the scenario's nominal plant perturbed by ``sc.uncertainty``; the controller is
    designed on the nominal one. Deterministic for a given seed. On divergence or non-finite values a
    :class:`SimulationError` carrying the partial result is raised (or the result returned with
    ``status`` set, when ``raise_on_failure`` is false).
    """
    pr = prepare(sc, controller, seed)
    ctrl, t, R = pr.ctrl, pr.t, pr.R
    x = pr.x0.copy()
    n = t.size
    X = np.zeros((n, NX))
    Y = np.zeros((n, 2))
    U = np.zeros((n, 3))
    D = np.zeros((n, 2, ND))  # every kernel writes (2, ND) diagnostics (open-loop: zeros)
    TQ = np.zeros((n, 10))
    STOP = np.zeros(n, dtype=np.int64)
    t0 = time.perf_counter()
    cs = pr.cs0.copy()
    done, status = closed_loop(ctrl.kernel, x, pr.kp, ctrl.params, cs, R, pr.noise, sc.Ts, sc.substeps, pr.res,
                               X, Y, U, D, TQ, STOP)  # fmt: skip
    wall = time.perf_counter() - t0
    events: list[tuple[float, str]] = []
    if sc.ballast.move_time >= 0 and sc.ballast.move_time < sc.duration:
        events.append((sc.ballast.move_time, f"ballast command {sc.ballast.initial:g} -> {sc.ballast.target:g} MU"))
    contact = np.flatnonzero(np.diff(np.concatenate([[0], STOP[:done]])) > 0)
    for k in contact[:50]:
        events.append((float(t[k]), "mechanical stop contact"))
    m = done
    result = SimResult(t[:m], R[:m], Y[:m], X[:m], U[:m], D[:m], TQ[:m], STOP[:m], sc, ctrl.name, pr.seed, pr.true_p,
                       pr.delta, events=events, wall_time=wall)  # fmt: skip
    if status in (NONFINITE, DIVERGED):
        kind = (
            "non-finite state"
            if status == NONFINITE
            else f"body rate above {MAX_RATE:g} rad/s or motor speed above {MAX_MOTOR:g} MU"
        )
        result.status = "diverged"
        result.message = (
            f"simulation of {sc.name!r} with {ctrl.name!r} stopped at t = {t[m - 1]:.4f} s: {kind} "
            f"(try smaller Ts or more substeps, or check the gains)"
        )
        result.events.append((float(t[m - 1]), result.message))
        if raise_on_failure:
            raise SimulationError(result.message, result)
    return result
