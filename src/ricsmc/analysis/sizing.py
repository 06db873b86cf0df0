"""The boundary-layer sizing rule of a scenario and controller (issue 14; docs/control_law.md).

Per axis the lumped uncertainty bound D of :func:`ricsmc.synthesis.design.lumped_uncertainty_bound` is evaluated
on the scenario as it will run:

* the peak reference rate and acceleration, from the scenario's own (shaped and prefiltered) references over
  its whole duration;
* the relative error ``uncertainty.level`` of the nominal viscous and Coulomb friction, inertia and reaction
  torque (the reaction torque at full main-rotor input, on the azimuth);
* the external torques: the wind gust's largest torque c v_amp^2 (|v| <= v_amp), the largest torque step,
  and on the elevation the ballast move K_b |target - initial| (the start's ballast torque is trimmed).

It is compared with what the law opposes at the edge of its layer, (eta2 + eta1 Phi)/(1 - k),
eta_j = a_n lambda_j (:func:`ricsmc.synthesis.design.boundary_layer_cover`). Laws without both a RIC gain and a
boundary layer (``lambda1``, ``boundary_layer``) have no such rule and are refused with a clear error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._config import ConfigError
from ..scenario import Scenario
from ..synthesis.design import boundary_layer_cover, lumped_uncertainty_bound
from ..synthesis.reference import ReferenceStream

__all__ = ["AxisSizing", "boundary_layer_sizing", "reference_extremes"]

AXES = ("psi", "phi")


@dataclass(frozen=True)
class AxisSizing:
    """The sizing rule of one axis: the bound D, its parts, and the law's cover (eta2 + eta1 Phi)/(1 - k)."""

    axis: str
    bound: float  # N*m, D
    parts: dict[str, float]  # N*m: disturbance, friction, inertia, reaction (each with the level applied)
    cover: float  # N*m
    rate_max: float  # rad/s, peak reference rate
    accel_max: float  # rad/s^2, peak reference acceleration

    @property
    def margin(self) -> float:
        """cover / bound (>= 1: the rule holds)."""
        return math.inf if self.bound == 0.0 else self.cover / self.bound

    @property
    def holds(self) -> bool:
        return self.cover >= self.bound


def reference_extremes(sc: Scenario) -> tuple[tuple[float, float], tuple[float, float]]:
    """((max |dq_ref|, max |ddq_ref|) of psi, of phi) over the scenario's duration [rad/s, rad/s^2]."""
    (plo, phi), (alo, ahi) = sc.profile.output_limits_deg(sc.plant)
    t = np.arange(sc.n_periods) * sc.Ts
    out = []
    for ax, q0, lo, hi in (("psi", sc.initial.psi_deg, plo, phi), ("phi", sc.initial.phi_deg, alo, ahi)):
        r = ReferenceStream(getattr(sc.reference, ax), sc.Ts, math.radians(q0), lo, hi, f"reference.{ax}").chunk(t)
        out.append((float(np.max(np.abs(r[:, 1]))), float(np.max(np.abs(r[:, 2])))))
    return out[0], out[1]


def _disturbances(sc: Scenario) -> tuple[float, float]:
    """Largest external torque on each axis [N*m]: wind, torque steps and (elevation) the ballast move."""
    d = [0.0, 0.0]
    w = sc.wind
    if w.enabled:
        d[0] += w.c_psi * w.v_amp**2
        d[1] += w.c_phi * w.v_amp**2
    steps = sc.torque_steps
    for i, key in enumerate(AXES):
        vals = getattr(steps, key)
        if vals:
            d[i] += max(abs(v) for v in vals)
    nom = sc.profile.nominal(sc.plant)
    b = sc.ballast
    if b.move_time >= 0.0 and nom.ballast_gain:
        d[0] += abs(nom.ballast_gain * (b.target - b.initial))
    return d[0], d[1]


def boundary_layer_sizing(sc: Scenario, controller: str | None = None) -> tuple[AxisSizing, AxisSizing]:
    """The sizing rule of ``controller`` (default: the scenario's) on ``sc``, per axis (see the module)."""
    name = controller or sc.controller
    cfg = sc.controller_config(name)
    for key in ("lambda1", "lambda2", "boundary_layer"):
        if not hasattr(cfg, key):
            raise ConfigError(f"controllers.{name}: the sizing rule needs a law with lambda1, lambda2 and "
                              f"boundary_layer (an I-SMC with a RIC term); kind {cfg.kind!r} has no {key}")  # fmt: skip
    nom = sc.profile.nominal(sc.plant)
    level = sc.uncertainty.level if sc.uncertainty.mode != "none" else 0.0
    extremes = reference_extremes(sc)
    dist = _disturbances(sc)
    react_in = nom.motor_gain[0] * nom.u_max[0] if nom.reaction_from_rotor else nom.u_max[0]
    k = float(getattr(cfg, "k", 0.0))
    rows = []
    for i, ax in enumerate(AXES):
        a_n = nom.inertia[i]
        rate, acc = extremes[i]
        reaction = abs(nom.reaction_K) * react_in if i == 1 else 0.0
        bound = lumped_uncertainty_bound(inertia=a_n, viscous=nom.viscous[i], coulomb=nom.coulomb[i], level=level,
                                         rate_max=rate, accel_max=acc, disturbance_max=dist[i],
                                         reaction_max=reaction)  # fmt: skip
        parts = {"disturbance": dist[i], "friction": level * (nom.viscous[i] * rate + nom.coulomb[i]),
                 "inertia": level * a_n * acc, "reaction": level * reaction}  # fmt: skip
        cover = boundary_layer_cover(a_n * cfg.lambda1[i], a_n * cfg.lambda2[i], cfg.boundary_layer[i], k)
        rows.append(AxisSizing(ax, bound, parts, cover, rate, acc))
    return rows[0], rows[1]
