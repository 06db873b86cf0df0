"""Plant profile ``trms-33-220``: the Feedback Twin Rotor MIMO System 33-220 (parameters, kernel, equilibria).

Phenomenological model of Chaudhary & Kumar (J. Aircraft & Spacecraft Technology 3:211-220, 2019), the same
block diagram as the CE 150 manual's model; defaults are the manufacturer's values as tabulated there (and in
JAMRIS 2025-026, table "TRMS parameters - from the Feedback manufacturer"). Fields flagged ``estimate=True``
(input and output ranges, Coulomb smoothing) have no public source at hand; see ``docs/trms.md``.

``psi`` (pitch) is measured from the hanging equilibrium, in the kernel and for users alike (user frame =
kernel frame); ``phi`` is the yaw. Equations::

    I1 psi'' = M1 - Mg sin psi - B1_psi psi' - B2_psi sgn psi' - Kgy M1 phi' cos psi + d_psi
    I2 phi'' = M2 - B1_phi phi' - B2_phi sgn phi' - M_R + d_phi
    M_i = a_i tau_i |tau_i| + b_i tau_i                  (both rotors signed)
    tau_i = k_i / (T_i1 s + T_i0) u_i                    (first-order motors)
    M_R(s) = kc (T0 s + 1) / (Tp s + 1) tau_1(s)         (reaction of the main rotor on the yaw)

``d_psi``, ``d_phi`` are external torques (:mod:`ricsmc.disturbances`); ``sgn`` is smoothed as
``tanh(v / v_coulomb)`` as on the CE 150. The third input ``u[2]`` is ignored (no ballast).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from .._config import ConfigError, param
from ._profile import NominalModel, PlantProfile, pack_by_name
from ._stops import two_axis_stops

__all__ = [
    "TRMSParams", "KernelParams", "kernel_params", "PROFILE",
    "PSI", "DPSI", "PHI", "DPHI", "TAU1", "TAU2", "ZR", "NX", "STATE_NAMES", "TORQUE_NAMES",
    "rhs_into", "rhs", "apply_stops", "measure", "energy", "clip", "trim", "rest", "torques", "nominal",
]  # fmt: skip

# state indices
(
    PSI,  # pitch from the hanging equilibrium [rad]
    DPSI,  # pitch rate [rad/s]
    PHI,  # yaw [rad]
    DPHI,  # yaw rate [rad/s]
    TAU1,  # main motor output tau_1 [V] (static gain k1/T10 from u1)
    TAU2,  # tail motor output tau_2 [V]
    ZR,  # reaction-torque filter state z = tau_1/(Tp s + 1) [V]
    NX,
) = range(8)
STATE_NAMES = ("psi", "dpsi", "phi", "dphi", "tau1", "tau2", "zr")
TORQUE_NAMES = ("M1", "M2", "M_R", "M_gy", "M_g", "tau_ext_psi", "tau_ext_phi")
MAX_RATE = 200.0  # rad/s: body rates beyond this mean the integration has diverged
MAX_MOTOR = 1e3  # V: motor outputs beyond this mean the integration has diverged


@dataclass(frozen=True)
class TRMSParams:
    """Physical parameters of the Feedback TRMS 33-220 (TOML ``[plant]``, ``profile = "trms-33-220"``)."""

    profile: str = param("trms-33-220", doc="plant profile (ricsmc.plants)", choices=("trms-33-220",))
    I1: float = param(0.068, "kg*m^2", 1e-4, 10.0, "pitch moment of inertia (Feedback, via C&K 2019)", open_lo=True)
    I2: float = param(0.02, "kg*m^2", 1e-4, 10.0, "yaw moment of inertia (Feedback, via C&K 2019)", open_lo=True)
    a1: float = param(0.0135, "N*m/V^2", 0.0, 10.0, "main rotor quadratic coefficient of M1 (Feedback)")
    b1: float = param(0.0924, "N*m/V", 0.0, 10.0, "main rotor linear coefficient of M1 (Feedback)")
    a2: float = param(0.02, "N*m/V^2", 0.0, 10.0, "tail rotor quadratic coefficient of M2 (Feedback)")
    b2: float = param(0.09, "N*m/V", 0.0, 10.0, "tail rotor linear coefficient of M2 (Feedback)")
    Mg: float = param(0.32, "N*m", 0.0, 10.0, "gravity moment amplitude, Mg sin(psi) (Feedback)")
    B1_psi: float = param(6e-3, "N*m*s/rad", 0.0, 10.0, "pitch viscous friction B1psi (Feedback)")
    B2_psi: float = param(1e-3, "N*m", 0.0, 1.0, "pitch Coulomb friction B2psi (Feedback)")
    B1_phi: float = param(0.1, "N*m*s/rad", 0.0, 10.0, "yaw viscous friction B1phi (Feedback)")
    B2_phi: float = param(0.01, "N*m", 0.0, 1.0, "yaw Coulomb friction B2phi (Feedback)")
    Kgy: float = param(0.05, "s/rad", 0.0, 10.0, "gyroscopic coefficient, Kgy M1 phi' cos(psi) (C&K 2019)")
    k1: float = param(1.1, "", 1e-3, 100.0, "main motor gain, tau1 = k1/(T11 s + T10) u1 (Feedback)")
    T11: float = param(1.1, "s", 1e-3, 100.0, "main motor denominator s-coefficient (Feedback)")
    T10: float = param(1.0, "", 1e-3, 100.0, "main motor denominator constant (Feedback)")
    k2: float = param(0.8, "", 1e-3, 100.0, "tail motor gain, tau2 = k2/(T21 s + T20) u2 (Feedback)")
    T21: float = param(1.0, "s", 1e-3, 100.0, "tail motor denominator s-coefficient (Feedback)")
    T20: float = param(1.0, "", 1e-3, 100.0, "tail motor denominator constant (Feedback)")
    kc: float = param(-0.2, "N*m/V", -10.0, 10.0, "reaction gain, M_R = kc (T0 s + 1)/(Tp s + 1) tau1 (Feedback)")
    T0: float = param(3.5, "s", 0.0, 100.0, "reaction zero time constant (Feedback)")
    Tp: float = param(2.0, "s", 1e-3, 100.0, "reaction pole time constant (Feedback)")
    v_coulomb: float = param(
        5e-3, "rad/s", 1e-5, 1.0, "Coulomb sgn smoothed as tanh(v/v_coulomb)", estimate=True, open_lo=True
    )
    psi_min_deg: float = param(-60.0, "deg", -90.0, 0.0, "lower pitch stop from the hanging position", estimate=True)
    psi_max_deg: float = param(60.0, "deg", 0.0, 90.0, "upper pitch stop from the hanging position", estimate=True)
    phi_min_deg: float = param(-150.0, "deg", -180.0, 0.0, "yaw stop", estimate=True)
    phi_max_deg: float = param(150.0, "deg", 0.0, 180.0, "yaw stop", estimate=True)
    restitution: float = param(0.0, "", 0.0, 1.0, "coefficient of restitution at the stops (0 = inelastic)")
    u1_min: float = param(-2.5, "V", -10.0, 10.0, "main motor input limit", estimate=True)
    u1_max: float = param(2.5, "V", -10.0, 10.0, "main motor input limit", estimate=True)
    u2_min: float = param(-2.5, "V", -10.0, 10.0, "tail motor input limit", estimate=True)
    u2_max: float = param(2.5, "V", -10.0, 10.0, "tail motor input limit", estimate=True)

    def check(self, path: str) -> None:
        """Cross-field checks: ordered limits, rotors that give torque."""
        for lo, hi in (("u1_min", "u1_max"), ("u2_min", "u2_max")):
            if getattr(self, lo) >= getattr(self, hi):
                raise ConfigError(f"{path}.{lo} must be < {path}.{hi}, got {getattr(self, lo)} >= {getattr(self, hi)}")
        for a, b in (("a1", "b1"), ("a2", "b2")):
            if getattr(self, a) == 0.0 and getattr(self, b) == 0.0:
                raise ConfigError(f"{path}.{a} and {path}.{b} must not both be 0 (the rotor gives no torque)")

    # --- derived quantities -------------------------------------------------------------------
    def M1(self, tau1: float) -> float:
        """Main rotor moment M1 = a1 tau1 |tau1| + b1 tau1 [N*m]."""
        return self.a1 * tau1 * abs(tau1) + self.b1 * tau1

    def M2(self, tau2: float) -> float:
        """Tail rotor moment M2 = a2 tau2 |tau2| + b2 tau2 [N*m]."""
        return self.a2 * tau2 * abs(tau2) + self.b2 * tau2


class KernelParams(NamedTuple):
    """Flat float record passed into the numba kernels (angles in rad)."""

    I1: float
    I2: float
    a1: float
    b1: float
    a2: float
    b2: float
    Mg: float
    B1_psi: float
    B2_psi: float
    B1_phi: float
    B2_phi: float
    Kgy: float
    k1: float
    T11: float
    T10: float
    k2: float
    T21: float
    T20: float
    kc: float
    T0: float
    Tp: float
    v_coulomb: float
    psi_lo: float  # rad
    psi_hi: float
    phi_lo: float
    phi_hi: float
    restitution: float
    u1_min: float
    u1_max: float
    u2_min: float
    u2_max: float


def kernel_params(p: TRMSParams) -> KernelParams:
    """Pack a validated record into the kernel's flat float tuple, by field name (:func:`pack_by_name`)."""
    derived = {
        "psi_lo": math.radians(p.psi_min_deg), "psi_hi": math.radians(p.psi_max_deg),
        "phi_lo": math.radians(p.phi_min_deg), "phi_hi": math.radians(p.phi_max_deg),
    }  # fmt: skip
    return pack_by_name(KernelParams, p, derived)  # type: ignore[no-any-return]


# --------------------------------------------------------------------------------------------------
# kernels
# --------------------------------------------------------------------------------------------------
@njit(inline="always")
def clip(v, lo, hi):
    """Saturate ``v`` to [lo, hi]."""
    return min(max(v, lo), hi)


@njit(inline="always")
def rhs_into(t, x, u, p, dtq, out):
    """State derivative of the TRMS written into ``out``; ``dtq`` (2,) external torques [N*m]; u[2] ignored."""
    psi = x[PSI]  # rad, from the hanging equilibrium
    dpsi = x[DPSI]  # rad/s
    dphi = x[DPHI]  # rad/s
    tau1 = x[TAU1]  # V
    tau2 = x[TAU2]  # V
    u1 = clip(u[0], p.u1_min, p.u1_max)  # V
    u2 = clip(u[1], p.u2_min, p.u2_max)  # V
    M1 = p.a1 * tau1 * abs(tau1) + p.b1 * tau1  # main rotor moment
    M2 = p.a2 * tau2 * abs(tau2) + p.b2 * tau2  # tail rotor moment
    M_g = p.Mg * math.sin(psi)  # gravity
    M_gy = p.Kgy * M1 * dphi * math.cos(psi)  # gyroscopic, on the rotor moment
    M_f1 = p.B1_psi * dpsi + p.B2_psi * math.tanh(dpsi / p.v_coulomb)  # pitch friction
    M_f2 = p.B1_phi * dphi + p.B2_phi * math.tanh(dphi / p.v_coulomb)  # yaw friction
    ratio = p.T0 / p.Tp
    M_R = p.kc * (ratio * tau1 + (1.0 - ratio) * x[ZR])  # kc (T0 s + 1)/(Tp s + 1) tau1
    out[PSI] = dpsi
    out[DPSI] = (M1 - M_g - M_f1 - M_gy + dtq[0]) / p.I1
    out[PHI] = dphi
    out[DPHI] = (M2 - M_f2 - M_R + dtq[1]) / p.I2
    out[TAU1] = (p.k1 * u1 - p.T10 * tau1) / p.T11  # T11 tau1' + T10 tau1 = k1 u1
    out[TAU2] = (p.k2 * u2 - p.T20 * tau2) / p.T21
    out[ZR] = (tau1 - x[ZR]) / p.Tp


if (PSI, DPSI, PHI, DPHI) != (0, 1, 2, 3):  # pragma: no cover - the layout two_axis_stops relies on
    raise RuntimeError("state layout: PSI, DPSI, PHI, DPHI must be the first four columns")


@njit(inline="always")
def apply_stops(x, p):
    """Project the state onto the mechanical stops (:func:`ricsmc.plants._stops.two_axis_stops`); 1 if hit."""
    return two_axis_stops(x, p)


@njit(inline="always")
def measure(x, y):
    """True angles (user frame = kernel frame): y = (psi, phi) [rad]."""
    y[0] = x[PSI]
    y[1] = x[PHI]


# --------------------------------------------------------------------------------------------------
# Python-level helpers
# --------------------------------------------------------------------------------------------------
@njit
def _rhs_jit(t, x, u, p, dtq, out):
    rhs_into(t, x, u, p, dtq, out)


def rhs(t: float, x: np.ndarray, u: np.ndarray, p: KernelParams, dtq: np.ndarray | None = None) -> np.ndarray:
    """Pure form ``rhs(t, x, u, p) -> xdot`` (allocates; for analysis and scipy); ``u`` (3,) [V]."""
    out = np.empty(NX)
    d = np.zeros(2) if dtq is None else np.asarray(dtq, dtype=np.float64)
    _rhs_jit(float(t), np.asarray(x, dtype=np.float64), np.asarray(u, dtype=np.float64), p, d, out)
    return out


def energy(x: np.ndarray, p: KernelParams) -> np.ndarray:
    """Mechanical energy E = I1 psi'^2/2 + I2 phi'^2/2 + Mg (1 - cos psi) [J] (vectorised over rows)."""
    x = np.atleast_2d(x)
    return 0.5 * p.I1 * x[:, DPSI] ** 2 + 0.5 * p.I2 * x[:, DPHI] ** 2 + p.Mg * (1.0 - np.cos(x[:, PSI]))


def _inverse_moment(m: float, a: float, b: float) -> float:
    """Signed rotor variable tau with a tau|tau| + b tau = m."""
    mag = abs(m)
    tau = mag / b if a <= 0.0 else (-b + math.sqrt(b * b + 4.0 * a * mag)) / (2.0 * a)
    return tau if m >= 0.0 else -tau


def trim(p: TRMSParams, psi: float, phi: float = 0.0, u3: float = 0.0,
         path: str = "initial.psi_deg") -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Rest equilibrium at pitch ``psi`` [rad]: state x0 (NX,) and inputs u0 (3,) [V] (u3 ignored, 0).

    M1(tau1) = Mg sin psi, u1 = T10 tau1 / k1; M2(tau2) = kc tau1 (the reaction at steady state),
    u2 = T20 tau2 / k2. ConfigError naming ``path`` when an input falls outside its range.
    """
    tau1 = _inverse_moment(p.Mg * math.sin(psi), p.a1, p.b1)
    u1 = p.T10 * tau1 / p.k1
    tau2 = _inverse_moment(p.kc * tau1, p.a2, p.b2)
    u2 = p.T20 * tau2 / p.k2
    for name, v, lo, hi in (("u1", u1, p.u1_min, p.u1_max), ("u2", u2, p.u2_min, p.u2_max)):
        if not (lo <= v <= hi):
            raise ConfigError(
                f"{path} = {math.degrees(psi):g} deg cannot be trimmed: needs {name} = {v:.3f} V, "
                f"outside [{lo:g}, {hi:g}]"
            )
    x = rest(p, psi, phi, u3)
    x[TAU1] = x[ZR] = tau1
    x[TAU2] = tau2
    return x, np.array([u1, u2, 0.0])


def rest(p: TRMSParams, psi: float, phi: float = 0.0, u3: float = 0.0) -> np.ndarray:
    """State at rest with the motors stopped (u3 ignored)."""
    x = np.zeros(NX)
    x[PSI] = psi
    x[PHI] = phi
    return x


def torques(p: TRMSParams, t: np.ndarray, X: np.ndarray, U: np.ndarray, DT: np.ndarray) -> np.ndarray:
    """(N, 7) named torques (TORQUE_NAMES) at logged rows, vectorised (the kernel's expressions)."""
    kp = kernel_params(p)
    psi, dphi, tau1, tau2 = X[:, PSI], X[:, DPHI], X[:, TAU1], X[:, TAU2]
    M1 = kp.a1 * tau1 * np.abs(tau1) + kp.b1 * tau1
    ratio = kp.T0 / kp.Tp
    return np.column_stack([
        M1,
        kp.a2 * tau2 * np.abs(tau2) + kp.b2 * tau2,
        kp.kc * (ratio * tau1 + (1.0 - ratio) * X[:, ZR]),
        kp.Kgy * M1 * dphi * np.cos(psi),
        kp.Mg * np.sin(psi),
        DT[:, 0],
        DT[:, 1],
    ])  # fmt: skip


def nominal(p: TRMSParams) -> NominalModel:
    """The controllers' prior from the nominal TRMS parameters (rotor variable w = tau, gain k/T_0)."""
    return NominalModel(
        profile="trms-33-220",
        inertia=(p.I1, p.I2),
        prop_a=(p.a1, p.a2),
        prop_b=(p.b1, p.b2),
        prop_signed=(True, True),
        motor_order=(1, 1),
        motor_T=(p.T11 / p.T10, p.T21 / p.T20),
        motor_gain=(p.k1 / p.T10, p.k2 / p.T20),
        u_min=(p.u1_min, p.u2_min, 0.0),
        u_max=(p.u1_max, p.u2_max, 0.0),
        y_min=(math.radians(p.psi_min_deg), math.radians(p.phi_min_deg)),
        y_max=(math.radians(p.psi_max_deg), math.radians(p.phi_max_deg)),
        tau_g=p.Mg,
        gravity_offset=0.0,
        viscous=(p.B1_psi, p.B1_phi),
        coulomb=(p.B2_psi, p.B2_phi),
        reaction_K=p.kc,
        reaction_Tz=p.T0,
        reaction_Tp=p.Tp,
        reaction_from_rotor=True,
        gyro=p.Kgy,
        gyro_from_torque=True,  # Kgy M1 phi' cos(psi): on the rotor moment
        centrifugal=0.0,
        v_coulomb=p.v_coulomb,
        extra={"k1": p.k1, "T11": p.T11, "T10": p.T10, "k2": p.k2, "T21": p.T21, "T20": p.T20},
    )


def _bounds(p: TRMSParams) -> np.ndarray:
    b = np.full(NX, np.inf)
    b[DPSI] = b[DPHI] = MAX_RATE
    b[TAU1] = b[TAU2] = b[ZR] = MAX_MOTOR
    return b


def _user_angles(X: np.ndarray) -> np.ndarray:
    return np.column_stack([X[:, PSI], X[:, PHI]])


PERTURBABLE = (
    "I1", "I2", "a1", "b1", "a2", "b2", "Mg", "B1_psi", "B2_psi", "B1_phi", "B2_phi", "Kgy", "k1", "T11", "T10",
    "k2", "T21", "T20", "kc", "T0", "Tp",
)  # fmt: skip

# Named worst case: sign of each relative deviation of the true plant from the nominal model
# (true = nominal (1 + sign level)).
# - I1, I2 -1: lighter bodies; the nominal inertia a_n then overestimates and the loop gain rises.
# - T11, T21 +1 and T10, T20 -1: slower motors (time constant T_1/T_0 grows: more phase lag); a smaller T_0
#   also raises the static gain k/T_0, so the actuator stage's inverse map over-drives the rotor.
# - B1_psi, B1_phi -1: less viscous damping (the pitch is a lightly damped pendulum, zeta ~ 0.02).
# - B2_psi, B2_phi +1: more Coulomb friction (stick-slip the integral must work against).
# - Kgy +1, kc +1 (kc < 0: |kc| grows), T0 +1, Tp -1: more cross-coupling, a sharper reaction transient
#   (the initial reaction kc T0/Tp tau1 grows).
# - Mg +1: a heavier beam needs more of the main rotor's authority.
# - a1, b1, k1, a2, b2, k2 -1: weaker rotors (less authority than the nominal inverse map assumes).
WORST_CASE_SIGNS = {
    "I1": -1, "I2": -1, "T11": +1, "T21": +1, "T10": -1, "T20": -1, "B1_psi": -1, "B1_phi": -1, "B2_psi": +1,
    "B2_phi": +1, "Kgy": +1, "kc": +1, "T0": +1, "Tp": -1, "Mg": +1, "a1": -1, "b1": -1, "k1": -1, "a2": -1,
    "b2": -1, "k2": -1,
}  # fmt: skip


def settle_motors(p: TRMSParams, u: np.ndarray, x: np.ndarray) -> None:
    """Motor outputs of ``x`` settled at constant inputs ``u`` (clipped): tau_i = k_i u_i / T_i0; the reaction
    filter at tau_1."""
    u1, u2 = min(max(u[0], p.u1_min), p.u1_max), min(max(u[1], p.u2_min), p.u2_max)
    x[TAU1] = x[ZR] = p.k1 * u1 / p.T10
    x[TAU2] = p.k2 * u2 / p.T20


PROFILE = PlantProfile(
    name="trms-33-220",
    summary="Feedback Twin Rotor MIMO System 33-220 (Chaudhary & Kumar 2019 phenomenological model)",
    params_type=TRMSParams,
    kernel_module=__name__,
    nx=NX,
    state_names=STATE_NAMES,
    torque_names=TORQUE_NAMES,
    pack=kernel_params,
    state_bounds=_bounds,
    trim=trim,
    rest=rest,
    nominal=nominal,
    user_angles=_user_angles,
    torques=torques,
    output_limits_deg=lambda p: ((p.psi_min_deg, p.psi_max_deg), (p.phi_min_deg, p.phi_max_deg)),
    input_limits=lambda p: ((p.u1_min, p.u1_max), (p.u2_min, p.u2_max), (0.0, 0.0)),
    perturbable=PERTURBABLE,
    default_uncertain=("I1", "I2", "B1_psi", "B1_phi", "B2_psi", "B2_phi", "Kgy", "kc", "T11", "T21", "a2", "b2"),
    worst_case_signs=WORST_CASE_SIGNS,
    vertex_parameters=("I1", "B1_psi", "I2", "B1_phi", "T11", "T21", "kc"),
    has_ballast=False,
    input_unit="V",
    docs="docs/trms.md",
    coulomb_fields=("B2_psi", "B2_phi"),
    display_name="TRMS 33-220 twin",
    ident_plan_module="ricsmc.plants.trms_plan",
    settle_motors=settle_motors,
    axis_inertias=lambda p, psi: (p.I1, p.I2),
    torque_scale=lambda p: (p.M1(p.k1 * p.u1_max / p.T10), p.M2(p.k2 * p.u2_max / p.T20)),
    paper_study={  # the paper-sim study with the rig's own presets
        "name": "trms", "configs": "own", "scenarios": ("trms-paper-sim",), "ensembles": ("trms-paper-sim",),
        "sim": "trms-paper-sim", "loop_psi_deg": (-10.0, 0.0, 10.0),
        "notes": ("The paper-literal gains are not run on the TRMS: without a lead their pitch loop has a negative "
                  "phase margin behind the 1.1 s main motor (docs/trms.md). Loops at pitch -10, 0, +10 deg: the "
                  "worst-case TRMS plant trims only within about 13 deg.",),
    },
)  # fmt: skip
