"""Controller configuration records, presets and the :class:`Controller` object (init/step contract)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._config import ConfigError, param
from ..plant.params import CE150Params
from . import dob_smc, openloop, ric_ismc
from ._layout import (
    A_N,
    AW,
    ETA1,
    ETA2,
    F1,
    G1,
    IE,
    KK,
    LAM,
    LD1,
    LD2,
    N_LEAD,
    ND,
    NP,
    NS,
    PA,
    PB,
    PHI_BL,
    SIGNED,
    T_C,
    T_M,
    TAU_APPLIED,
    TS,
    U_MAX,
    U_MIN,
    VF1,
    WF,
    WQ,
    ZF,
)  # fmt: skip
from .actuator import inverse_propeller

__all__ = ["ControllerConfig", "Controller", "build_controller", "open_loop_controller", "KINDS"]

KINDS = ("ric-ismc", "dob-smc")
Pair = tuple[float, float]


@dataclass(frozen=True)
class ControllerConfig:
    """One controller (TOML table ``[controllers.NAME]``); pairs are (elevation, azimuth)."""

    kind: str = param("ric-ismc", doc="control law", choices=KINDS)
    Lambda: Pair = param((3.5, 5.5), "1/s", 0.01, 100.0, "surface gain Lambda (paper: diag(3.5, 5.5))")
    lambda1: Pair = param((0.4, 0.7), "1/s", 0.0, 100.0, "RIC gain, eta1 = a_n lambda1 (paper: 0.4, 0.7)")
    lambda2: Pair = param((4.0, 4.0), "rad/s^2", 0.0, 100.0, "switching gain, eta2 = a_n lambda2 (paper: 4, 4)")
    k: float = param(0.0, "", 0.0, 0.99, "k of (27); gains are divided by (1 - k)")
    boundary_layer: Pair = param((0.0, 0.0), "rad/s", 0.0, 100.0, "Phi of sat(sigma/Phi); 0 = sgn (paper)")
    anti_windup: bool = param(False, doc="conditional integration while saturated")
    velocity_cutoff: Pair = param((40.0, 40.0), "rad/s", 0.1, 1e4, "velocity filter natural frequency")
    velocity_damping: float = param(0.8, "", 0.1, 2.0, "velocity filter damping ratio")
    lead_stages: tuple[int, int] = param((0, 0), "", 0, 2, "inverse-motor lead stages (0 = static map only)")
    lead_tc: Pair = param((0.05, 0.05), "s", 1e-3, 10.0, "fast pole T_c of each lead stage")
    q_bandwidth: Pair = param((10.0, 10.0), "rad/s", 0.1, 1e3, "DOB Q(s) = wq^2/(s+wq)^2 bandwidth (dob-smc)")
    preload_integrator: bool = param(True, doc="bumpless start: preload the integral/DOB with the trim torque")


@dataclass(frozen=True)
class Controller:
    """A controller with the step contract ``init(y0, tau0) -> state``, ``step(state, t, y, r) -> (u, state)``.

    ``kernel`` is the numba step ``kernel(cp, cs, t, y, r, u, diag)`` used in place by the simulator and the
    real-time loop; :meth:`step` is its pure, copying form for Python callers (replay, tests).
    """

    name: str
    kind: str
    Ts: float
    params: np.ndarray
    kernel: Callable[..., None]
    init_fn: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] = field(repr=False)
    config: Any = None

    def init(self, y0: np.ndarray, tau0: np.ndarray | None = None) -> np.ndarray:
        """Initial state for measured angles ``y0`` (2,) [rad] and trim torques ``tau0`` (2,) [N*m]."""
        return self.init_fn(self.params, np.asarray(y0, float), np.zeros(2) if tau0 is None else np.asarray(tau0))

    def step(self, state: np.ndarray, t: float, y: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return (u (3,), new state); ``state`` is not modified."""
        s = np.array(state, dtype=np.float64, copy=True)
        u = np.zeros(3)
        diag = np.zeros((2, ND))
        self.kernel(self.params, s, float(t), np.asarray(y, float), np.asarray(r, float), u, diag)
        return u, s


def _axis_params(cfg: ControllerConfig, i: int, a_n: float, pa: float, pb: float, signed: bool,
                 u_min: float, u_max: float, t_motor: float, ts: float) -> np.ndarray:  # fmt: skip
    p = np.zeros(NP)
    p[TS] = ts
    p[A_N] = a_n
    p[LAM] = cfg.Lambda[i]
    p[ETA1] = a_n * cfg.lambda1[i]  # eta1 = a_n lambda1 (above (50))
    p[ETA2] = a_n * cfg.lambda2[i]  # eta2 = a_n lambda2
    p[KK] = cfg.k
    p[PHI_BL] = cfg.boundary_layer[i]
    p[WF] = cfg.velocity_cutoff[i]
    p[ZF] = cfg.velocity_damping
    p[PA], p[PB], p[SIGNED] = pa, pb, 1.0 if signed else 0.0
    p[U_MIN], p[U_MAX] = u_min, u_max
    p[N_LEAD] = cfg.lead_stages[i]
    p[T_M] = t_motor
    p[T_C] = cfg.lead_tc[i]
    p[AW] = 1.0 if cfg.anti_windup else 0.0
    p[WQ] = cfg.q_bandwidth[i]
    return p


def _preload_sigma(target: float, eta1: float, eta2: float, phi_bl: float) -> float:
    """sigma solving g(sigma) = eta1 sigma + eta2 sw(sigma) = target; g is monotone.

    With sgn (phi_bl = 0) and |target| <= eta2 no exact solution exists (the switching term's average
    carries the torque); sigma = 0 is returned.
    """
    if phi_bl > 0.0 and abs(target) <= (eta1 + eta2 / phi_bl) * phi_bl:
        return target / (eta1 + eta2 / phi_bl)  # inside the boundary layer: g linear
    if abs(target) <= eta2:
        return 0.0
    return (target - math.copysign(eta2, target)) / eta1


def _make_init(cfg: ControllerConfig) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    def init(cp: np.ndarray, y0: np.ndarray, tau0: np.ndarray) -> np.ndarray:
        s = np.zeros((2, NS))
        for i in range(2):
            p = cp[i]
            s[i, VF1] = y0[i]
            w0 = inverse_propeller(float(tau0[i]), p[PA], p[PB], p[SIGNED])
            s[i, LD1] = s[i, LD2] = w0
            s[i, TAU_APPLIED] = tau0[i]
            if cfg.preload_integrator:
                if cfg.kind == "ric-ismc" and p[ETA1] > 0.0:
                    # at e = de = 0, sigma = Lambda^2 int(e) must solve eta1 sigma + eta2 sw(sigma) = -tau0 (1-k)
                    s[i, IE] = _preload_sigma(-tau0[i] * (1.0 - p[KK]), p[ETA1], p[ETA2], p[PHI_BL]) / p[LAM] ** 2
                else:  # DOB: start with d_hat = -tau0 (G tau = tau0, G q = q0)
                    s[i, G1] = tau0[i]
                    s[i, F1] = y0[i]
            elif cfg.kind == "dob-smc":
                s[i, F1] = y0[i]
        return s

    return init


def build_controller(name: str, cfg: ControllerConfig, nominal: CE150Params, ts: float) -> Controller:
    """Controller ``name`` for sample time ``ts`` [s], designed on the ``nominal`` plant model.

    a_n is the nominal a_psi and a_phi (the azimuth inertia at the horizontal for the 'sin' model); the
    torque-to-voltage map uses the nominal propeller curves and motor time constants; limits are Table I.
    """
    for i, ax in enumerate(("elevation", "azimuth")):
        if cfg.velocity_cutoff[i] * ts >= 1.0:
            raise ConfigError(
                f"controllers.{name}.velocity_cutoff[{i}] ({ax}) must be < 1/Ts = {1 / ts:g} rad/s for the "
                f"discrete filter, got {cfg.velocity_cutoff[i]:g}"
            )
    a_phi = nominal.a_psi if nominal.inertia_model == "sin" else nominal.a_phi
    cp = np.stack(
        [
            _axis_params(cfg, 0, nominal.a_psi, nominal.a1, nominal.b1, False, nominal.u1_min, nominal.u1_max,
                         nominal.T1, ts),
            _axis_params(cfg, 1, a_phi, nominal.a2, nominal.b2, True, nominal.u2_min, nominal.u2_max,
                         nominal.T2, ts),
        ]
    )  # fmt: skip
    kernel = ric_ismc.step if cfg.kind == "ric-ismc" else dob_smc.step
    return Controller(name, cfg.kind, ts, cp, kernel, _make_init(cfg), cfg)


def open_loop_controller(table: np.ndarray, ts: float, name: str = "open-loop") -> Controller:
    """Open-loop schedule from breakpoints (M, 4) = [t, u1, u2, u3] held until the next row."""
    table = np.ascontiguousarray(table, dtype=np.float64)
    if table.ndim != 2 or table.shape[1] != 4 or table.shape[0] < 1:
        raise ConfigError(f"open-loop table must have shape (M, 4) = [t, u1, u2, u3], got {table.shape}")
    if np.any(np.diff(table[:, 0]) < 0):
        raise ConfigError("open-loop table times must be non-decreasing")
    if not math.isfinite(float(table.sum())):
        raise ConfigError("open-loop table must be finite")
    return Controller(name, "open-loop", ts, table, openloop.step, lambda cp, y0, tau0: np.zeros((1, 1)))
