"""Linearisation of a plant profile's kernel about a trimmed rest point: ``linearize(plant, (psi, phi))``.

The model linearised is the one the twin integrates: the profile's numba ``rhs_into``, called through the
generated kernel module (:func:`ricsmc._jit.kernel_module`, wrapper ``rhs_py``). With z = (x, u) the
Jacobian column of variable j is the central difference

    D_h[:, j] = (f(z + h_j e_j) - f(z - h_j e_j)) / (2 h_j),    h_j = rel_step * max(1, |z_j|)

whose error is h_j^2 |f'''| / 6 + O(eps |f| / h_j). It is evaluated at h_j and h_j / 2 and extrapolated
(Richardson): J = (4 D_{h/2} - D_h) / 3, of order h^4. The error estimate reported is |D_h - D_{h/2}|
(about 3/4 of the truncation error of D_h, 3 times that of D_{h/2}), a conservative bound for J while the
rounding error (~ eps |f| / h, ~1e-9 at the default step) stays below it. Where f is not twice differentiable
(the rotor curves a w|w| + b w at w = 0: the TRMS hanging at rest) the differences converge at first order,
D_h = b + a h, and the estimate a h / 2 still bounds the error a h / 3 of J. An input step never crosses the
input limits the kernel clips to. With ``coulomb=True`` the rate steps (1e-6 rad/s) stay far inside the
smoothing width v_coulomb (5e-3 rad/s), so the slope C / v_coulomb is resolved.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._config import ConfigError
from ._jit import plant_kernels
from .plants import get_profile, params_of

__all__ = ["linearize", "LinearizationInfo", "DEFAULT_REL_STEP"]

DEFAULT_REL_STEP = 1e-6  # h_j / max(1, |z_j|)


@dataclass(frozen=True)
class LinearizationInfo:
    """How a linear model was obtained (attribute ``linearization`` of the returned system)."""

    profile: str
    x0: np.ndarray  # (NX,) trimmed state, kernel frame
    u0: np.ndarray  # (3,) trim inputs
    y0: np.ndarray  # (2,) user-frame angles [rad]
    steps: np.ndarray  # (NX + n_in,) the step h_j of each variable (the second evaluation uses h_j / 2)
    error_A: np.ndarray  # (NX, NX) |D_h - D_{h/2}| of A
    error_B: np.ndarray  # (NX, n_in) |D_h - D_{h/2}| of B
    coulomb: bool
    residual: np.ndarray  # (NX,) dx/dt at the trim (zero up to rounding)
    method: str = "central differences at h and h/2, Richardson-extrapolated"

    @property
    def max_error(self) -> float:
        """Largest entry of the error estimate over A and B (absolute, in the units of each entry)."""
        return float(max(self.error_A.max(initial=0.0), self.error_B.max(initial=0.0)))


def _params(plant: Any) -> Any:
    """The nominal parameter record of ``plant`` (:func:`ricsmc.plants.params_of`)."""
    return params_of(plant)


def _operating_point(op: Any) -> tuple[float, float, float]:
    if isinstance(op, Mapping):
        unknown = sorted(set(op) - {"psi", "phi", "u3"})
        if unknown:
            raise ConfigError(f"unknown key {unknown[0]!r} in operating_point; allowed keys: phi, psi, u3")
        vals = (op.get("psi", 0.0), op.get("phi", 0.0), op.get("u3", 0.0))
    elif isinstance(op, Sequence) and not isinstance(op, str) and len(op) in (2, 3):
        vals = (op[0], op[1], op[2] if len(op) == 3 else 0.0)
    else:
        raise ConfigError(f"operating_point must be (psi, phi[, u3]) or a table with psi, phi, u3; got {op!r}"[:300])
    out = []
    for name, v in zip(("psi", "phi", "u3"), vals, strict=True):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"operating_point.{name} must be a finite number, got {v!r}")
        out.append(float(v))
    return out[0], out[1], out[2]


def _check_range(prof: Any, p: Any, psi: float, phi: float, u3: float) -> None:
    (plo, phi_hi), (alo, ahi) = prof.output_limits_deg(p)
    for name, v, lo, hi in (("psi", psi, plo, phi_hi), ("phi", phi, alo, ahi)):
        if not math.radians(lo) <= v <= math.radians(hi):
            raise ConfigError(
                f"operating_point.{name} must be in [{math.radians(lo):.6g}, {math.radians(hi):.6g}] rad "
                f"([{lo:g}, {hi:g}] deg, the output range of profile {prof.name}), got {v:.6g} rad "
                f"({math.degrees(v):.6g} deg)"
            )
    (u3lo, u3hi) = prof.input_limits(p)[2]
    if not u3lo <= u3 <= u3hi:
        raise ConfigError(f"operating_point.u3 must be in [{u3lo:g}, {u3hi:g}] (profile {prof.name}), got {u3:g}")


def linearize(
    plant: Any,
    operating_point: Any,
    *,
    coulomb: bool = False,
    disturbance_inputs: bool = False,
    rel_step: float = DEFAULT_REL_STEP,
    return_info: bool = False,
) -> Any:
    """Linear model of the plant kernel about the rest equilibrium at user-frame angles (psi, phi).

    The profile's ``trim`` gives x0, u0 with f(x0, u0) = 0; then, in deviations from (x0, u0, y0)::

        dx/dt = A dx + B du,   dy = C dx,   A = df/dx,  B = df/d(u1, u2[, d_psi, d_phi]),  C = dy/dx

    A and B are central differences of the kernel ``rhs_into`` (the function the twin integrates) at steps
    h_j and h_j/2, h_j = ``rel_step`` max(1, |z_j|) (module docstring), Richardson-extrapolated to O(h^4);
    the estimate of the error, |D_h - D_{h/2}| entry by entry, is in ``sys.linearization``
    (:class:`LinearizationInfo`). C maps the state to the two user-frame angles (an affine map: its
    differences are exact).

    Parameters
    ----------
    plant : profile parameter record (CE150Params, TRMSParams) or Scenario
        A Scenario contributes its nominal plant ``sc.plant``.
    operating_point : (psi, phi[, u3]) or mapping with keys psi, phi, u3
        User-frame angles [rad] at rest (CE 150: Table I elevation, 0 = horizontal) and the CE 150 ballast u3.
    coulomb : bool, optional
        False (default): linearise with the Coulomb amplitudes (the profile's ``coulomb_fields``) set to 0.
        The smoothed sgn, C tanh(v / v_coulomb), has slope C / v_coulomb at v = 0: an artefact of the smoothing
        width (5 mrad/s) that would appear as a large viscous term. True keeps it.
    disturbance_inputs : bool, optional
        Append the external torques (d_psi, d_phi) [N*m] as inputs 3 and 4.
    rel_step : float, optional
        Relative step of the differences, in (0, 0.1].
    return_info : bool, optional
        Also return the :class:`LinearizationInfo` (the same object as ``sys.linearization``).

    Returns
    -------
    control.StateSpace
        States named after the profile's state names, inputs "u1", "u2" (and "d_psi", "d_phi"), outputs
        "psi", "phi"; D = 0. With ``return_info``, the tuple (sys, info).

    Raises
    ------
    ConfigError
        An angle outside the output range, an untrimmable point or a trim input on its limit; the message names
        the field and the allowed range.
    RuntimeError
        The profile's ``trim`` is not an equilibrium of its kernel (a profile bug).
    """
    p = _params(plant)
    prof = get_profile(p.profile)
    if not (isinstance(rel_step, (int, float)) and 0.0 < rel_step <= 0.1):
        raise ConfigError(f"rel_step must be in (0, 0.1], got {rel_step!r}")
    psi, phi, u3 = _operating_point(operating_point)
    if not prof.has_ballast and u3 != 0.0:
        raise ConfigError(f"operating_point.u3 must be 0 for profile {prof.name} (no third input), got {u3:g}")
    _check_range(prof, p, psi, phi, u3)
    if not coulomb and prof.coulomb_fields:
        p = dataclasses.replace(p, **{f: 0.0 for f in prof.coulomb_fields})
    x0, u0 = prof.trim(p, psi, phi, u3, path="operating_point.psi")
    nx = prof.nx
    n_in = 4 if disturbance_inputs else 2
    z0 = np.concatenate([x0, u0[:2], np.zeros(2)])[: nx + n_in]
    steps = _steps(prof, p, z0, u0, rel_step, psi)
    residual, J, err = _differences(prof, p, z0, u0, steps, disturbance_inputs, psi)
    A, B = J[:, :nx], J[:, nx:]
    y0 = prof.user_angles(x0[None, :])[0]
    C = _output_map(prof, x0)
    inputs = ["u1", "u2", "d_psi", "d_phi"][:n_in]
    import control as ct  # python-control: 1.7 s to import, so only when a model is built

    sys = ct.ss(A, B, C, np.zeros((2, n_in)), states=list(prof.state_names), inputs=inputs,
                outputs=["psi", "phi"], name=prof.name)  # fmt: skip
    info = LinearizationInfo(prof.name, x0, u0, y0, steps, err[:, :nx], err[:, nx:], coulomb, residual)
    sys.linearization = info
    return (sys, info) if return_info else sys


def _steps(prof: Any, p: Any, z0: np.ndarray, u0: np.ndarray, rel_step: float, psi: float) -> np.ndarray:
    """Difference steps h_j = rel_step max(1, |z_j|); an input's step stays within its limits (ConfigError when
    the trim input is at or beyond a limit: the kernel's clipping has no derivative there)."""
    nx = prof.nx
    (u1lo, u1hi), (u2lo, u2hi), _ = prof.input_limits(p)
    steps = rel_step * np.maximum(1.0, np.abs(z0))
    for k, (name, lo, hi) in enumerate((("u1", u1lo, u1hi), ("u2", u2lo, u2hi))):
        room = min(u0[k] - lo, hi - u0[k])
        if room <= 0.0:
            raise ConfigError(
                f"operating_point.psi = {math.degrees(psi):g} deg puts {name} = {u0[k]:g} at or beyond its limits "
                f"[{lo:g}, {hi:g}]: the kernel's clipping has no derivative there"
            )
        steps[nx + k] = min(steps[nx + k], room)
    return steps


def _differences(prof: Any, p: Any, z0: np.ndarray, u0: np.ndarray, steps: np.ndarray, disturbance_inputs: bool,
                 psi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """f(z0), the Richardson-extrapolated Jacobian (4 D_{h/2} - D_h)/3 of the kernel ``rhs_into`` in
    z = (x, u1, u2[, d_psi, d_phi]) and the error estimate |D_h - D_{h/2}|; RuntimeError when the trim is not an
    equilibrium of the kernel."""
    kp = prof.pack(p)
    rhs = plant_kernels(prof.kernel_module).rhs_py
    nx = prof.nx

    def f(z: np.ndarray) -> np.ndarray:
        out = np.empty(nx)
        u = np.array([z[nx], z[nx + 1], u0[2]])
        d = z[nx + 2 : nx + 4] if disturbance_inputs else np.zeros(2)
        rhs(0.0, np.ascontiguousarray(z[:nx]), u, kp, np.ascontiguousarray(d), out)
        return out

    def jac(h: np.ndarray) -> np.ndarray:
        J = np.empty((nx, z0.size))
        for j in range(z0.size):
            zp, zm = z0.copy(), z0.copy()
            zp[j] += h[j]
            zm[j] -= h[j]
            J[:, j] = (f(zp) - f(zm)) / (2.0 * h[j])
        return J

    residual = f(z0)
    if np.abs(residual).max() > 1e-9 * (1.0 + np.abs(jac(steps)).max()):
        raise RuntimeError(
            f"profile {prof.name}: its trim at psi = {psi:g} rad is not an equilibrium of its kernel "
            f"(max |dx/dt| = {np.abs(residual).max():.3g}); trim and rhs_into disagree"
        )
    D1, D2 = jac(steps), jac(0.5 * steps)
    return residual, (4.0 * D2 - D1) / 3.0, np.abs(D1 - D2)


def _output_map(prof: Any, x0: np.ndarray) -> np.ndarray:
    """C = d(user angles)/dx: central differences of an affine map, exact."""
    nx = prof.nx
    C = np.empty((2, nx))
    for j in range(nx):
        e = np.zeros(nx)
        e[j] = 1.0
        C[:, j] = (prof.user_angles((x0 + e)[None, :])[0] - prof.user_angles((x0 - e)[None, :])[0]) / 2.0
    return C
