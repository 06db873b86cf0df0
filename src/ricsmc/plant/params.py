"""CE 150 parameters: typed, frozen, with units, bounds and sources.

Defaults are the S1 values of ``shared/ce150/model_facts.md`` (Humusoft educational manual, via a
public Brno student project). Fields flagged ``estimate=True`` have no public source; they are
engineering estimates and must be treated as configuration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from .._config import ConfigError, param

__all__ = ["CE150Params", "WindParams", "KernelParams", "kernel_params", "G"]

G = 9.81  # m/s^2


@dataclass(frozen=True)
class CE150Params:
    """Physical parameters of the Humosoft CE 150 (TOML table ``[plant]``)."""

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
        """Cross-field checks (ordered limits)."""
        for lo, hi in (("u1_min", "u1_max"), ("u2_min", "u2_max"), ("u3_min", "u3_max")):
            if getattr(self, lo) >= getattr(self, hi):
                raise ConfigError(f"{path}.{lo} must be < {path}.{hi}, got {getattr(self, lo)} >= {getattr(self, hi)}")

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


@dataclass(frozen=True)
class WindParams:
    """Wind gust torque model (TOML table ``[wind]``).

    v(t) = v_amp * (share_hf * sin(w_hf t) + (1 - share_hf) * sin(w_lf t))  [m/s], for t >= t_on;
    tau_wind,psi = c_psi * v|v|, tau_wind,phi = c_phi * v|v| (quadratic drag torque). The paper gives
    only "10 m/s, sinusoids at 50 rad/s and 0.5 rad/s"; the coefficients are estimates.
    """

    enabled: bool = param(False, doc="apply the gust torque")
    v_amp: float = param(10.0, "m/s", 0.0, 50.0, "gust speed amplitude (paper: 10 m/s)")
    w_hf: float = param(50.0, "rad/s", 0.0, 1000.0, "high-frequency component (paper)")
    w_lf: float = param(0.5, "rad/s", 0.0, 100.0, "low-frequency component (paper)")
    share_hf: float = param(0.5, "", 0.0, 1.0, "weight of the high-frequency sinusoid")
    c_psi: float = param(2e-5, "N*m*s^2/m^2", 0.0, 1e-3, "elevation drag coefficient", estimate=True)
    c_phi: float = param(1e-5, "N*m*s^2/m^2", 0.0, 1e-3, "azimuth drag coefficient", estimate=True)
    t_on: float = param(0.0, "s", 0.0, 1e6, "gust start time")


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
    wind_on: float
    v_amp: float
    w_hf: float
    w_lf: float
    share_hf: float
    c_w_psi: float
    c_w_phi: float
    t_wind_on: float


def kernel_params(p: CE150Params, wind: WindParams | None = None) -> KernelParams:
    """Pack validated records into the kernel's flat float tuple."""
    w = wind or WindParams()
    half = math.pi / 2.0
    return KernelParams(
        p.a_psi, p.B_psi, p.C_psi, p.tau_g, p.m_l, p.k_G, p.a_phi,
        1.0 if p.inertia_model == "sin" else 0.0,
        1.0 if p.centrifugal == "lagrangian" else 0.0,
        p.B_phi, p.C_phi, p.v_coulomb, p.T1, p.a1, p.b1, p.T2, p.a2, p.b2, p.K, p.Tz, p.Tp, p.K_b, p.T_b,
        math.radians(p.psi_min_deg) + half, math.radians(p.psi_max_deg) + half,
        math.radians(p.phi_min_deg), math.radians(p.phi_max_deg),
        p.restitution, p.u1_min, p.u1_max, p.u2_min, p.u2_max, p.u3_min, p.u3_max,
        1.0 if w.enabled else 0.0, w.v_amp, w.w_hf, w.w_lf, w.share_hf, w.c_psi, w.c_phi, w.t_on,
    )  # fmt: skip
