"""The plant-profile contract: what a rig module provides, and the nominal model laws design on.

A plant profile is one module (``ricsmc.plants.<name>``) that owns

* a frozen parameter record (TOML table ``[plant]`` with ``profile = "<name>"``),
* numba kernels with the contract below, bound into the compiled loop by :mod:`ricsmc._jit`,
* Python-level helpers: packing, equilibria, the nominal model for laws, vectorised torques for logs,

and exports one :class:`PlantProfile` named ``PROFILE``. :mod:`ricsmc.plants` lists them in one table.

Kernel contract (``x`` state (NX,), ``u`` raw commands (3,) [MU], ``p`` packed params, ``dtq`` external
torques on the elevation and azimuth axes (2,) [N*m], all float64)::

    rhs_into(t, x, u, p, dtq, out)   # out <- dx/dt; the kernel applies its own input limits
    apply_stops(x, p) -> int         # project onto the mechanical stops; 1 if touched
    measure(x, y)                    # y <- true angles in the user frame (2,) [rad]

Angles seen by users, references, laws and logs are in each profile's *user frame* (for the CE 150 the
Table I angle, 0 = horizontal); the kernel may use another (the CE 150 measures psi from the vertical).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["PlantProfile", "NominalModel", "Pair"]

Pair = tuple[float, float]


def pack_by_name(record_type: Any, params: Any, derived: Mapping[str, float]) -> Any:
    """The kernel's flat float record ``record_type`` (a NamedTuple) filled by field name: ``derived[name]`` when
    given, else ``params.<name>`` as a float. The record's declaration is the one source of its layout, so
    reordering its fields cannot misplace a value. ValueError when a derived name is not a field, or a field is
    neither derived nor an attribute of ``params``."""
    fields = record_type._fields
    extra = sorted(set(derived) - set(fields))
    if extra:
        raise ValueError(f"{record_type.__name__}: derived values {extra} are not fields of the kernel record")
    missing = [f for f in fields if f not in derived and not hasattr(params, f)]
    if missing:
        raise ValueError(f"{record_type.__name__}: fields {missing} are neither derived nor parameters")
    return record_type(**{f: float(derived[f]) if f in derived else float(getattr(params, f)) for f in fields})


@dataclass(frozen=True)
class NominalModel:
    """The controllers' prior: the nominal two-axis rotorcraft model shared by the CE 150 and the TRMS.

    Per axis i (0 elevation, 1 azimuth) in the user frame::

        inertia_i q_i'' = prop_i(w_i) - viscous_i q_i' - coulomb_i sgn(q_i') - gravity_i(q) - coupling_i + d_i
        prop_i(w) = prop_a_i w|w| + prop_b_i w                    (main rotor one-directional: w >= 0)
        w_i = motor_gain_i / (motor_T_i s + 1)^motor_order_i u_i
        gravity_0(q) = tau_g sin(q_0 + gravity_offset),  gravity_1 = 0
        coupling_1 = reaction torque K (Tz s + 1)/(Tp s + 1) r,  r = u_1 (CE 150) or w_1 (TRMS)

    ``inertia[1]`` is the azimuth inertia at the user-frame horizontal (the operating point of the design).
    """

    profile: str
    inertia: Pair  # kg*m^2
    prop_a: Pair  # N*m/MU^2
    prop_b: Pair  # N*m/MU
    prop_signed: tuple[bool, bool]  # False: one-directional rotor (w >= 0)
    motor_order: tuple[int, int]  # 1 or 2 identical lags; 0 = ideal actuator (w = gain u within the period)
    motor_T: Pair  # s
    motor_gain: Pair  # static gain MU -> rotor speed variable
    u_min: tuple[float, float, float]  # MU (u1, u2, u3)
    u_max: tuple[float, float, float]  # MU
    y_min: Pair  # rad, user frame
    y_max: Pair  # rad, user frame
    tau_g: float  # N*m, gravity torque amplitude
    gravity_offset: float  # rad: gravity angle = user angle + offset
    viscous: Pair  # N*m*s/rad
    coulomb: Pair  # N*m
    reaction_K: float  # N*m per MU of the reaction input
    reaction_Tz: float  # s
    reaction_Tp: float  # s
    reaction_from_rotor: bool  # False: driven by u1 (CE 150 (49)); True: by the rotor variable w1 (TRMS)
    gyro: float  # gyroscopic coefficient: torque gyro * w1 * phi' * cos(psi) (CE 150), or gyro * tau1 * ... (TRMS)
    ballast_gain: float = 0.0  # N*m per MU of ballast stroke (CE 150 only)
    gyro_from_torque: bool = False  # True: the gyroscopic torque scales with the rotor torque (TRMS), not speed
    centrifugal: float = 0.0  # c of the centrifugal torque c phi'^2 sin(psi) cos(psi) on the elevation [kg*m]
    v_coulomb: float = 5e-3  # rad/s, width of the smoothed Coulomb sign tanh(v / v_coulomb)
    extra: dict[str, float] = field(default_factory=dict)  # profile-specific nominal values

    def gravity(self, q: float) -> float:
        """Gravity torque on the elevation at user angle ``q`` [rad]: tau_g sin(q + offset) [N*m]."""
        return self.tau_g * math.sin(q + self.gravity_offset)

    def prop(self, i: int, w: float) -> float:
        """Rotor torque of axis ``i`` at rotor variable ``w``: a w|w| + b w [N*m]."""
        return self.prop_a[i] * w * abs(w) + self.prop_b[i] * w

    def inverse_prop(self, i: int, tau: float) -> float:
        """Rotor variable giving torque ``tau`` on the static curve (linear below zero for a one-way rotor)."""
        a, b = self.prop_a[i], self.prop_b[i]
        if tau < 0.0 and not self.prop_signed[i]:
            return tau / b if b > 0.0 else 0.0
        mag = abs(tau)
        w = mag / b if a <= 0.0 else (-b + math.sqrt(b * b + 4.0 * a * mag)) / (2.0 * a)
        return w if tau >= 0.0 else -w


@dataclass(frozen=True)
class PlantProfile:
    """Registry entry of a plant profile (see the module docstring for the kernel contract)."""

    name: str
    summary: str
    params_type: type  # frozen config record of [plant]
    kernel_module: str  # import path of the module with rhs_into, apply_stops, measure
    nx: int
    state_names: tuple[str, ...]
    torque_names: tuple[str, ...]
    pack: Callable[[Any], tuple[float, ...]]  # params record -> numba kernel params (NamedTuple of floats)
    state_bounds: Callable[[Any], np.ndarray]  # |x_i| beyond bound_i means the integration diverged
    trim: Callable[..., tuple[np.ndarray, np.ndarray]]  # (p, psi, phi, u3, path="initial.psi_deg") -> x0, u0
    rest: Callable[[Any, float, float, float], np.ndarray]  # (p, psi, phi, u3) -> x0, motors stopped
    nominal: Callable[[Any], NominalModel]
    user_angles: Callable[[np.ndarray], np.ndarray]  # (N, NX) states -> (N, 2) user-frame angles
    torques: Callable[[Any, np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]  # (p, t, X, U, DT)
    output_limits_deg: Callable[[Any], tuple[Pair, Pair]]  # user frame
    input_limits: Callable[[Any], tuple[Pair, Pair, Pair]]  # in input_unit
    perturbable: tuple[str, ...]
    default_uncertain: tuple[str, ...]
    worst_case_signs: dict[str, int]
    #: parameters whose +-level box is swept vertex by vertex by default (``ricsmc mc --design vertices``):
    #: the ones that set the loops' gain and phase (inertias, viscous friction, motor lags, reaction gain)
    vertex_parameters: tuple[str, ...] = ()
    has_ballast: bool = False
    input_unit: str = "MU"  # unit of the inputs u1..u3 and their limits (MU on the CE 150, V on the TRMS)
    docs: str = ""  # path of the profile's model documentation
    coulomb_fields: tuple[str, ...] = ()  # params fields of the Coulomb amplitudes (ricsmc.linearize zeroes them)
    display_name: str = ""  # the rig's name in titles (study sections, reports)
    #: identification (:mod:`ricsmc.ident`): the module exporting this rig's ``PLAN``
    #: (:class:`ricsmc.plants._plan.Plan`: standard experiments, stages, anchors); "" without one
    ident_plan_module: str = ""
    #: static identification: ``settle_motors(p, u, x)`` sets, in place, the motor and rotor states of ``x`` to
    #: their values settled at the constant inputs ``u`` (clipped to the input limits)
    settle_motors: Callable[[Any, np.ndarray, np.ndarray], None] | None = None
    #: ``axis_inertias(p, psi) -> (elevation, azimuth)`` [kg*m^2] at user elevation ``psi`` [rad]
    axis_inertias: Callable[[Any, float], tuple[float, float]] | None = None
    #: ``torque_scale(p) -> (tau1, tau2)`` [N*m]: each rotor's torque at its upper input limit (static residuals)
    torque_scale: Callable[[Any], tuple[float, float]] | None = None
    #: True: the vertex sweep judges the measured robustness targets (in band, HF, IAE: issue 14's numbers, set on
    #: this rig); False: only finished runs and stop contact are judged (report/vertices.py)
    vertex_targets_measured: bool = False
    #: the paper study's section of this rig, as plain data (keys of :class:`ricsmc.report.inputs.Section` but
    #: ``configs``: "paper" for the paper's configurations, "own" for the rig's own tuned or retuned pair); None:
    #: the rig has no section in ``ricsmc paper``
    paper_study: Mapping[str, Any] | None = None
