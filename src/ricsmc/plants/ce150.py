"""Plant profile ``ce150``: the Humusoft CE 150 helicopter twin (parameters, kernel, equilibria).

Defaults are the S1 values of ``shared/ce150/model_facts.md`` (Humusoft educational manual, via a public Brno
student project); fields flagged ``estimate=True`` have no public source and are configuration.

Angles inside the kernel follow model_facts §2: ``psi`` is measured from the downward vertical (psi = pi/2 is
horizontal). Users, references, laws and logs use the Table I angle psi_table = psi - pi/2.

Equations (paper (39)-(49), read with S2)::

    a_psi psi'' = tau1 + tau_cf - (C_psi sgn psi' + B_psi psi') - tau_g sin psi
                  - k_G phi' w1 cos psi + tau_ballast + d_psi
    a_phi phi'' = tau2 - (C_phi sgn phi' + B_phi phi') - tau_r - a_phi'(psi) psi' phi' + d_phi

``d_psi``, ``d_phi`` are external torques (wind, torque steps: :mod:`ricsmc.disturbances`). The term
``- a_phi'(psi) psi' phi'`` is the rate of change of the azimuth inertia (d/dt(a_phi phi') = torque); it is
zero for the constant S1 inertia and is our addition to (44) for the paper's a_phi = a_psi sin psi, without
which angular momentum would not be conserved.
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
    "CE150Params", "KernelParams", "kernel_params", "PROFILE", "G",
    "PSI", "DPSI", "PHI", "DPHI", "W1A", "W1", "W2A", "W2", "ZR", "XB", "NX", "STATE_NAMES", "TORQUE_NAMES",
    "rhs_into", "rhs", "apply_stops", "measure", "energy", "clip", "trim", "torques",
]  # fmt: skip

G = 9.81  # m/s^2

# state indices
(
    PSI,  # elevation from the downward vertical [rad]
    DPSI,  # elevation rate [rad/s]
    PHI,  # azimuth [rad]
    DPHI,  # azimuth rate [rad/s]
    W1A,  # main motor, first lag stage [MU]
    W1,  # main propeller speed omega1 [MU] (static gain 1)
    W2A,  # tail motor, first lag stage [MU]
    W2,  # tail propeller speed omega2 [MU]
    ZR,  # reaction-torque filter state [MU]
    XB,  # ballast position x_b [MU of stroke]
    NX,
) = range(11)
STATE_NAMES = ("psi", "dpsi", "phi", "dphi", "w1a", "w1", "w2a", "w2", "zr", "xb")
TORQUE_NAMES = ("tau1", "tau2", "tau_r", "tau_cf", "tau_G", "tau_ballast", "tau_ext_psi", "tau_ext_phi",
                "a_phi", "da_phi")  # fmt: skip
HALF_PI = math.pi / 2.0
MAX_RATE = 200.0  # rad/s: body rates beyond this mean the integration has diverged
MAX_MOTOR = 1e3  # MU: motor speeds beyond this mean the integration has diverged


@dataclass(frozen=True)
class CE150Params:
    """Physical parameters of the Humusoft CE 150 (TOML table ``[plant]``, ``profile = "ce150"``)."""

    profile: str = param("ce150", doc="plant profile (ricsmc.plants)", choices=("ce150",))
    a_psi: float = param(0.00437, "kg*m^2", 1e-5, 1.0, "elevation moment of inertia (S1)", open_lo=True)
    B_psi: float = param(0.00184, "N*m*s/rad", 0.0, 1.0, "elevation viscous friction (S1)")
    C_psi: float = param(1e-3, "N*m", 0.0, 0.01, "elevation Coulomb friction", estimate=True)
    tau_g: float = param(0.0383, "N*m", 0.0, 1.0, "gravity torque m*g*l (S1)")
    m_l: float = param(0.0383 / G, "kg*m", 0.0, 1.0, "centrifugal coefficient m*l = tau_g/g (erratum of (40))")
    k_G: float = param(0.015, "N*m*s/(rad*MU)", 0.0, 1.0, "gyroscopic coefficient (S1)")
    a_phi: float = param(0.00414, "kg*m^2", 1e-5, 1.0, "azimuth inertia when inertia_model='constant' (S1)")
    inertia_model: str = param(
        "constant",
        doc="azimuth inertia: 'constant' = a_phi (S1/S2); 'sin' = a_psi*sin(psi) (paper (46))",
        choices=("constant", "sin"),
    )
    centrifugal: str = param(
        "paper",
        doc="'paper' = m_l*dphi^2*sin*cos (40); 'lagrangian' = 0.5*d(a_phi)/dpsi*dphi^2 (energy-consistent)",
        choices=("paper", "lagrangian"),
    )
    B_phi: float = param(0.00869, "N*m*s/rad", 0.0, 1.0, "azimuth viscous friction (S1)")
    C_phi: float = param(5e-4, "N*m", 0.0, 0.01, "azimuth Coulomb friction", estimate=True)
    v_coulomb: float = param(
        5e-3, "rad/s", 1e-5, 1.0, "Coulomb sgn smoothed as tanh(v/v_coulomb)", estimate=True, open_lo=True
    )
    T1: float = param(0.3, "s", 1e-3, 10.0, "main motor time constant, double pole (47) (S1)")
    a1: float = param(0.105, "N*m/MU^2", 0.0, 1.0, "main propeller quadratic coefficient (48) (S1)")
    b1: float = param(0.00936, "N*m/MU", 0.0, 1.0, "main propeller linear coefficient (48) (S1)")
    T2: float = param(0.25, "s", 1e-3, 10.0, "tail motor time constant, double pole (S1)")
    a2: float = param(0.033, "N*m/MU^2", 0.0, 1.0, "tail propeller quadratic coefficient (S1)")
    b2: float = param(0.0294, "N*m/MU", 0.0, 1.0, "tail propeller linear coefficient (S1)")
    K: float = param(0.00162, "N*m/MU", 0.0, 1.0, "main-motor reaction torque gain (49) (S1)")
    Tz: float = param(2.7, "s", 0.0, 100.0, "reaction torque zero (49) (S1)")
    Tp: float = param(0.75, "s", 1e-3, 100.0, "reaction torque pole (49) (S1)")
    K_b: float = param(
        3e-3, "N*m/MU", -0.1, 0.1, "ballast torque K_b*x_b*sin(psi); sign to be fixed on a rig", estimate=True
    )
    T_b: float = param(0.2, "s", 1e-3, 10.0, "ballast servo first-order lag", estimate=True)
    psi_min_deg: float = param(-45.0, "deg", -90.0, 0.0, "lower elevation stop, Table I angle (Table I)")
    psi_max_deg: float = param(45.0, "deg", 0.0, 90.0, "upper elevation stop, Table I angle (Table I)")
    phi_min_deg: float = param(-130.0, "deg", -180.0, 0.0, "azimuth stop (Table I, S3)")
    phi_max_deg: float = param(130.0, "deg", 0.0, 180.0, "azimuth stop (Table I, S3)")
    restitution: float = param(0.0, "", 0.0, 1.0, "coefficient of restitution at the stops (0 = inelastic)")
    u1_min: float = param(0.0, "MU", -1.0, 1.0, "main motor input limit (Table I)")
    u1_max: float = param(0.6, "MU", -1.0, 1.0, "main motor input limit (Table I)")
    u2_min: float = param(-0.3, "MU", -1.0, 1.0, "tail motor input limit (Table I)")
    u2_max: float = param(0.3, "MU", -1.0, 1.0, "tail motor input limit (Table I)")
    u3_min: float = param(-1.0, "MU", -1.0, 1.0, "ballast servo input limit (Table I)")
    u3_max: float = param(0.0, "MU", -1.0, 1.0, "ballast servo input limit (Table I)")

    def check(self, path: str) -> None:
        """Cross-field checks: ordered limits, a main rotor that can lift the body."""
        for lo, hi in (("u1_min", "u1_max"), ("u2_min", "u2_max"), ("u3_min", "u3_max")):
            if getattr(self, lo) >= getattr(self, hi):
                raise ConfigError(f"{path}.{lo} must be < {path}.{hi}, got {getattr(self, lo)} >= {getattr(self, hi)}")
        for a, b in (("a1", "b1"), ("a2", "b2")):
            if getattr(self, a) == 0.0 and getattr(self, b) == 0.0:
                raise ConfigError(f"{path}.{a} and {path}.{b} must not both be 0 (the propeller gives no torque)")

    # --- derived quantities -------------------------------------------------------------------
    def tau1(self, w1: float) -> float:
        """Main propeller torque (48): tau1 = a1*w1*|w1| + b1*w1 [N*m]."""
        return self.a1 * w1 * abs(w1) + self.b1 * w1

    def tau2(self, w2: float) -> float:
        """Tail propeller torque, signed: tau2 = a2*w2*|w2| + b2*w2 [N*m]."""
        return self.a2 * w2 * abs(w2) + self.b2 * w2

    def hover_u1(self, psi_table: float = 0.0) -> float:
        """Steady u1 [MU] holding Table I elevation ``psi_table`` [rad]: a1 u^2 + b1 u = tau_g cos(psi_table)."""
        need = self.tau_g * math.cos(psi_table)
        return (-self.b1 + math.sqrt(self.b1**2 + 4.0 * self.a1 * need)) / (2.0 * self.a1)


class KernelParams(NamedTuple):
    """Flat float record passed into the numba kernels (angles in rad, psi from the downward vertical)."""

    a_psi: float
    B_psi: float
    C_psi: float
    tau_g: float
    m_l: float
    k_G: float
    a_phi: float
    sin_inertia: float  # 1.0: a_phi = a_psi sin(psi) (46); 0.0: constant
    lagrangian_cf: float  # 1.0: tau_cf = 0.5 a_phi'(psi) dphi^2; 0.0: paper (40)
    B_phi: float
    C_phi: float
    v_coulomb: float
    T1: float
    a1: float
    b1: float
    T2: float
    a2: float
    b2: float
    K: float
    Tz: float
    Tp: float
    K_b: float
    T_b: float
    psi_lo: float  # rad, from the vertical
    psi_hi: float
    phi_lo: float
    phi_hi: float
    restitution: float
    u1_min: float
    u1_max: float
    u2_min: float
    u2_max: float
    u3_min: float
    u3_max: float
    # derived once here so the kernel multiplies instead of dividing
    inv_a_psi: float  # 1/a_psi
    inv_a_phi: float  # 1/a_phi (constant inertia)
    inv_T1: float
    inv_T2: float
    inv_Tp: float
    inv_T_b: float
    inv_v_coulomb: float
    ratio_r: float  # Tz/Tp of (49)


def kernel_params(p: CE150Params) -> KernelParams:
    """Pack a validated record into the kernel's flat float tuple, by field name (:func:`pack_by_name`): the
    record's own parameters, plus these derived ones."""
    derived = {
        "sin_inertia": 1.0 if p.inertia_model == "sin" else 0.0,
        "lagrangian_cf": 1.0 if p.centrifugal == "lagrangian" else 0.0,
        "psi_lo": math.radians(p.psi_min_deg) + HALF_PI, "psi_hi": math.radians(p.psi_max_deg) + HALF_PI,
        "phi_lo": math.radians(p.phi_min_deg), "phi_hi": math.radians(p.phi_max_deg),
        "inv_a_psi": 1.0 / p.a_psi, "inv_a_phi": 1.0 / p.a_phi, "inv_T1": 1.0 / p.T1, "inv_T2": 1.0 / p.T2,
        "inv_Tp": 1.0 / p.Tp, "inv_T_b": 1.0 / p.T_b, "inv_v_coulomb": 1.0 / p.v_coulomb, "ratio_r": p.Tz / p.Tp,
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
    """State derivative of the CE 150 written into ``out``; ``dtq`` (2,) external torques [N*m]."""
    psi = x[PSI]  # rad, from the vertical
    dpsi = x[DPSI]  # rad/s
    dphi = x[DPHI]  # rad/s
    w1 = x[W1]  # MU
    w2 = x[W2]  # MU
    u1 = clip(u[0], p.u1_min, p.u1_max)  # MU, Table I
    u2 = clip(u[1], p.u2_min, p.u2_max)  # MU
    u3 = clip(u[2], p.u3_min, p.u3_max)  # MU
    s = math.sin(psi)
    c = math.cos(psi)
    tau1 = p.a1 * w1 * abs(w1) + p.b1 * w1  # (48)
    tau2 = p.a2 * w2 * abs(w2) + p.b2 * w2  # (48), signed tail
    ratio = p.ratio_r  # Tz/Tp
    tau_r = p.K * (ratio * u1 + (1.0 - ratio) * x[ZR])  # (49): K (Tz s+1)/(Tp s+1) u1
    if p.sin_inertia > 0.5:
        a_phi = p.a_psi * s  # (46)
        da_phi = p.a_psi * c
        inv_a_phi = 1.0 / a_phi
    else:
        da_phi = 0.0
        inv_a_phi = p.inv_a_phi
    if p.lagrangian_cf > 0.5:
        tau_cf = 0.5 * da_phi * dphi * dphi
    else:
        tau_cf = p.m_l * dphi * dphi * s * c  # (40)
    tau_G = p.k_G * dphi * w1 * c  # (43)
    tau_b = p.K_b * x[XB] * s  # ballast (EST model)
    tau_f1 = p.C_psi * math.tanh(dpsi * p.inv_v_coulomb) + p.B_psi * dpsi  # (41)
    tau_m = p.tau_g * s  # (42)
    tau_f2 = p.C_phi * math.tanh(dphi * p.inv_v_coulomb) + p.B_phi * dphi  # (45)
    out[PSI] = dpsi
    out[DPSI] = (tau1 + tau_cf - tau_f1 - tau_m - tau_G + tau_b + dtq[0]) * p.inv_a_psi  # (39)
    out[PHI] = dphi
    out[DPHI] = (tau2 - tau_f2 - tau_r - da_phi * dpsi * dphi + dtq[1]) * inv_a_phi  # (44)
    out[W1A] = (u1 - x[W1A]) * p.inv_T1  # (47) as two cascaded first-order lags
    out[W1] = (x[W1A] - x[W1]) * p.inv_T1
    out[W2A] = (u2 - x[W2A]) * p.inv_T2
    out[W2] = (x[W2A] - x[W2]) * p.inv_T2
    out[ZR] = (u1 - x[ZR]) * p.inv_Tp  # (49) lag state
    out[XB] = (u3 - x[XB]) * p.inv_T_b  # ballast servo


if (PSI, DPSI, PHI, DPHI) != (0, 1, 2, 3):  # pragma: no cover - the layout two_axis_stops relies on
    raise RuntimeError("state layout: PSI, DPSI, PHI, DPHI must be the first four columns")


@njit(inline="always")
def apply_stops(x, p):
    """Project the state onto the mechanical stops (:func:`ricsmc.plants._stops.two_axis_stops`); 1 if hit."""
    return two_axis_stops(x, p)


@njit(inline="always")
def measure(x, y):
    """True Table I angles: y = (psi - pi/2, phi) [rad]."""
    y[0] = x[PSI] - HALF_PI
    y[1] = x[PHI]


# --------------------------------------------------------------------------------------------------
# Python-level helpers
# --------------------------------------------------------------------------------------------------
@njit
def _rhs_jit(t, x, u, p, dtq, out):
    rhs_into(t, x, u, p, dtq, out)


def rhs(t: float, x: np.ndarray, u: np.ndarray, p: KernelParams, dtq: np.ndarray | None = None) -> np.ndarray:
    """Pure form ``rhs(t, x, u, p) -> xdot`` (allocates; for analysis and scipy)."""
    out = np.empty(NX)
    d = np.zeros(2) if dtq is None else np.asarray(dtq, dtype=np.float64)
    _rhs_jit(float(t), np.asarray(x, dtype=np.float64), np.asarray(u, dtype=np.float64), p, d, out)
    return out


def energy(x: np.ndarray, p: KernelParams) -> np.ndarray:
    """Mechanical energy E = a_psi psi'^2/2 + a_phi(psi) phi'^2/2 - tau_g cos psi [J] (vectorised over rows)."""
    x = np.atleast_2d(x)
    psi, dpsi, dphi = x[:, PSI], x[:, DPSI], x[:, DPHI]
    a_phi = p.a_psi * np.sin(psi) if p.sin_inertia > 0.5 else np.full_like(psi, p.a_phi)
    return 0.5 * p.a_psi * dpsi**2 + 0.5 * a_phi * dphi**2 - p.tau_g * np.cos(psi)


def _inverse_prop(tau: float, a: float, b: float, signed: bool) -> float:
    if tau < 0.0 and not signed:
        return tau / b if b > 0.0 else 0.0
    mag = abs(tau)
    w = mag / b if a <= 0.0 else (-b + math.sqrt(b * b + 4.0 * a * mag)) / (2.0 * a)
    return w if tau >= 0.0 else -w


def trim(p: CE150Params, psi_table: float, phi: float = 0.0, u3: float = 0.0,
         path: str = "initial.psi_deg") -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Rest equilibrium at Table I elevation ``psi_table`` [rad]: state x0 (NX,) and inputs u0 (3,) [MU].

    tau1(u1) = (tau_g - K_b u3) sin psi (psi from the vertical); tau2(u2) = K u1 (tau_r at steady state).
    ConfigError naming ``path`` when u1 falls outside its range.
    """
    psi = psi_table + HALF_PI
    need = (p.tau_g - p.K_b * u3) * math.sin(psi)
    u1 = _inverse_prop(need, p.a1, p.b1, False)
    if not (p.u1_min <= u1 <= p.u1_max):
        raise ConfigError(
            f"{path} = {math.degrees(psi_table):g} deg cannot be trimmed: needs u1 = {u1:.3f} MU, "
            f"outside [{p.u1_min:g}, {p.u1_max:g}]"
        )
    u2 = _inverse_prop(p.K * u1, p.a2, p.b2, True)
    x = rest(p, psi_table, phi, u3)
    x[W1A] = x[W1] = x[ZR] = u1
    x[W2A] = x[W2] = u2
    return x, np.array([u1, u2, u3])


def settle_motors(p: CE150Params, u: np.ndarray, x: np.ndarray) -> None:
    """Motor states of ``x`` settled at constant inputs ``u`` (clipped): both lags at u1, u2; reaction filter at u1."""
    u1, u2 = min(max(u[0], p.u1_min), p.u1_max), min(max(u[1], p.u2_min), p.u2_max)
    x[W1A] = x[W1] = x[ZR] = u1
    x[W2A] = x[W2] = u2


def rest(p: CE150Params, psi_table: float, phi: float = 0.0, u3: float = 0.0) -> np.ndarray:
    """State at rest with the motors stopped and the ballast at ``u3``."""
    x = np.zeros(NX)
    x[PSI] = psi_table + HALF_PI
    x[PHI] = phi
    x[XB] = u3
    return x


def torques(p: CE150Params, t: np.ndarray, X: np.ndarray, U: np.ndarray, DT: np.ndarray) -> np.ndarray:
    """(N, 10) named torques (TORQUE_NAMES) at logged rows, vectorised (the kernel's expressions)."""
    kp = kernel_params(p)
    psi, dphi, w1, w2 = X[:, PSI], X[:, DPHI], X[:, W1], X[:, W2]
    u1 = np.clip(U[:, 0], kp.u1_min, kp.u1_max)
    s, c = np.sin(psi), np.cos(psi)
    ratio = kp.Tz / kp.Tp
    if kp.sin_inertia > 0.5:
        a_phi, da_phi = kp.a_psi * s, kp.a_psi * c
    else:
        a_phi, da_phi = np.full_like(psi, kp.a_phi), np.zeros_like(psi)
    tau_cf = 0.5 * da_phi * dphi**2 if kp.lagrangian_cf > 0.5 else kp.m_l * dphi**2 * s * c
    return np.column_stack([
        kp.a1 * w1 * np.abs(w1) + kp.b1 * w1,
        kp.a2 * w2 * np.abs(w2) + kp.b2 * w2,
        kp.K * (ratio * u1 + (1.0 - ratio) * X[:, ZR]),
        tau_cf,
        kp.k_G * dphi * w1 * c,
        kp.K_b * X[:, XB] * s,
        DT[:, 0],
        DT[:, 1],
        a_phi,
        da_phi,
    ])  # fmt: skip


def nominal(p: CE150Params) -> NominalModel:
    """The controllers' prior from the nominal CE 150 parameters (a_phi at the horizontal for 'sin')."""
    a_phi = p.a_psi if p.inertia_model == "sin" else p.a_phi
    return NominalModel(
        profile="ce150",
        inertia=(p.a_psi, a_phi),
        prop_a=(p.a1, p.a2),
        prop_b=(p.b1, p.b2),
        prop_signed=(False, True),
        motor_order=(2, 2),
        motor_T=(p.T1, p.T2),
        motor_gain=(1.0, 1.0),
        u_min=(p.u1_min, p.u2_min, p.u3_min),
        u_max=(p.u1_max, p.u2_max, p.u3_max),
        y_min=(math.radians(p.psi_min_deg), math.radians(p.phi_min_deg)),
        y_max=(math.radians(p.psi_max_deg), math.radians(p.phi_max_deg)),
        tau_g=p.tau_g,
        gravity_offset=HALF_PI,
        viscous=(p.B_psi, p.B_phi),
        coulomb=(p.C_psi, p.C_phi),
        reaction_K=p.K,
        reaction_Tz=p.Tz,
        reaction_Tp=p.Tp,
        reaction_from_rotor=False,
        gyro=p.k_G,
        ballast_gain=p.K_b,
        gyro_from_torque=False,
        centrifugal=p.m_l if p.centrifugal == "paper" else 0.0,  # the lagrangian form is left to the RIC term
        v_coulomb=p.v_coulomb,
        extra={"m_l": p.m_l, "T_b": p.T_b},
    )


def _bounds(p: CE150Params) -> np.ndarray:
    b = np.full(NX, np.inf)
    b[DPSI] = b[DPHI] = MAX_RATE
    b[W1] = b[W2] = MAX_MOTOR
    return b


def _user_angles(X: np.ndarray) -> np.ndarray:
    return np.column_stack([X[:, PSI] - HALF_PI, X[:, PHI]])


PERTURBABLE = (
    "a_psi", "B_psi", "C_psi", "tau_g", "m_l", "k_G", "a_phi", "B_phi", "C_phi", "T1", "a1", "b1", "T2",
    "a2", "b2", "K", "Tz", "Tp", "K_b", "T_b",
)  # fmt: skip

# Named worst case: sign of each relative deviation of the true plant from the nominal model. Lighter bodies
# (the nominal a_n overestimates -> higher loop gain), slower motors (more phase lag), less viscous damping,
# more Coulomb friction and coupling, a weaker tail.
WORST_CASE_SIGNS = {
    "a_psi": -1, "a_phi": -1, "T1": +1, "T2": +1, "B_psi": -1, "B_phi": -1, "C_psi": +1, "C_phi": +1,
    "k_G": +1, "m_l": +1, "K": +1, "a2": -1, "b2": -1, "Tz": +1, "Tp": -1, "tau_g": +1, "a1": -1, "b1": -1,
    "K_b": +1, "T_b": +1,
}  # fmt: skip


def _axis_inertias(p: CE150Params, psi: float) -> tuple[float, float]:
    """(a_psi, a_phi) at user elevation psi; the "sin" model's a_phi is a_psi sin(psi_table + pi/2)."""
    return p.a_psi, (p.a_psi * math.cos(psi) if p.inertia_model == "sin" else p.a_phi)


PROFILE = PlantProfile(
    name="ce150",
    summary="Humusoft CE 150 helicopter (paper (39)-(49), S1 parameters)",
    params_type=CE150Params,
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
    input_limits=lambda p: ((p.u1_min, p.u1_max), (p.u2_min, p.u2_max), (p.u3_min, p.u3_max)),
    perturbable=PERTURBABLE,
    default_uncertain=("a_psi", "a_phi", "B_psi", "B_phi", "C_psi", "C_phi", "k_G", "m_l", "K", "T1", "T2", "a2", "b2"),
    worst_case_signs=WORST_CASE_SIGNS,
    vertex_parameters=("a_psi", "B_psi", "a_phi", "B_phi", "T1", "T2", "K"),
    has_ballast=True,
    docs="docs/model.md",
    coulomb_fields=("C_psi", "C_phi"),
    display_name="CE 150 helicopter twin",
    ident_plan_module="ricsmc.plants.ce150_plan",
    settle_motors=settle_motors,
    axis_inertias=_axis_inertias,
    torque_scale=lambda p: (p.tau1(p.u1_max), p.tau2(p.u2_max)),
    vertex_targets_measured=True,
    paper_study={  # Figs. 8-9 on paper-sim, Figs. 10-12 on paper-ballast-robust
        "name": "ce150", "configs": "paper", "scenarios": ("paper-sim", "paper-ballast", "paper-ballast-robust"),
        "ensembles": ("paper-sim", "paper-ballast-robust"), "sim": "paper-sim", "ballast": "paper-ballast-robust",
        "loop_psi_deg": (-30.0, 0.0, 30.0),
        "notes": ("paper-ballast runs the ballast test on the nominal plant (the controllers' own model), as the "
                  "paper's Figs. 10-12 cannot (they come from the real rig); the verdicts use paper-ballast-robust "
                  "(30 % uncertainty drawn per seed, wind).",),
    },
)  # fmt: skip
