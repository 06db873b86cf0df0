"""Law ``lqg``: discrete LQR with integral action and a steady-state Kalman filter, gain-scheduled in the elevation.

Model (:mod:`ricsmc.laws._linear`): the nominal twin linearised by :func:`ricsmc.linearize.linearize` at rest at
each design elevation psi_j of ``schedule_deg`` -- the full MIMO model with the motors, the reaction coupling
and the gyroscopic term -- discretised exactly (ZOH) at Ts. At each design point, in deviations xi = x - x0,
v = u - u0 from the trim::

    xi(k+1) = Ad xi(k) + Bd v(k) + Ed d,    y(k) - y0 = C xi(k),    z(k+1) = z(k) + Ts (y(k) - q_ref(k))

**LQR.** The augmented pair ([Ad 0; Ts C I], [Bd; 0]) with the Bryson weights Q = diag(1/angle_max^2,
1/rate_max^2 on the angles and rates, 0 on the motor and reaction states, 1/integral_max^2 on z) and
R = diag(1/input_max^2), both times Ts (a discrete sum approximating the continuous cost), gives
K = (R + B'XB)^-1 B'XA from the DARE (:func:`lqr_gain`, ``scipy.linalg.solve_discrete_are``); K = [Kx Kz].

**Kalman filter.** The model is augmented with the constant-in-the-mean torques d (random walks) on the two
axes, so that a model error or a disturbance shows up in d_hat instead of a biased rate estimate. White torque
noise of intensity ``torque_noise``^2 on the axes and ``disturbance_drift``^2 on d (Van Loan), and the
measurement noise ``measurement_noise_deg``^2 (encoder quantisation q^2/12 plus sensor noise) give the a-priori
covariance P of the filter DARE and the gain L = P C'(C P C' + Rv)^-1 (:func:`kalman_gain`). Current-estimator
form, fed by the voltages the actuator stage applied in the last period (``fb``)::

    x_pred = x0 + Ad (x_hat - x0) + Bd (u_applied - u0)
    x_hat  = x_pred + L (y - y0 - C (x_pred - x0))           error dynamics (I - L C) Ad = Ad - L C Ad

**Control**, voltages (``ActuatorDesign("voltage")``), offset with the trim::

    u = u0 - Kx (x_hat - x0 - xi_ref) + w,   w(k+1) = w(k) - Ts Kz (y(k) - q_ref(k))

xi_ref holds the reference angles and rates (the motor and reaction states at their trim). The integral is kept
as its contribution w = -Kz z (velocity form), so that scheduling Kz does not bump the input. Anti-windup:
conditional integration per input -- w_j holds while u_j is beyond its limit in the direction w_j would move.

**Schedule.** Kx, Kz, Ad, Bd, L, x0, u0, y0 are interpolated linearly in the elevation reference q_ref,psi
(clipped to the grid); a single design elevation gives a fixed-point LQG. The start is bumpless: w(0) = u(0) -
u0(psi(0)), the estimate at the trim of the start.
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
from ._linear import PlantModel, bryson, schedule_models, segment, zoh, zoh_noise
from ._spec import D_DHAT, D_RATE, D_SIGMA, D_TAU, Design, DesignModel, Law, Tunable

__all__ = ["LqgConfig", "design", "step", "LAW", "lqr_gain", "kalman_gain", "LqgPoint", "design_point"]

Pair = tuple[float, float]

# misc parameter row MISC (float64 (NMISC,))
(
    M_TS,  # s
    M_AW,  # 1: conditional integration
    M_NX,  # plant states of the reduced model
    M_IPSI,  # index of psi, dpsi, phi, dphi in the reduced model
    M_IDPSI,
    M_IPHI,
    M_IDPHI,
    M_UMIN,  # 7, 8: input limits [MU | V]
) = range(8)
M_UMAX = 9  # 9, 10
NMISC = 11


@dataclass(frozen=True)
class LqgConfig:
    """LQG with integral action (``kind = "lqg"``); pairs are (elevation, azimuth)."""

    kind: str = param("lqg", doc="control law", choices=("lqg",))
    schedule_deg: tuple[float, ...] = param((-40.0, -20.0, 0.0, 20.0, 40.0), "deg", -90.0, 90.0,
                                            "design elevations (user frame); one value: a fixed point")  # fmt: skip
    angle_max_deg: Pair = param((10.0, 20.0), "deg", 1e-3, 360.0, "Bryson: acceptable angle error")
    rate_max_deg: Pair = param((50.0, 100.0), "deg/s", 1e-3, 1e4, "Bryson: acceptable rate error")
    integral_max_deg_s: Pair = param((10.0, 20.0), "deg*s", 1e-3, 1e4, "Bryson: acceptable integral of the error")
    input_max: Pair = param((0.05, 0.1), "MU|V", 1e-4, 100.0, "Bryson: acceptable input deviation from the trim")
    torque_noise: Pair = param((5e-3, 5e-3), "N*m*s^0.5", 1e-9, 10.0, "Kalman: white torque noise intensity")
    input_noise: Pair = param((0.0, 0.0), "MU*s^0.5|V*s^0.5", 0.0, 100.0,
                              "Kalman: white noise on the inputs (loop-transfer recovery at the input)")  # fmt: skip
    disturbance_model: bool = param(True, doc="Kalman: estimate constant-in-the-mean torques on the two axes")
    disturbance_drift: Pair = param((2e-3, 2e-3), "N*m/s^0.5", 1e-9, 10.0,
                                    "Kalman: random-walk intensity of the torque disturbances")  # fmt: skip
    measurement_noise_deg: Pair = param((0.03, 0.03), "deg", 1e-6, 10.0,
                                        "Kalman: angle noise std (4096 counts/rev quantise to 0.025 deg)")  # fmt: skip
    anti_windup: bool = param(True, doc="conditional integration while an input is saturated")


@dataclass(frozen=True)
class LqgPoint:
    """The design at one elevation: model, gains, covariances (for reports and tests)."""

    model: PlantModel
    Ad: np.ndarray  # (n, n) plant ZOH
    Bd: np.ndarray  # (n, 2)
    K: np.ndarray  # (2, n + 2) LQR gain [Kx Kz]
    Ae: np.ndarray  # (n + 2, n + 2) estimator model (plant and the two torque disturbances)
    Be: np.ndarray  # (n + 2, 2)
    Ce: np.ndarray  # (2, n + 2)
    L: np.ndarray  # (n + 2, 2) Kalman gain (current-estimator form)


def lqr_gain(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Discrete LQR: X of the DARE X = A'XA - A'XB (R + B'XB)^-1 B'XA + Q and K = (R + B'XB)^-1 B'XA."""
    x = scipy.linalg.solve_discrete_are(a, b, q, r)
    k = np.linalg.solve(r + b.T @ x @ b, b.T @ x @ a)
    return k, x


def kalman_gain(a: np.ndarray, c: np.ndarray, qw: np.ndarray, rv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state Kalman gain of the current estimator: the a-priori covariance P of the filter DARE
    P = A P A' - A P C' (C P C' + Rv)^-1 C P A' + Qw and L = P C' (C P C' + Rv)^-1."""
    p = scipy.linalg.solve_discrete_are(a.T, c.T, qw, rv)
    gain = np.linalg.solve(c @ p @ c.T + rv, c @ p).T
    return gain, p


def _augmented(pm: PlantModel, ts: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """ZOH of the plant and of the plant with the integrators z of the angle errors: Ad, Bd, Aa, Ba."""
    n = pm.n
    ad, bd = zoh(pm.A, pm.B, ts)
    aa = np.block([[ad, np.zeros((n, 2))], [ts * pm.C, np.eye(2)]])
    ba = np.vstack([bd, np.zeros((2, 2))])
    return ad, bd, aa, ba


def design_point(cfg: LqgConfig, pm: PlantModel, ts: float, path: str) -> LqgPoint:
    """LQR and Kalman gains at one design point (module docstring); ConfigError naming ``path`` on failure."""
    n = pm.n
    ad, bd, aa, ba = _augmented(pm, ts)
    q = np.zeros((n + 2, n + 2))
    q[:n, :n] = bryson(pm, cfg.angle_max_deg, cfg.rate_max_deg)
    q[n:, n:] = np.diag([1.0 / math.radians(v) ** 2 for v in cfg.integral_max_deg_s])
    r = np.diag([1.0 / v**2 for v in cfg.input_max])
    # estimator model: plant + torque disturbances d (random walks) entering like the external torques
    a_c = np.block([[pm.A, pm.E], [np.zeros((2, n + 2))]])
    b_c = np.vstack([pm.B, np.zeros((2, 2))])
    ae, be = zoh(a_c, b_c, ts)
    ce = np.hstack([pm.C, np.zeros((2, 2))])
    ne = n + 2 if cfg.disturbance_model else n  # without the disturbance model d stays 0 (L rows 0)
    g = np.zeros((n + 2, 6))
    g[:n, :2], g[n:, 2:4], g[:n, 4:] = pm.E, np.eye(2), pm.B
    w = np.diag([v**2 for v in (*cfg.torque_noise, *cfg.disturbance_drift, *cfg.input_noise)])
    qw = zoh_noise(a_c, g, w, ts)[:ne, :ne]
    rv = np.diag([math.radians(v) ** 2 for v in cfg.measurement_noise_deg])
    try:
        k, _ = lqr_gain(aa, ba, q * ts, r * ts)
        lk_e, _ = kalman_gain(ae[:ne, :ne], ce[:, :ne], qw, rv)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ConfigError(f"{path}: no stabilising LQG at psi = {math.degrees(pm.psi):g} deg ({exc}); check "
                          f"angle_max_deg, rate_max_deg, integral_max_deg_s, input_max, the noise fields"
                          ) from None  # fmt: skip
    lk = np.zeros((n + 2, 2))
    lk[:ne] = lk_e
    err_dyn = ae[:ne, :ne] - lk_e @ ce[:, :ne] @ ae[:ne, :ne]
    for what, mat in (("LQR", aa - ba @ k), ("Kalman", err_dyn)):
        rad = np.abs(np.linalg.eigvals(mat)).max()
        if not rad < 1.0:
            raise ConfigError(f"{path}: the {what} design at psi = {math.degrees(pm.psi):g} deg is not stable "
                              f"(spectral radius {rad:.9f}); check the weights and the noise fields")  # fmt: skip
    return LqgPoint(pm, ad, bd, k, ae, be, ce, lk)


@functools.lru_cache(maxsize=32)
def _design_cached(cfg: LqgConfig, params: object, u3: float, ts: float, path: str, prof_name: str) -> tuple:
    from ..plants import get_profile

    prof = get_profile(prof_name)
    model = DesignModel(prof, params, prof.nominal(params), (0.0, 0.0), (0.0, 0.0, u3))
    pms = schedule_models(model, cfg.schedule_deg, f"{path}.schedule_deg")
    return tuple(design_point(cfg, pm, ts, f"{path}") for pm in pms)


def points(cfg: LqgConfig, model: DesignModel, ts: float, path: str = "controllers.lqg") -> tuple[LqgPoint, ...]:
    """The designs at every elevation of ``cfg.schedule_deg`` (cached on the nominal record, config and Ts)."""
    return _design_cached(cfg, model.params, float(model.u0[2]), float(ts), path, model.profile.name)


@njit
def step(P, S, t, y, r, fb, cmd, diag):
    """Step contract of :mod:`ricsmc.laws._spec`: voltages of both axes into ``cmd``.

    Every scheduled quantity is (1 - a) T[j] + a T[j + 1]; products with it are formed from the two tables
    directly (linear in T: the same numbers as interpolating the matrices first, without copying them).
    """
    grid, K, KZ, AE, BE, LK, X0, U0, Y0, CM, MISC = P
    ts = MISC[M_TS]
    n = int(MISC[M_NX])
    ne = n + 2
    j, a = segment(grid, r[0, 0])
    j1 = min(j + 1, grid.shape[0] - 1)
    b = 1.0 - a
    du0 = fb[0, 2] - (b * U0[j, 0] + a * U0[j1, 0])
    du1 = fb[1, 2] - (b * U0[j, 1] + a * U0[j1, 1])
    # predict from the last estimate with the voltages the actuator applied (deviations from the trim)
    dx = np.empty(ne)
    for i in range(ne):
        dx[i] = S[i] - ((b * X0[j, i] + a * X0[j1, i]) if i < n else 0.0)
    xp = np.empty(ne)
    for i in range(ne):
        acc0 = BE[j, i, 0] * du0 + BE[j, i, 1] * du1
        acc1 = BE[j1, i, 0] * du0 + BE[j1, i, 1] * du1
        for m in range(ne):
            acc0 += AE[j, i, m] * dx[m]
            acc1 += AE[j1, i, m] * dx[m]
        xp[i] = b * acc0 + a * acc1
    innov0 = y[0] - (b * Y0[j, 0] + a * Y0[j1, 0])
    innov1 = y[1] - (b * Y0[j, 1] + a * Y0[j1, 1])
    for m in range(n):
        innov0 -= CM[0, m] * xp[m]
        innov1 -= CM[1, m] * xp[m]
    for i in range(ne):  # xp holds deviations; the estimate is stored absolute (kernel frame)
        xp[i] += (b * LK[j, i, 0] + a * LK[j1, i, 0]) * innov0 + (b * LK[j, i, 1] + a * LK[j1, i, 1]) * innov1
        S[i] = xp[i] + ((b * X0[j, i] + a * X0[j1, i]) if i < n else 0.0)
    # deviation from the reference state: angles and rates from the reference, the rest at the trim
    ipsi, idpsi, iphi, idphi = int(MISC[M_IPSI]), int(MISC[M_IDPSI]), int(MISC[M_IPHI]), int(MISC[M_IDPHI])
    xp[ipsi] -= r[0, 0] - (b * Y0[j, 0] + a * Y0[j1, 0])
    xp[iphi] -= r[1, 0] - (b * Y0[j, 1] + a * Y0[j1, 1])
    xp[idpsi] -= r[0, 1]
    xp[idphi] -= r[1, 1]
    e0, e1 = y[0] - r[0, 0], y[1] - r[1, 0]
    for i in range(2):
        acc0 = 0.0
        acc1 = 0.0
        for m in range(n):
            acc0 += K[j, i, m] * xp[m]
            acc1 += K[j1, i, m] * xp[m]
        u = b * U0[j, i] + a * U0[j1, i] + S[ne + i] - (b * acc0 + a * acc1)
        cmd[i] = u
        dw = -ts * ((b * KZ[j, i, 0] + a * KZ[j1, i, 0]) * e0 + (b * KZ[j, i, 1] + a * KZ[j1, i, 1]) * e1)
        lo, hi = MISC[M_UMIN + i], MISC[M_UMAX + i]
        frozen = MISC[M_AW] > 0.5 and ((u >= hi and dw > 0.0) or (u <= lo and dw < 0.0))
        if not frozen:
            S[ne + i] += dw
    diag[0, D_SIGMA] = e0
    diag[1, D_SIGMA] = e1
    diag[0, D_DHAT] = S[n]
    diag[1, D_DHAT] = S[n + 1]
    diag[0, D_TAU] = np.nan
    diag[1, D_TAU] = np.nan
    diag[0, D_RATE] = S[idpsi]
    diag[1, D_RATE] = S[idphi]


def pack(pts: tuple[LqgPoint, ...], model: DesignModel, cfg: LqgConfig, ts: float) -> tuple[np.ndarray, ...]:
    """The parameter tuple of :func:`step` from the design points."""
    pm0 = pts[0].model
    n = pm0.n
    grid = np.array([p.model.psi for p in pts])
    K = np.stack([p.K[:, :n] for p in pts])
    KZ = np.stack([p.K[:, n:] for p in pts])
    AE = np.stack([p.Ae for p in pts])
    BE = np.stack([p.Be for p in pts])
    LK = np.stack([p.L for p in pts])
    X0 = np.stack([p.model.x0 for p in pts])
    U0 = np.stack([p.model.u0 for p in pts])
    Y0 = np.stack([p.model.y0 for p in pts])
    misc = np.zeros(NMISC)
    misc[M_TS], misc[M_AW], misc[M_NX] = ts, 1.0 if cfg.anti_windup else 0.0, n
    for col, name in ((M_IPSI, "psi"), (M_IDPSI, "dpsi"), (M_IPHI, "phi"), (M_IDPHI, "dphi")):
        misc[col] = pm0.index(name)
    nom = model.nominal
    misc[M_UMIN : M_UMIN + 2] = nom.u_min[:2]
    misc[M_UMAX : M_UMAX + 2] = nom.u_max[:2]
    arrays = (grid, K, KZ, AE, BE, LK, X0, U0, Y0, pm0.C, misc)
    return tuple(np.array(x, dtype=np.float64, order="C", copy=True) for x in arrays)


def initial_state(P: tuple[np.ndarray, ...], model: DesignModel) -> np.ndarray:
    """Estimate at the trim of the start (angles measured), disturbances 0, integral contribution bumpless."""
    grid, _, _, _, _, _, X0, U0, Y0, _, misc = P
    n = int(misc[M_NX])
    j, a = segment(grid, model.y0[0])
    x0 = (1.0 - a) * X0[j] + a * X0[min(j + 1, grid.size - 1)]
    u0 = (1.0 - a) * U0[j] + a * U0[min(j + 1, grid.size - 1)]
    y0 = (1.0 - a) * Y0[j] + a * Y0[min(j + 1, grid.size - 1)]
    S = np.zeros(n + 4)
    S[:n] = x0
    S[int(misc[M_IPSI])] += model.y0[0] - y0[0]
    S[int(misc[M_IPHI])] += model.y0[1] - y0[1]
    S[n + 2 : n + 4] = np.asarray(model.u0[:2]) - u0
    return S


def design(cfg: LqgConfig, model: DesignModel, ts: float, path: str = "controllers.lqg") -> Design:
    """Gains at every design elevation on the nominal twin, packed for :func:`step`."""
    pts = points(cfg, model, ts, path)
    P = pack(pts, model, cfg, ts)
    S = initial_state(P, model)
    info = {
        "schedule_deg": list(cfg.schedule_deg),
        "states": list(pts[0].model.names),
        "lqr_gain": [p.K.tolist() for p in pts],
        "kalman_gain": [p.L.tolist() for p in pts],
        "lqr_poles_rad_s": [_s_plane(p.Ad, p.Bd, p.K, p.model, ts) for p in pts],
        "kalman_poles_rad_s": [_kalman_poles(p, cfg, ts) for p in pts],
    }  # fmt: skip
    return Design(P, S, ActuatorDesign("voltage"), info)


def _s_plane(ad: np.ndarray, bd: np.ndarray, k: np.ndarray, pm: PlantModel, ts: float) -> list[complex]:
    """Closed-loop LQR poles mapped to the s-plane, s = log(z) / Ts."""
    _, _, aa, ba = _augmented(pm, ts)
    return np.sort_complex(np.log(np.linalg.eigvals(aa - ba @ k).astype(complex)) / ts).tolist()


def _kalman_poles(p: LqgPoint, cfg: LqgConfig, ts: float) -> list[complex]:
    """Poles of the estimation error, eigenvalues of Ae - L Ce Ae, mapped to the s-plane."""
    ne = p.Ae.shape[0] if cfg.disturbance_model else p.model.n
    a, c, lk = p.Ae[:ne, :ne], p.Ce[:, :ne], p.L[:ne]
    return np.sort_complex(np.log(np.linalg.eigvals(a - lk @ c @ a).astype(complex)) / ts).tolist()


LAW = Law(
    kind="lqg",
    summary="LQG baseline: discrete LQR with integral action and a steady-state Kalman filter on the linearised "
    "twin, gain-scheduled in the elevation",
    config=LqgConfig,
    design=design,
    step=step,
    compiled=True,
    module=__name__,
    reference="paper ref. [9]-[11] (LQG on the CE 150); docs/baselines_model_based.md",
    tunable=(
        Tunable("angle_max_deg", 0, 1.0, 60.0),
        Tunable("angle_max_deg", 1, 1.0, 60.0),
        Tunable("integral_max_deg_s", 0, 1.0, 100.0),
        Tunable("integral_max_deg_s", 1, 1.0, 100.0),
        Tunable("input_max", 0, 0.005, 1.0),
        Tunable("input_max", 1, 0.005, 1.0),
    ),
)
