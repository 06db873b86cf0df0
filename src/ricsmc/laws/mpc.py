"""Law ``mpc``: linear MPC on the linearised twin with hard input and soft output limits, solved by OSQP.

**Rate.** The MPC runs every ``period_multiple`` (M) control periods, T = M Ts (default 50 ms); between solves
the input is held (a Python step: ``compiled = False``). The estimator runs at the same rate.

**Models.** At each design elevation psi_j of ``schedule_deg`` the nominal twin is linearised by
:func:`ricsmc.linearize.linearize` (reduced: :mod:`ricsmc.laws._linear`) and discretised exactly (ZOH) at T::

    xi(k+1) = Ad xi(k) + Bd v(k) + Ed d,   y - y0 = C xi,   xi = x - x0_j,  v = u - u0_j

with d the two torque disturbances, constant over the horizon. The solver bank holds one QP per design point,
each built once at design; a solve uses the point nearest to the elevation reference.

**Offset-free tracking.** A steady-state Kalman filter on the model augmented with d (random walks; noise as
in ``lqg``: :func:`ricsmc.laws.lqg.kalman_gain`, current-estimator form) gives xi_hat and d_hat from the
encoder angles and the inputs applied. The target solves the steady state at the reference r::

    [Ad - I  Bd] [xi_s]   [-Ed d_hat]
    [C       0 ] [v_s ] = [r - y0   ]

so that a constant d is rejected with zero steady-state error.

**QP** (variables xi_1..xi_N, v_0..v_{N-1}, slacks eps_1..eps_N >= 0 on the two angles)::

    min  sum_{k=1}^{N-1} |xi_k - xi_s|_Q^2 + |xi_N - xi_s|_Pf^2 + sum_{k=0}^{N-1} |v_k - v_s|_R^2
         + sum_k (rho1 1'eps_k + rho2 |eps_k|^2)
    s.t. xi_1 = Ad xi_hat + Bd v_0 + Ed d_hat,   xi_{k+1} = Ad xi_k + Bd v_k + Ed d_hat       (model)
         u_min - u0 <= v_k <= u_max - u0                                                      (hard, Table I)
         y_min + m - y0 - eps_k <= C xi_k <= y_max - m - y0 + eps_k                           (soft)

Q, R are the Bryson weights of ``lqg`` (angles, rates; inputs), Pf the DARE solution of (Ad, Bd, Q, R): the
unconstrained MPC is the LQR at the rate 1/T, and the terminal cost is its cost-to-go. Each solve updates the
QP in place (``update(q=..., l=..., u=...)``: the target enters q, the estimate the model rows of l = u) and is
warm-started from the previous solution shifted by one step. OSQP may adapt rho within a solve, but after a
solve that changed it rho is reset to RHO0 (one refactorisation, then), and the warm start is kept in the law
state, so that every solve starts alike and a run is a deterministic function of the state. The first input
v_0 is applied; if OSQP fails, the last input is held and the failure counted.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import osqp
import scipy.sparse as sp

from .._config import ConfigError, param
from ..actuator import FB_U, ActuatorDesign
from ._linear import PlantModel, bryson, schedule_models, zoh, zoh_noise
from ._spec import D_DHAT, D_RATE, D_SIGMA, D_TAU, Design, DesignModel, Law, Tunable
from .lqg import kalman_gain, lqr_gain

__all__ = ["MpcConfig", "design", "step", "LAW", "MpcPoint", "MpcParams", "solve_point"]

Pair = tuple[float, float]

# law state columns
COUNT = 0  # periods until the next solve
U_HOLD = 1  # 1, 2: the input held [MU | V]
N_SOLVE = 3  # solves so far
N_FAIL = 4  # solves OSQP did not finish (input held)
N_ITER = 5  # OSQP iterations of the last solve
XH = 6  # estimate (absolute, kernel frame) and the disturbances, then the warm starts


#: fixed OSQP settings: warm start on, adaptive rho on but reset to RHO0 after a solve that changed it (so that
#: every solve starts from RHO0 and depends only on the law state, not on what an earlier solve left behind)
RHO0 = 0.1
OSQP_SETTINGS: dict[str, Any] = {"verbose": False, "warm_starting": True, "polishing": False, "adaptive_rho": True,
                                 "rho": RHO0}  # fmt: skip


@dataclass(frozen=True)
class MpcConfig:
    """Linear MPC (``kind = "mpc"``); pairs are (elevation, azimuth)."""

    kind: str = param("mpc", doc="control law", choices=("mpc",))
    schedule_deg: tuple[float, ...] = param((-40.0, -20.0, 0.0, 20.0, 40.0), "deg", -90.0, 90.0,
                                            "design elevations (user frame), one QP each")  # fmt: skip
    period_multiple: int = param(50, "", 1, 1000, "MPC period T = period_multiple * Ts (input held between)")
    horizon: int = param(30, "", 2, 400, "prediction horizon N [MPC periods]")
    angle_max_deg: Pair = param((3.0, 6.0), "deg", 1e-3, 360.0, "Bryson: acceptable angle error")
    rate_max_deg: Pair = param((50.0, 100.0), "deg/s", 1e-3, 1e4, "Bryson: acceptable rate error")
    input_max: Pair = param((0.1, 0.1), "MU|V", 1e-4, 100.0, "Bryson: acceptable input deviation from the target")
    output_margin_deg: Pair = param((2.0, 2.0), "deg", 0.0, 30.0, "soft output limits this far inside Table I")
    slack_l1: float = param(1e3, "1/rad", 0.0, 1e9, "L1 penalty of an output-limit violation (Bryson units)")
    slack_l2: float = param(1e5, "1/rad^2", 1e-6, 1e12, "L2 penalty of an output-limit violation")
    torque_noise: Pair = param((5e-3, 5e-3), "N*m*s^0.5", 1e-9, 10.0, "Kalman: white torque noise intensity")
    disturbance_drift: Pair = param((2e-3, 2e-3), "N*m/s^0.5", 1e-9, 10.0,
                                    "Kalman: random-walk intensity of the torque disturbances")  # fmt: skip
    measurement_noise_deg: Pair = param((0.03, 0.03), "deg", 1e-6, 10.0, "Kalman: angle noise std")
    max_iter: int = param(4000, "", 10, 1_000_000, "OSQP iteration limit per solve")
    eps: float = param(1e-4, "", 1e-9, 1e-1, "OSQP absolute and relative tolerance")


@dataclass
class MpcPoint:
    """The design at one elevation: model, weights, estimator, and its QP (built once)."""

    model: PlantModel
    Ad: np.ndarray  # (n, n) at T
    Bd: np.ndarray  # (n, 2)
    Ed: np.ndarray  # (n, 2)
    Q: np.ndarray
    R: np.ndarray
    Pf: np.ndarray
    K: np.ndarray  # LQR gain at T (the unconstrained MPC)
    Ae: np.ndarray  # (n + 2, n + 2) estimator model
    Be: np.ndarray
    Ce: np.ndarray
    L: np.ndarray
    target: np.ndarray  # (n + 2, n + 2): [xi_s; v_s] = target @ [-Ed d; r - y0]
    v_lo: np.ndarray  # (2,) input bounds in deviations
    v_hi: np.ndarray
    P_qp: Any  # scipy.sparse CSC, upper triangle
    A_qp: Any
    l_qp: np.ndarray
    u_qp: np.ndarray
    solver: Any = field(repr=False)


@dataclass
class MpcParams:
    """``P`` of the Python step: the design points and the layout of the law state."""

    points: tuple[MpcPoint, ...]
    grid: np.ndarray
    cfg: MpcConfig
    ts: float
    n: int  # plant states
    nz: int  # QP variables
    nc: int  # QP constraints
    scale: float  # cost normalisation (largest Bryson state weight)

    @property
    def xs_slice(self) -> slice:
        return slice(XH, XH + self.n + 2)

    @property
    def wx_slice(self) -> slice:
        s = XH + self.n + 2
        return slice(s, s + self.nz)

    @property
    def wy_slice(self) -> slice:
        s = XH + self.n + 2 + self.nz
        return slice(s, s + self.nc)


def _layout(n: int, horizon: int) -> tuple[int, int, int, int]:
    """Offsets of the blocks of the QP variable: xi (N n), v (N 2), eps (N 2); total."""
    nx, nv, ne = horizon * n, horizon * 2, horizon * 2
    return 0, nx, nx + nv, nx + nv + ne


def _build_qp(pt_model: PlantModel, ad: np.ndarray, bd: np.ndarray, q: np.ndarray, r: np.ndarray, pf: np.ndarray,
              cfg: MpcConfig, nominal: Any, scale: float) -> tuple[Any, Any, np.ndarray, np.ndarray]:  # fmt: skip
    """P, A, l, u of the QP of the module docstring at zero estimate, disturbance and target."""
    n, N = pt_model.n, cfg.horizon
    ox, ov, oe, nz = _layout(n, N)
    blocks = [q] * (N - 1) + [pf]
    p_x = sp.block_diag(blocks)
    p_v = sp.kron(sp.eye(N), r)
    p_e = sp.eye(2 * N) * cfg.slack_l2
    P = sp.block_diag([p_x, p_v, p_e]).tocsc() / scale
    P = sp.triu(P, format="csc")
    # model rows: xi_{k+1} - Ad xi_k - Bd v_k = (Ad xi_hat + Ed d) for k = 0, Ed d otherwise
    a_dyn = sp.kron(sp.eye(N), -sp.eye(n)) + sp.kron(sp.eye(N, k=-1), ad)
    b_dyn = sp.kron(sp.eye(N), bd)
    dyn = sp.hstack([a_dyn, b_dyn, sp.csc_matrix((N * n, 2 * N))])
    # inputs
    inp = sp.hstack([sp.csc_matrix((2 * N, N * n)), sp.eye(2 * N), sp.csc_matrix((2 * N, 2 * N))])
    # soft outputs: C xi_k + eps_k >= lo, C xi_k - eps_k <= hi
    cx = sp.kron(sp.eye(N), pt_model.C)
    out_lo = sp.hstack([cx, sp.csc_matrix((2 * N, 2 * N)), sp.eye(2 * N)])
    out_hi = sp.hstack([cx, sp.csc_matrix((2 * N, 2 * N)), -sp.eye(2 * N)])
    slack = sp.hstack([sp.csc_matrix((2 * N, N * n + 2 * N)), sp.eye(2 * N)])
    A = sp.vstack([dyn, inp, out_lo, out_hi, slack]).tocsc()
    u0 = pt_model.u0
    v_lo = np.array(nominal.u_min[:2]) - u0
    v_hi = np.array(nominal.u_max[:2]) - u0
    m = np.radians(cfg.output_margin_deg)
    y_lo = np.array(nominal.y_min) + m - pt_model.y0
    y_hi = np.array(nominal.y_max) - m - pt_model.y0
    inf = np.inf
    lo = np.concatenate([np.zeros(N * n), np.tile(v_lo, N), np.tile(y_lo, N), np.full(2 * N, -inf), np.zeros(2 * N)])
    hi = np.concatenate([np.zeros(N * n), np.tile(v_hi, N), np.full(2 * N, inf), np.tile(y_hi, N), np.full(2 * N, inf)])
    assert A.shape == (lo.size, nz)
    return P, A, lo, hi


def _point(cfg: MpcConfig, pm: PlantModel, nominal: Any, h: float, path: str) -> MpcPoint:
    n = pm.n
    ad, bd = zoh(pm.A, pm.B, h)
    _, ed = zoh(pm.A, pm.E, h)
    q = bryson(pm, cfg.angle_max_deg, cfg.rate_max_deg)
    r = np.diag([1.0 / v**2 for v in cfg.input_max])
    # estimator: plant + random-walk torque disturbances, at the MPC period
    a_c = np.block([[pm.A, pm.E], [np.zeros((2, n + 2))]])
    b_c = np.vstack([pm.B, np.zeros((2, 2))])
    ae, be = zoh(a_c, b_c, h)
    ce = np.hstack([pm.C, np.zeros((2, 2))])
    g = np.zeros((n + 2, 4))
    g[:n, :2], g[n:, 2:] = pm.E, np.eye(2)
    qw = zoh_noise(a_c, g, np.diag([v**2 for v in (*cfg.torque_noise, *cfg.disturbance_drift)]), h)
    rv = np.diag([math.radians(v) ** 2 for v in cfg.measurement_noise_deg])
    try:
        k, pf = lqr_gain(ad, bd, q, r)
        lk, _ = kalman_gain(ae, ce, qw, rv)
        target = np.linalg.inv(np.block([[ad - np.eye(n), bd], [pm.C, np.zeros((2, 2))]]))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ConfigError(f"{path}: no MPC design at psi = {math.degrees(pm.psi):g} deg ({exc}); check the "
                          f"weights, the noise fields and period_multiple") from None  # fmt: skip
    scale = float(np.max(np.diag(q)))
    P, A, lo, hi = _build_qp(pm, ad, bd, q, r, pf, cfg, nominal, scale)
    solver = osqp.OSQP()
    solver.setup(P, np.zeros(A.shape[1]), A, lo, hi, max_iter=cfg.max_iter, eps_abs=cfg.eps, eps_rel=cfg.eps,
                 **OSQP_SETTINGS)  # fmt: skip
    v_lo, v_hi = np.array(nominal.u_min[:2]) - pm.u0, np.array(nominal.u_max[:2]) - pm.u0
    return MpcPoint(pm, ad, bd, ed, q, r, pf, k, ae, be, ce, lk, target, v_lo, v_hi, P, A, lo, hi, solver)


@functools.lru_cache(maxsize=16)
def _design_cached(cfg: MpcConfig, params: object, u3: float, ts: float, path: str, prof_name: str) -> MpcParams:
    from ..plants import get_profile

    prof = get_profile(prof_name)
    nominal = prof.nominal(params)
    model = DesignModel(prof, params, nominal, (0.0, 0.0), (0.0, 0.0, u3))
    pms = schedule_models(model, cfg.schedule_deg, f"{path}.schedule_deg")
    h = cfg.period_multiple * ts
    pts = tuple(_point(cfg, pm, nominal, h, path) for pm in pms)
    n = pms[0].n
    nz = _layout(n, cfg.horizon)[3]
    nc = pts[0].A_qp.shape[0]
    grid = np.array([pm.psi for pm in pms])
    return MpcParams(pts, grid, cfg, ts, n, nz, nc, float(np.max(np.diag(pts[0].Q))))


def params_for(cfg: MpcConfig, model: DesignModel, ts: float, path: str = "controllers.mpc") -> MpcParams:
    """The MPC's design (cached on the nominal record, the config and Ts)."""
    return _design_cached(cfg, model.params, float(model.u0[2]), float(ts), path, model.profile.name)


def solve_point(P: MpcParams, j: int, S: np.ndarray, r: np.ndarray) -> tuple[np.ndarray | None, Any]:
    """Update the QP of design point ``j`` for the estimate in ``S`` and the reference ``r`` (3, 3), warm-start it
    from the solution kept in ``S`` and solve. Returns (v_0 + u0 or None, the OSQP result)."""
    pt = P.points[j]
    n, N = P.n, P.cfg.horizon
    ox, ov, oe, nz = _layout(n, N)
    xe = S[P.xs_slice]
    xi0 = xe[:n] - pt.model.x0
    d = xe[n:]
    rhs = np.concatenate([-pt.Ed @ d, np.array([r[0, 0], r[1, 0]]) - pt.model.y0])
    sol = pt.target @ rhs
    xi_s, v_s = sol[:n], sol[n:]
    q = np.zeros(nz)
    qx = -(pt.Q @ xi_s)
    for k in range(N - 1):
        q[ox + k * n : ox + (k + 1) * n] = qx
    q[ox + (N - 1) * n : ox + N * n] = -(pt.Pf @ xi_s)
    q[ov:oe] = np.tile(-(pt.R @ v_s), N)
    q[oe:] = P.cfg.slack_l1
    q /= P.scale
    lo, hi = pt.l_qp.copy(), pt.u_qp.copy()
    ed = pt.Ed @ d
    first = pt.Ad @ xi0 + ed
    lo[:n] = hi[:n] = -first
    lo[n : N * n] = hi[n : N * n] = np.tile(-ed, N - 1)
    pt.solver.update(q=q, l=lo, u=hi)
    # warm start: the previous solution (absolute coordinates in S) shifted by one step, in this point's deviations
    wx = S[P.wx_slice].copy()
    xs = wx[: N * n].reshape(N, n) - pt.model.x0
    vs = wx[ov:oe].reshape(N, 2) - pt.model.u0
    es = wx[oe:].reshape(N, 2)
    x_ws = np.concatenate([xs[1:].ravel(), xs[-1], vs[1:].ravel(), vs[-1], es[1:].ravel(), es[-1]])
    pt.solver.warm_start(x=x_ws, y=S[P.wy_slice].copy())
    res = pt.solver.solve(raise_error=False)
    if res.info.rho_updates > 0:  # leave the solver at RHO0 for the next solve (refactorises only then)
        pt.solver.update_settings(rho=RHO0)
    ok = res.info.status_val in (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)
    if not ok or res.x is None or not np.all(np.isfinite(res.x)):
        return None, res
    x = res.x
    abs_x = x.copy()
    abs_x[: N * n] = (x[: N * n].reshape(N, n) + pt.model.x0).ravel()
    abs_x[ov:oe] = (x[ov:oe].reshape(N, 2) + pt.model.u0).ravel()
    S[P.wx_slice] = abs_x
    S[P.wy_slice] = res.y
    v0 = np.clip(x[ov : ov + 2], pt.v_lo, pt.v_hi)  # within OSQP's tolerance already; exact here
    return v0 + pt.model.u0, res


def _estimate(P: MpcParams, j: int, S: np.ndarray, y: np.ndarray, u_applied: np.ndarray) -> None:
    """One step of the Kalman filter of point ``j`` over the last MPC period (module docstring)."""
    pt = P.points[j]
    n = P.n
    xe = S[P.xs_slice]
    x0e = np.concatenate([pt.model.x0, np.zeros(2)])
    pred = pt.Ae @ (xe - x0e) + pt.Be @ (u_applied - pt.model.u0)
    innov = y - pt.model.y0 - pt.model.C @ pred[:n]
    S[P.xs_slice] = pred + pt.L @ innov + x0e


def step(P: MpcParams, S: np.ndarray, t: float, y: np.ndarray, r: np.ndarray, fb: np.ndarray, cmd: np.ndarray,
         diag: np.ndarray) -> None:  # fmt: skip
    """Step contract of :mod:`ricsmc.laws._spec` (Python): every M-th period estimate and solve, else hold."""
    n = P.n
    if S[COUNT] <= 0.0:
        j = int(np.argmin(np.abs(P.grid - r[0, 0])))
        if S[N_SOLVE] > 0.0:  # the first period starts from the trim estimate of the design
            _estimate(P, j, S, y, fb[:, FB_U].copy())
        u, res = solve_point(P, j, S, r)
        S[N_SOLVE] += 1.0
        S[N_ITER] = float(res.info.iter)
        if u is None:
            S[N_FAIL] += 1.0
        else:
            S[U_HOLD : U_HOLD + 2] = u
        S[COUNT] = float(P.cfg.period_multiple)
    S[COUNT] -= 1.0
    cmd[0], cmd[1] = S[U_HOLD], S[U_HOLD + 1]
    xe = S[P.xs_slice]
    pm = P.points[0].model
    diag[0, D_SIGMA] = y[0] - r[0, 0]
    diag[1, D_SIGMA] = y[1] - r[1, 0]
    diag[0, D_DHAT], diag[1, D_DHAT] = xe[n], xe[n + 1]
    diag[0, D_TAU] = diag[1, D_TAU] = np.nan
    diag[0, D_RATE], diag[1, D_RATE] = xe[pm.index("dpsi")], xe[pm.index("dphi")]


def design(cfg: MpcConfig, model: DesignModel, ts: float, path: str = "controllers.mpc") -> Design:
    """The bank of QPs on the nominal twin, and the state: trim estimate, held input, warm start at the trim."""
    P = params_for(cfg, model, ts, path)
    n, N = P.n, cfg.horizon
    j = int(np.argmin(np.abs(P.grid - model.y0[0])))
    pm = P.points[j].model
    S = np.zeros(XH + n + 2 + P.nz + P.nc)
    x0 = pm.x0.copy()
    x0[pm.index("psi")] += model.y0[0] - pm.y0[0]
    x0[pm.index("phi")] += model.y0[1] - pm.y0[1]
    S[P.xs_slice] = np.concatenate([x0, np.zeros(2)])
    S[U_HOLD : U_HOLD + 2] = model.u0[:2]
    ox, ov, oe, _ = _layout(n, N)
    wx = np.zeros(P.nz)
    wx[: N * n] = np.tile(x0, N)
    wx[ov:oe] = np.tile(np.asarray(model.u0[:2], dtype=np.float64), N)
    S[P.wx_slice] = wx
    info = {
        "schedule_deg": list(cfg.schedule_deg),
        "mpc_period_s": cfg.period_multiple * ts,
        "horizon_s": cfg.horizon * cfg.period_multiple * ts,
        "qp_variables": P.nz,
        "qp_constraints": P.nc,
        "lqr_gain_at_mpc_rate": [p.K.tolist() for p in P.points],
        "states": list(pm.names),
    }
    return Design(P, S, ActuatorDesign("voltage"), info)


LAW = Law(
    kind="mpc",
    summary="linear MPC baseline: the linearised twin, hard input and soft output limits, offset-free by a "
    "disturbance-estimating Kalman filter, OSQP at a multiple of Ts",
    config=MpcConfig,
    design=design,
    step=step,
    compiled=False,
    module=__name__,
    reference="paper ref. [9]-[11] (MPC on the CE 150); docs/baselines_model_based.md",
    tunable=(
        Tunable("angle_max_deg", 0, 1.0, 60.0),
        Tunable("angle_max_deg", 1, 1.0, 60.0),
        Tunable("input_max", 0, 0.005, 1.0),
        Tunable("input_max", 1, 0.005, 1.0),
    ),
)
