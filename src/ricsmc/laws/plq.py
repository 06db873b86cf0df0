"""Law ``plq``: optimal output-feedback LQ (PLQ) with integral action, gain-scheduled in the elevation.

The gain acts only on what the rig measures or the controller integrates: per axis the angle error, the
filtered derivative of the angle and the integral of the error (no state observer)::

    u = u0 - F_p o + w,    o = (y - q_ref, v_f - dq_ref)        (4 outputs, both axes: a MIMO gain)
    w(k+1) = w(k) - Ts F_z (y(k) - q_ref(k))                    (the integral, velocity form)

v_f is the second-order filtered derivative of :mod:`ricsmc.synthesis.estimator` (cutoff ``velocity_cutoff``,
damping ``velocity_damping``); F = [F_p F_z] is 2 x 6.

**Design.** At each design elevation the nominal twin linearised by :func:`ricsmc.linearize.linearize`
(reduced: :mod:`ricsmc.laws._linear`) is augmented with the two velocity filters and the integrators,
xi = (x, f, z), o = C_o xi, and the gain minimises the LQ cost of the closed loop (continuous time: at
Ts = 1 ms the discrete law is an emulation 2-3 decades above the loop's bandwidth; ``loop_analysis`` checks
the discrete law itself). For u = -F C_o xi, with the Bryson weights of ``lqg`` (on the plant's true angles,
rates and the integrals) and initial conditions of covariance X0::

    J(F) = tr(P X0),   A_cl' P + P A_cl + Q + C_o' F' R F C_o = 0,   A_cl = A - B F C_o
    dJ/dF = 2 (R F C_o S C_o' - B' P S C_o'),   A_cl S + S A_cl' + X0 = 0           (Levine-Athans)

X0 holds, per axis, an angle deviation of ``angle_max_deg``, a rate deviation of ``rate_max_deg`` (the plant
and its filter moved together, as after a reference step) and an integral deviation of ``integral_max_deg_s``,
plus 1e-6 of the identity. J is minimised by damped Newton steps (Hessian from differences of the analytic
gradient, Levenberg-Marquardt shift), every step keeping the loop stable. Start: F = 0 stabilises the shifted
plant A - alpha I for alpha above the open loop's largest real part; alpha is lowered to 0 in stages, each
started from the last optimum; each further design point starts from its nearest neighbour's gain. At the
optimum dJ/dF = 0 (the Levine-Athans condition). A design that ends unstable raises ConfigError.

The schedule (gains and trim interpolated in the elevation reference), the bumpless start and the
conditional-integration anti-windup are those of :mod:`ricsmc.laws.lqg`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numba import njit

from .._config import ConfigError, param
from ..actuator import ActuatorDesign
from ..synthesis.estimator import velocity_filter_update
from ._common import check_velocity_filter
from ._linear import PlantModel, bryson, lerp, schedule_models, segment
from ._spec import D_DHAT, D_RATE, D_SIGMA, D_TAU, Design, DesignModel, Law, Tunable

__all__ = ["PlqConfig", "design", "step", "LAW", "PlqPoint", "output_lq_cost", "augmented", "points"]

Pair = tuple[float, float]
NO = 6  # outputs of the gain: e_psi, e_phi, v_psi, v_phi, z_psi, z_phi

(
    M_TS,
    M_AW,
    M_WF,  # 2, 3: filter cutoffs [rad/s]
) = range(3)
M_ZF = 4
M_UMIN = 5  # 5, 6
M_UMAX = 7  # 7, 8
NMISC = 9

# state columns
F1 = 0  # 0, 1: filtered angles [rad]
F2 = 2  # 2, 3: filtered rates [rad/s]
W = 4  # 4, 5: integral contribution to the inputs [MU | V]
NS = 6


@dataclass(frozen=True)
class PlqConfig:
    """Optimal output-feedback LQ with integral action (``kind = "plq"``); pairs are (elevation, azimuth)."""

    kind: str = param("plq", doc="control law", choices=("plq",))
    schedule_deg: tuple[float, ...] = param((-40.0, -20.0, 0.0, 20.0, 40.0), "deg", -90.0, 90.0,
                                            "design elevations (user frame); one value: a fixed point")  # fmt: skip
    angle_max_deg: Pair = param((3.0, 6.0), "deg", 1e-3, 360.0, "Bryson: acceptable angle error")
    rate_max_deg: Pair = param((50.0, 100.0), "deg/s", 1e-3, 1e4, "Bryson: acceptable rate error")
    integral_max_deg_s: Pair = param((3.0, 6.0), "deg*s", 1e-3, 1e4, "Bryson: acceptable integral of the error")
    input_max: Pair = param((0.1, 0.1), "MU|V", 1e-4, 100.0, "Bryson: acceptable input deviation from the trim")
    velocity_cutoff: Pair = param((30.0, 30.0), "rad/s", 0.1, 1e4, "velocity filter natural frequency")
    velocity_damping: float = param(0.8, "", 0.1, 2.0, "velocity filter damping ratio")
    anti_windup: bool = param(True, doc="conditional integration while an input is saturated")


@dataclass(frozen=True)
class PlqPoint:
    """The design at one elevation (for reports and tests)."""

    model: PlantModel
    A: np.ndarray  # (na, na) augmented plant + filters + integrators (continuous)
    B: np.ndarray  # (na, 2)
    Co: np.ndarray  # (NO, na)
    Q: np.ndarray
    R: np.ndarray
    X0: np.ndarray
    F: np.ndarray  # (2, NO) the optimal output-feedback gain
    cost: float
    iterations: int


def augmented(pm: PlantModel, cfg: PlqConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous A, B, C_o of xi = (x, f1_psi, f1_phi, f2_psi, f2_phi, z_psi, z_phi): the plant, the velocity
    filters f1' = f2, f2' = wf^2 (y - f1) - 2 zf wf f2 (v_f = f2), the integrals z' = y; o = (y, f2, z)."""
    n = pm.n
    na = n + 6
    a = np.zeros((na, na))
    b = np.zeros((na, 2))
    a[:n, :n], b[:n] = pm.A, pm.B
    for i in range(2):
        wf, zf = cfg.velocity_cutoff[i], cfg.velocity_damping
        f1, f2 = n + F1 + i, n + F2 + i
        a[f1, f2] = 1.0
        a[f2, :n], a[f2, f1], a[f2, f2] = wf * wf * pm.C[i], -wf * wf, -2.0 * zf * wf
        a[n + 4 + i, :n] = pm.C[i]
    co = np.zeros((NO, na))
    co[0:2, :n] = pm.C
    co[2:6, n + 2 :] = np.eye(4)
    return a, b, co


def output_lq_cost(F: np.ndarray, a: np.ndarray, b: np.ndarray, co: np.ndarray, q: np.ndarray, r: np.ndarray,
                   x0: np.ndarray) -> tuple[float, np.ndarray | None]:  # fmt: skip
    """J(F) = tr(P X0) and dJ/dF of u = -F C_o xi (module docstring); (inf, None) if A - B F C_o is not Hurwitz."""
    acl = a - b @ F @ co
    if np.linalg.eigvals(acl).real.max() >= 0.0:
        return math.inf, None
    p = scipy.linalg.solve_continuous_lyapunov(acl.T, -(q + co.T @ F.T @ r @ F @ co))
    s = scipy.linalg.solve_continuous_lyapunov(acl, -x0)
    grad = 2.0 * (r @ F @ co @ s @ co.T - b.T @ p @ s @ co.T)
    return float(np.trace(p @ x0)), grad


def _weights(cfg: PlqConfig, pm: PlantModel) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Q, R, X0 and the scale of each gain entry (input_max / output maximum, so that F / scale is O(1))."""
    n = pm.n
    na = n + 6
    q = np.zeros((na, na))
    q[:n, :n] = bryson(pm, cfg.angle_max_deg, cfg.rate_max_deg)
    q[n + 4 :, n + 4 :] = np.diag([1.0 / math.radians(v) ** 2 for v in cfg.integral_max_deg_s])
    r = np.diag([1.0 / v**2 for v in cfg.input_max])
    x0 = 1e-6 * np.eye(na)
    for i, (ang, rate) in enumerate((("psi", "dpsi"), ("phi", "dphi"))):
        for cols, size in (((pm.index(ang), n + F1 + i), cfg.angle_max_deg[i]),
                           ((pm.index(rate), n + F2 + i), cfg.rate_max_deg[i]),
                           ((n + 4 + i,), cfg.integral_max_deg_s[i])):  # fmt: skip
            v = np.zeros(na)
            v[list(cols)] = math.radians(size)
            x0 += np.outer(v, v)
    o_max = np.radians([*cfg.angle_max_deg, *cfg.rate_max_deg, *cfg.integral_max_deg_s])
    return q, r, x0, np.outer(cfg.input_max, 1.0 / o_max)


def _newton(F: np.ndarray, a: np.ndarray, b: np.ndarray, co: np.ndarray, q: np.ndarray, r: np.ndarray,
            x0: np.ndarray, scale: np.ndarray, maxit: int) -> tuple[np.ndarray, float, int]:  # fmt: skip
    """Minimise J from the stabilising ``F``: Newton steps on v = F / scale with the Hessian from differences of
    the analytic gradient, shifted to be positive definite (Levenberg-Marquardt); every accepted step lowers J
    and keeps the loop stable. Stops when a step lowers J by less than 1e-10 of J."""

    def fun(v: np.ndarray) -> tuple[float, np.ndarray | None]:
        j, g = output_lq_cost(v.reshape(2, NO) * scale, a, b, co, q, r, x0)
        return j, None if g is None else (g * scale).ravel()

    v = (F / scale).ravel()
    j, g0 = fun(v)
    if g0 is None:
        raise ValueError("plq: the output-feedback cost has no gradient at the initial gain (closed loop unstable)")
    g: np.ndarray = g0
    mu = 1e-3
    it = 0
    for it in range(1, maxit + 1):  # noqa: B007
        hess = np.empty((v.size, v.size))
        for k in range(v.size):
            h = 1e-6 * max(1.0, abs(v[k]))
            e = np.zeros(v.size)
            e[k] = h
            _, gp = fun(v + e)
            _, gm = fun(v - e)
            hess[:, k] = (gp - gm) / (2.0 * h) if gp is not None and gm is not None else 0.0
        hess = 0.5 * (hess + hess.T)
        lam_min = float(np.linalg.eigvalsh(hess).min())
        diag = float(np.abs(np.diag(hess)).max())
        while True:
            shift = max(0.0, -lam_min) * 1.01 + mu * diag
            d = -np.linalg.solve(hess + shift * np.eye(v.size), g)
            jn, gn = fun(v + d)
            if math.isfinite(jn) and jn < j:
                break
            mu *= 4.0
            if mu > 1e8:
                return v.reshape(2, NO) * scale, j, it
        if gn is None:  # a finite cost below j has a gradient; kept for the type checker
            break
        rel = (j - jn) / j
        v, j, g = v + d, jn, gn
        mu = max(mu / 4.0, 1e-10)
        if rel < 1e-10:
            break
    return v.reshape(2, NO) * scale, j, it


def _solve(a: np.ndarray, b: np.ndarray, co: np.ndarray, q: np.ndarray, r: np.ndarray, x0: np.ndarray,
           scale: np.ndarray, f_start: np.ndarray | None, path: str,
           psi: float) -> tuple[np.ndarray, float, int]:  # fmt: skip
    """The output-feedback optimum from ``f_start`` if it stabilises, else by continuation from F = 0 on the
    shifted plant A - alpha I (alpha above the open loop's largest real part, lowered to 0 as the optimum of
    each stage allows)."""
    if f_start is not None and np.linalg.eigvals(a - b @ f_start @ co).real.max() < 0.0:
        return _newton(f_start, a, b, co, q, r, x0, scale, 300)
    eye = np.eye(a.shape[0])
    alpha = max(float(np.linalg.eigvals(a).real.max()), 0.0) + 0.5
    f = np.zeros((2, NO))
    total = 0
    for _ in range(60):
        f, j, it = _newton(f, a - alpha * eye, b, co, q, r, x0, scale, 300 if alpha == 0.0 else 20)
        total += it
        if alpha == 0.0:
            return f, j, total
        worst = float(np.linalg.eigvals(a - b @ f @ co).real.max())
        alpha = 0.0 if worst < -0.01 else worst + 0.5 * (alpha - worst)
    raise ConfigError(f"{path}: no stabilising output-feedback gain found at psi = {math.degrees(psi):g} deg "
                      f"(the continuation stalled at a shift of {alpha:.3g} rad/s); check the weights, "
                      f"velocity_cutoff and schedule_deg")  # fmt: skip


@functools.lru_cache(maxsize=32)
def _design_cached(cfg: PlqConfig, params: object, u3: float, path: str, prof_name: str) -> tuple:
    from ..plants import get_profile

    prof = get_profile(prof_name)
    model = DesignModel(prof, params, prof.nominal(params), (0.0, 0.0), (0.0, 0.0, u3))
    pms = schedule_models(model, cfg.schedule_deg, f"{path}.schedule_deg")
    # from the most stable design point outwards, each started from its nearest solved neighbour's gain
    order = sorted(range(len(pms)), key=lambda i: (float(np.linalg.eigvals(pms[i].A).real.max()), i))
    out: dict[int, PlqPoint] = {}
    for i in order:
        pm = pms[i]
        a, b, co = augmented(pm, cfg)
        q, r, x0, scale = _weights(cfg, pm)
        start = out[min(out, key=lambda k: abs(k - i))].F if out else None
        f, j, it = _solve(a, b, co, q, r, x0, scale, start, path, pm.psi)
        worst = float(np.linalg.eigvals(a - b @ f @ co).real.max())
        if not (worst < 0.0 and math.isfinite(j)):
            raise ConfigError(f"{path}: no stabilising output-feedback gain found at psi = "
                              f"{math.degrees(pm.psi):g} deg (largest real part {worst:.6g} 1/s)")  # fmt: skip
        out[i] = PlqPoint(pm, a, b, co, q, r, x0, f, j, it)
    return tuple(out[i] for i in range(len(pms)))


def points(cfg: PlqConfig, model: DesignModel, ts: float, path: str = "controllers.plq") -> tuple[PlqPoint, ...]:
    """The designs at every elevation of ``cfg.schedule_deg`` (cached on the nominal record and the config)."""
    check_velocity_filter(path, cfg.velocity_cutoff, cfg.velocity_damping, ts)
    return _design_cached(cfg, model.params, float(model.u0[2]), path, model.profile.name)


@njit
def step(P, S, t, y, r, fb, cmd, diag):
    """Step contract of :mod:`ricsmc.laws._spec`: voltages of both axes into ``cmd``."""
    grid, FG, U0, MISC = P
    ts = MISC[M_TS]
    ng = grid.shape[0]
    j, a = segment(grid, r[0, 0])
    f = lerp(FG, j, a, ng)
    u0 = lerp(U0, j, a, ng)
    for i in range(2):
        S[F1 + i], S[F2 + i] = velocity_filter_update(S[F1 + i], S[F2 + i], y[i], MISC[M_WF + i], MISC[M_ZF], ts)
    e0, e1 = y[0] - r[0, 0], y[1] - r[1, 0]
    v0, v1 = S[F2] - r[0, 1], S[F2 + 1] - r[1, 1]
    for i in range(2):
        u = u0[i] + S[W + i] - (f[i, 0] * e0 + f[i, 1] * e1 + f[i, 2] * v0 + f[i, 3] * v1)
        cmd[i] = u
        dw = -ts * (f[i, 4] * e0 + f[i, 5] * e1)
        lo, hi = MISC[M_UMIN + i], MISC[M_UMAX + i]
        frozen = MISC[M_AW] > 0.5 and ((u >= hi and dw > 0.0) or (u <= lo and dw < 0.0))
        if not frozen:
            S[W + i] += dw
    diag[0, D_SIGMA] = e0
    diag[1, D_SIGMA] = e1
    for i in range(2):
        diag[i, D_DHAT] = np.nan
        diag[i, D_TAU] = np.nan
        diag[i, D_RATE] = S[F2 + i]


def design(cfg: PlqConfig, model: DesignModel, ts: float, path: str = "controllers.plq") -> Design:
    """Optimal output-feedback gains at every design elevation on the nominal twin, packed for :func:`step`."""
    pts = points(cfg, model, ts, path)
    grid = np.array([p.model.psi for p in pts])
    FG = np.stack([p.F for p in pts])
    U0 = np.stack([p.model.u0 for p in pts])
    misc = np.zeros(NMISC)
    misc[M_TS], misc[M_AW] = ts, 1.0 if cfg.anti_windup else 0.0
    misc[M_WF : M_WF + 2], misc[M_ZF] = cfg.velocity_cutoff, cfg.velocity_damping
    misc[M_UMIN : M_UMIN + 2], misc[M_UMAX : M_UMAX + 2] = model.nominal.u_min[:2], model.nominal.u_max[:2]
    P = tuple(np.array(x, dtype=np.float64, order="C", copy=True) for x in (grid, FG, U0, misc))
    S = np.zeros(NS)
    S[F1 : F1 + 2] = model.y0
    j, a = segment(grid, model.y0[0])
    u0 = (1.0 - a) * U0[j] + a * U0[min(j + 1, grid.size - 1)]
    S[W : W + 2] = np.asarray(model.u0[:2]) - u0
    info = {
        "schedule_deg": list(cfg.schedule_deg),
        "outputs": ["e_psi", "e_phi", "v_psi", "v_phi", "z_psi", "z_phi"],
        "gain": [p.F.tolist() for p in pts],
        "cost": [p.cost for p in pts],
        "closed_loop_poles_rad_s": [np.sort_complex(np.linalg.eigvals(p.A - p.B @ p.F @ p.Co)).tolist() for p in pts],
    }
    return Design(P, S, ActuatorDesign("voltage"), info)


LAW = Law(
    kind="plq",
    summary="optimal output-feedback LQ baseline (PLQ): angles, filtered rates and integrals, gain from the "
    "Levine-Athans conditions on the linearised twin, gain-scheduled in the elevation",
    config=PlqConfig,
    design=design,
    step=step,
    compiled=True,
    module=__name__,
    reference="paper ref. [9]-[11] (PLQ on the CE 150); docs/baselines_model_based.md",
    tunable=(
        Tunable("angle_max_deg", 0, 1.0, 60.0),
        Tunable("angle_max_deg", 1, 1.0, 60.0),
        Tunable("integral_max_deg_s", 0, 1.0, 100.0),
        Tunable("integral_max_deg_s", 1, 1.0, 100.0),
        Tunable("input_max", 0, 0.005, 1.0),
        Tunable("input_max", 1, 0.005, 1.0),
    ),
)
