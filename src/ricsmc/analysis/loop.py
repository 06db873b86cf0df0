"""Loop margins of any registered law on a plant profile, from the same code the simulator runs.

The plant is linearised about a trimmed rest point by :func:`ricsmc.linearize` and discretised exactly for the
ZOH at Ts. The controller -- the law's ``step`` followed by the actuator stage -- is itself a nonlinear
discrete-time system z(k+1) = F(z(k), y(k)), u(k) = G(z(k), y(k)) with z its state (the law's state, the lead
states and the actuator feedback) and the reference held at the operating point; it is linearised by central
differences of the compiled functions about its equilibrium at that point. This needs no hand derivation for
any law, and it is exact for laws that are linear there. The switching term is not differentiable at
sigma = 0 (sgn) and is left out (lambda2 = 0), as in the paper's own linear analysis; with a boundary layer
it could be kept, but the default leaves it out for every law alike. Coulomb friction is left out of the plant
and of the controller's model (its smoothed sign has an artefact slope C / v_coulomb at rest).

The loop of axis i is broken at the plant input u_i with the other loop closed: L_i(z) = -w/v for v injected
at the plant's input i and w the controller's output i (the return ratio; negative feedback 1/(1 + L)).
Margins come from :func:`control.margin` on the discrete L_i, stability from the closed loop's eigenvalues.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import control as ct
import numpy as np
import scipy.linalg

from .._config import ConfigError
from .._jit import kernel_module
from ..actuator import actuator_params, actuator_state
from ..laws import DesignModel, get_law
from ..linearize import linearize
from ..scenario import Scenario

__all__ = ["LoopAnalysis", "loop_analysis"]


@dataclass
class LoopAnalysis:
    """Linear loops of one law at one operating point (see the module docstring)."""

    controller: str
    psi: float  # rad, user frame
    phi: float
    loops: tuple[Any, Any]  # discrete return ratios L_0 (elevation, at u1) and L_1 (azimuth, at u2)
    margins: tuple[dict[str, float], dict[str, float]]
    closed_loop_radius: float  # largest |eigenvalue| of the closed loop (< 1: stable)
    equilibrium_drift: float  # |z(k+1) - z(k)| of the controller at the operating point (0: an equilibrium)
    Ts: float

    @property
    def stable(self) -> bool:
        return self.closed_loop_radius < 1.0

    def bode(self, axis: int, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """|L(e^{j w Ts})| and its phase [deg] at frequencies ``omega`` [rad/s] below Nyquist."""
        resp = self.loops[axis](np.exp(1j * np.asarray(omega) * self.Ts))
        return np.abs(resp).ravel(), np.degrees(np.unwrap(np.angle(resp).ravel()))


def _c2d(a: np.ndarray, b: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = a * ts, b * ts
    e = scipy.linalg.expm(big)
    return e[:n, :n], e[:n, n:]


def _margins(L: Any, ts: float) -> dict[str, float]:
    """Phase margin at the last gain crossover and the gain margin at the first phase crossover above it.

    From the frequency response on a dense logarithmic grid up to 0.99 of the Nyquist frequency (crossings
    interpolated linearly in log frequency), the phase unwrapped from the lowest frequency. This is robust for
    loops with poles at z = 1 (integral action, the free azimuth), where control.margin's polynomial method
    gives up. PM is normalised to (-180, 180] deg; without a gain crossover it is NaN.
    """
    w = np.logspace(-3.0, math.log10(0.99 * math.pi / ts), 6000)
    resp = np.asarray(L(np.exp(1j * w * ts))).ravel()
    mag = np.abs(resp)
    ph = np.degrees(np.unwrap(np.angle(resp)))
    lm = np.log(np.maximum(mag, 1e-300))
    cross = np.flatnonzero((lm[:-1] > 0.0) & (lm[1:] <= 0.0))
    nan = float("nan")
    if cross.size == 0:
        return {"gain_margin": nan, "phase_margin_deg": nan, "phase_crossover_rad_s": nan, "crossover_rad_s": nan}
    k = int(cross[-1])
    f = lm[k] / (lm[k] - lm[k + 1])
    lw = np.log(w)
    wc = float(np.exp(lw[k] + f * (lw[k + 1] - lw[k])))
    phc = ph[k] + f * (ph[k + 1] - ph[k])
    pm = (phc + 180.0 + 180.0) % 360.0 - 180.0
    # phase crossings of -180 (mod 360) above the gain crossover
    rel = (ph + 180.0) / 360.0
    above = np.flatnonzero((np.floor(rel[:-1]) != np.floor(rel[1:])) & (np.arange(w.size - 1) >= k))
    gm, wg = math.inf, nan
    if above.size:
        j = int(above[0])
        wg = float(w[j])
        gm = float(1.0 / mag[j])
    return {"gain_margin": gm, "phase_margin_deg": float(pm), "phase_crossover_rad_s": wg, "crossover_rad_s": wc}


def loop_analysis(sc: Scenario, controller: str, psi: float, phi: float = 0.0, *, keep_switching: bool = False,
                  rel_step: float = 1e-7) -> LoopAnalysis:  # fmt: skip
    """Linear loops of ``controller`` of scenario ``sc`` about rest at user-frame angles (psi, phi) [rad].

    The nominal plant of the scenario is both the plant and the controllers' model (no uncertainty).
    """
    prof = sc.profile
    u3 = sc.ballast.initial if prof.has_ballast else 0.0
    plant = dataclasses.replace(sc.plant, **{f: 0.0 for f in prof.coulomb_fields})
    sys_c = linearize(plant, (psi, phi, u3) if prof.has_ballast else (psi, phi))
    ad, bd = _c2d(np.asarray(sys_c.A), np.asarray(sys_c.B), sc.Ts)
    cp = np.asarray(sys_c.C)
    step, z0, y0 = _controller_map(sc, controller, plant, sys_c.linearization.u0, (psi, phi, u3), keep_switching)
    ac, bc, cc, dc, drift = _controller_jacobian(step, z0, y0, rel_step)
    ac, bc, cc = _drop_idle(ac, bc, cc)
    loops, radius = _broken_loops(ad, bd, cp, (ac, bc, cc, dc), sc.Ts)
    margins = (_margins(loops[0], sc.Ts), _margins(loops[1], sc.Ts))
    return LoopAnalysis(controller, psi, phi, (loops[0], loops[1]), margins, radius, drift, sc.Ts)


Step = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def _controller_map(sc: Scenario, controller: str, plant: Any, u0: np.ndarray, point: tuple[float, float, float],
                    keep_switching: bool) -> tuple[Step, np.ndarray, np.ndarray]:  # fmt: skip
    """The law and actuator stage as one discrete map (z, y) -> (z+, u) about the operating point, z their
    stacked states: the law's design on the same model, started bumpless there (switching term dropped unless
    ``keep_switching``). Returns the map, z0 and y0."""
    psi, phi, u3 = point
    prof = sc.profile
    cfg = sc.controller_config(controller)
    if not keep_switching and hasattr(cfg, "lambda2"):
        cfg = dataclasses.replace(cfg, lambda2=(0.0, 0.0))
    law = get_law(cfg.kind, f"controllers.{controller}.kind")
    if not law.compiled:
        raise ConfigError(f"loop_analysis needs a compiled law step; {law.kind!r} is a Python step")
    nominal = dataclasses.replace(prof.nominal(plant), coulomb=(0.0, 0.0))
    model = DesignModel(prof, plant, nominal, (psi, phi), (float(u0[0]), float(u0[1]), float(u0[2])))
    design = law.design(cfg, model, sc.Ts, f"controllers.{controller}")
    ap = actuator_params(design.actuator, nominal, sc.Ts)
    ast0, fb0 = actuator_state(ap, nominal, u0)
    km = kernel_module(prof.kernel_module, law.module)
    P = design.params
    s_shape, a_shape, f_shape = np.shape(design.state0), ast0.shape, fb0.shape
    ns, na = int(np.prod(s_shape)), ast0.size
    r = np.zeros((3, 3))
    r[0, 0], r[1, 0], r[2, 0] = psi, phi, u3

    def step(z: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        S = z[:ns].reshape(s_shape).copy()
        ast = z[ns : ns + na].reshape(a_shape).copy()
        fb = z[ns + na :].reshape(f_shape).copy()
        cmd, u, diag = np.array([0.0, 0.0, u3]), np.zeros(3), np.zeros((2, 4))
        km.law_step_py(P, S, 0.0, np.ascontiguousarray(y), r, fb, cmd, diag)
        km.actuate_py(ap, ast, cmd, u, fb)
        return np.concatenate([S.ravel(), ast.ravel(), fb.ravel()]), u[:2].copy()

    z0 = np.concatenate([np.asarray(design.state0, dtype=np.float64).ravel(), ast0.ravel(), fb0.ravel()])
    return step, z0, np.array([psi, phi])


def _controller_jacobian(step: Step, z0: np.ndarray, y0: np.ndarray,
                         rel_step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:  # fmt: skip
    """Central differences of the controller map: z+ = Ac z + Bc y, u = Cc z + Dc y; and the drift
    max |z+ - z0| of one step at the operating point."""
    z1, _u = step(z0, y0)
    drift = float(np.abs(z1 - z0).max())
    nz = z0.size
    hz = rel_step * np.maximum(1.0, np.abs(z0))
    hy = rel_step * np.maximum(1.0, np.abs(y0))
    ac, cc = np.zeros((nz, nz)), np.zeros((2, nz))
    bc, dc = np.zeros((nz, 2)), np.zeros((2, 2))
    for j in range(nz):
        zp, zm = z0.copy(), z0.copy()
        zp[j] += hz[j]
        zm[j] -= hz[j]
        (fp, gp), (fm, gm) = step(zp, y0), step(zm, y0)
        ac[:, j], cc[:, j] = (fp - fm) / (2 * hz[j]), (gp - gm) / (2 * hz[j])
    for j in range(2):
        yp, ym = y0.copy(), y0.copy()
        yp[j] += hy[j]
        ym[j] -= hy[j]
        (fp, gp), (fm, gm) = step(z0, yp), step(z0, ym)
        bc[:, j], dc[:, j] = (fp - fm) / (2 * hy[j]), (gp - gm) / (2 * hy[j])
    return ac, bc, cc, dc, drift


def _drop_idle(ac: np.ndarray, bc: np.ndarray, cc: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Drop controller states that are constant and act on nothing (unused lead stages, the filter of an
    observer-based law): each would be an eigenvalue 1 that no loop sees."""
    nz = ac.shape[0]
    keep_z = []
    for j in range(nz):
        unit = np.zeros(nz)
        unit[j] = 1.0
        idle = (
            np.allclose(ac[j], unit, atol=1e-12)
            and np.allclose(bc[j], 0.0, atol=1e-12)
            and np.allclose(cc[:, j], 0.0, atol=1e-12)
            and np.allclose(np.delete(ac[:, j], j), 0.0, atol=1e-12)
        )
        if not idle:
            keep_z.append(j)
    return ac[np.ix_(keep_z, keep_z)], bc[keep_z], cc[:, keep_z]


def _broken_loops(ad: np.ndarray, bd: np.ndarray, cp: np.ndarray, ctrl: tuple[np.ndarray, ...],
                  ts: float) -> tuple[list[Any], float]:  # fmt: skip
    """Each loop broken at its plant input with the other closed, and the spectral radius of the closed loop
    x+ = Ad x + Bd (Cc z + Dc Cp x), z+ = Ac z + Bc Cp x."""
    ac, bc, cc, dc = ctrl
    nz = ac.shape[0]
    acl = np.block([[ad + bd @ dc @ cp, bd @ cc], [bc @ cp, ac]])
    radius = float(np.abs(np.linalg.eigvals(acl)).max())
    loops = []
    for i in range(2):
        e = np.zeros((2, 1))
        e[i, 0] = 1.0
        keep = np.eye(2) - e @ e.T  # the other channel stays closed
        a_l = np.block([[ad + bd @ keep @ dc @ cp, bd @ keep @ cc], [bc @ cp, ac]])
        b_l = np.vstack([bd @ e, np.zeros((nz, 1))])
        c_l = -np.hstack([(dc @ cp)[i : i + 1], cc[i : i + 1]])  # L = -w/v
        loops.append(ct.ss(a_l, b_l, c_l, np.zeros((1, 1)), ts))
    return loops, radius


def degrees(x: float) -> float:
    return math.degrees(x)
