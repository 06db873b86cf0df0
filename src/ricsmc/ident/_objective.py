"""The output-error cost: simulate the twin with candidate parameters on the logged inputs.

Fit grid. A log with row spacing dt is fitted on steps of h = s dt, s = max(1, round(fit_dt / dt)) (fit_dt
default 20 ms, ``FIT_DT``): the input
of fit step j is the mean of the logged inputs over its s rows (exact for inputs that change only at fit
steps, and for the linear motor and reaction filters to first order otherwise), the measurement is the row
at its start. The model state is advanced by ``n_sub`` (default 1) RK4 steps per fit step with the input held and the
stops projected (:func:`ricsmc.sim._kernels.openloop_outputs`), from the logged initial state.

Trajectory terms. For experiment e and channel c (elevation, azimuth) with N_e fit steps::

    NRMSE_ec = sqrt(mean_k (yhat_k - y_k)^2) / s_ec,      s_ec = max(std_k(y_k), 2 deg)

(the floor keeps a channel that barely moves, e.g. the azimuth held at 0, from dominating).

Static terms. A ``static`` experiment is fitted by its settled windows instead (segments where both references
have been held for at least 3 s; the last 40 % of each, kept when the elevation drifts by less than
0.3 deg/s): with the mean inputs and angles of window i the model's steady state has zero acceleration, so
the net torque J_c qddot_c(x_ss(u_i, y_i)) / S_c is the residual (S_c: the prior's rotor torque at the input
limit of axis c). With the Coulomb sign smoothed (tanh) the steady state is exact.

Cost. With weights w (per experiment and channel, :mod:`ricsmc.ident._plans`) and W their sum::

    J = sqrt( sum_ec w_ec NRMSE_ec^2 / W )          (static terms enter the same way)

i.e. the weighted RMS of the per-channel NRMSE; J^2 is the sum of squares of the residual vector
r_eck = sqrt(w_ec / (W N_e)) (yhat - y)/s_ec, which the least-squares polish minimises. A candidate whose
simulation diverges gets the residual 10 (NRMSE 10) on every row after the failure.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._config import ConfigError
from ._data import Experiment
from ._space import ParameterSpace

__all__ = ["Block", "Term", "Objective", "prepare_block", "residuals", "cost", "simulate_block", "NRMSE_FLOOR",
           "PENALTY", "static_windows", "static_rms", "channel_nrmse"]  # fmt: skip

NRMSE_FLOOR = math.radians(2.0)  # rad: smallest normalising scale of a channel
#: s: default fit step. On the CE 150 benchmark twin the RMS replay error at the true parameters rises from
#: 0.0290 to 0.0300 deg (elevation experiment) between 10 and 20 ms, against an encoder-and-noise floor of
#: 0.03 deg; the cost of an evaluation halves.
FIT_DT = 0.02
PENALTY = 10.0  # NRMSE-equivalent residual of the rows after a diverged candidate simulation
SETTLE_MIN = 3.0  # s: a static window needs a reference held this long
HELD_RATE = math.radians(0.05)  # rad/s: a reference moving slower than this is held
SETTLE_KEEP = 0.4  # last fraction of the held segment used
SETTLE_DRIFT = math.radians(0.3)  # rad/s: largest elevation drift of an accepted window


@dataclass(frozen=True)
class Block:
    """One experiment on the fit grid: inputs U (n, 3) held over h, measurements Y (n, 2), start state x0."""

    name: str
    profile: str
    U: np.ndarray
    Y: np.ndarray
    x0: np.ndarray
    h: float
    scale: np.ndarray  # (2,) NRMSE normalisation s_ec [rad]
    windows: np.ndarray  # (m, 5) settled windows: mean u1, u2, u3, psi, phi (static experiments)
    t0: float = 0.0


@dataclass(frozen=True)
class Term:
    """A block in an objective: its weights and whether its trajectory or its settled windows are fitted."""

    block: str
    weights: tuple[float, float]
    static: bool = False


@dataclass(frozen=True)
class Objective:
    """What one evaluation needs besides the data: the base record, the free parameters, the terms."""

    profile: str
    base: Any  # parameter record; the free parameters are replaced by the candidate's
    space: ParameterSpace
    terms: tuple[Term, ...]
    n_sub: int = 1
    torque_scale: tuple[float, float] = (1.0, 1.0)  # S_c of the static terms [N*m]
    total_weight: float = field(default=0.0)

    def __post_init__(self) -> None:
        w = sum(sum(t.weights) for t in self.terms)
        if not w > 0:
            raise ConfigError("the objective has no experiment with a positive weight")
        object.__setattr__(self, "total_weight", float(w))

    def record(self, theta: np.ndarray) -> Any:
        """The base record with the free parameters set to ``theta``."""
        return dataclasses.replace(self.base, **{n: float(v) for n, v in zip(self.space.names, theta, strict=True)})


def static_windows(exp: Experiment) -> np.ndarray:
    """(m, 5) settled windows of a closed-loop static experiment (module docstring); (0, 5) without references.

    A reference is held where it moves by less than 0.05 deg/s (the prefilter approaches a step level
    exponentially); windows within 1 deg of an elevation stop are dropped (a body on a stop is not in a free
    steady state).
    """
    from .._config import build
    from ..plants import get_profile

    ref = exp.ref
    if not np.all(np.isfinite(ref)):
        return np.zeros((0, 5))
    prof = get_profile(exp.profile)
    (lo, hi), _ = prof.output_limits_deg(build(prof.params_type, {**exp.plant, "profile": prof.name}, "plant"))
    held = np.all(np.abs(np.diff(ref, axis=0)) / exp.dt < HELD_RATE, axis=1)
    held = np.concatenate([held, held[-1:]])
    edges = np.flatnonzero(np.diff(np.concatenate([[0], held.astype(np.int8), [0]])))
    out = []
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        if (b - a) * exp.dt < SETTLE_MIN:
            continue
        k0 = b - max(int(round(SETTLE_KEEP * (b - a))), 3)
        t = exp.t[k0:b]
        psi = exp.y[k0:b, 0]
        slope = np.polyfit(t - t[0], psi, 1)[0]
        near_stop = min(abs(math.degrees(psi.mean()) - lo), abs(math.degrees(psi.mean()) - hi)) < 1.0
        if abs(slope) > SETTLE_DRIFT or near_stop:
            continue
        out.append([*exp.u[k0:b].mean(axis=0), *exp.y[k0:b].mean(axis=0)])
    return np.array(out, dtype=np.float64).reshape(-1, 5)


def prepare_block(exp: Experiment, fit_dt: float | None = None) -> Block:
    """The experiment on the fit grid (module docstring); ``fit_dt`` default max(dt, FIT_DT)."""
    step = max(exp.dt, FIT_DT) if fit_dt is None else float(fit_dt)
    if not step > 0:
        raise ConfigError(f"fit_dt must be > 0 s, got {fit_dt!r}")
    s = max(1, int(round(step / exp.dt)))
    n = exp.u.shape[0] // s
    if n < 2:
        raise ConfigError(f"{exp.path}: {exp.u.shape[0]} rows make fewer than 2 fit steps of {s * exp.dt:g} s")
    U = exp.u[: n * s].reshape(n, s, 3).mean(axis=1)
    Y = np.ascontiguousarray(exp.y[: n * s : s])
    scale = np.maximum(Y.std(axis=0), NRMSE_FLOOR)
    return Block(exp.name, exp.profile, np.ascontiguousarray(U), Y, exp.x0.copy(), s * exp.dt, scale,
                 static_windows(exp), float(exp.t[0]))  # fmt: skip


# ------------------------------------------------------------------------------------------------- model
_KMOD: dict[str, Any] = {}


def kernels(profile: str) -> Any:
    """The generated kernel module of ``profile`` (compiled once per process, cached on disk)."""
    if profile not in _KMOD:
        from .._jit import plant_kernels
        from ..plants import get_profile

        _KMOD[profile] = plant_kernels(get_profile(profile).kernel_module)
    return _KMOD[profile]


def simulate_block(block: Block, rec: Any, n_sub: int = 1) -> np.ndarray:
    """(n, 2) model angles of ``block`` with the parameter record ``rec`` (NaN after a divergence)."""
    from ..plants import get_profile

    prof = get_profile(block.profile)
    Y = np.empty_like(block.Y)
    kernels(block.profile).openloop_outputs(block.x0, block.U, prof.pack(rec), prof.state_bounds(rec), block.h,
                                            int(n_sub), Y)  # fmt: skip
    return Y


def _hook(profile: str, name: str) -> Any:
    """The profile's identification hook ``name`` (ConfigError when the profile has none)."""
    from ..plants import get_profile

    fn = getattr(get_profile(profile), name)
    if fn is None:
        raise ConfigError(f"static experiments are not supported for profile {profile!r} (its record has no {name})")
    return fn


def steady_state(profile: str, rec: Any, u: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Plant state at rest at user angles ``y`` with the motors settled at the constant inputs ``u``
    (``PlantProfile.rest`` and ``settle_motors``)."""
    from ..plants import get_profile

    prof = get_profile(profile)
    x = prof.rest(rec, float(y[0]), float(y[1]), float(u[2]) if prof.has_ballast else 0.0)
    _hook(profile, "settle_motors")(rec, u, x)
    return x


def inertias(profile: str, rec: Any, psi: float) -> tuple[float, float]:
    """Inertias (elevation, azimuth) of the two axes at user elevation ``psi`` [rad] (``axis_inertias``)."""
    return _hook(profile, "axis_inertias")(rec, psi)  # type: ignore[no-any-return]


def torque_scale(profile: str, rec: Any) -> tuple[float, float]:
    """S_c of the static residuals: the rotor torque of each axis at its upper input limit [N*m]
    (``torque_scale`` of the profile)."""
    return _hook(profile, "torque_scale")(rec)  # type: ignore[no-any-return]


def _static_residual(block: Block, tscale: tuple[float, float], rec: Any, kp: Any) -> np.ndarray:
    km = kernels(block.profile)
    out = np.empty(block.windows.shape[0] * 2)
    xd = np.empty(len(block.x0))
    dtq = np.zeros(2)
    for i, w in enumerate(block.windows):
        x = steady_state(block.profile, rec, w[:3], w[3:5])
        km.rhs_py(0.0, x, np.ascontiguousarray(w[:3]), kp, dtq, xd)
        j1, j2 = inertias(block.profile, rec, float(w[3]))
        out[2 * i] = j1 * xd[1] / tscale[0]  # elevation net torque (state index 1: its rate)
        out[2 * i + 1] = j2 * xd[3] / tscale[1]
    return out


def residuals(blocks: dict[str, Block], obj: Objective, z: np.ndarray) -> np.ndarray:
    """The residual vector r(z) of the module docstring (finite)."""
    from ..plants import get_profile

    theta = obj.space.to_theta(z)
    rec = obj.record(theta)
    prof = get_profile(obj.profile)
    kp = prof.pack(rec)
    parts = []
    W = obj.total_weight
    for term in obj.terms:
        b = blocks[term.block]
        w = np.asarray(term.weights, dtype=np.float64)
        if term.static:
            m = b.windows.shape[0]
            if m == 0:
                continue
            rs = _static_residual(b, obj.torque_scale, rec, kp).reshape(m, 2)
            parts.append((rs * np.sqrt(w / (W * m))).reshape(-1))
            continue
        Y = simulate_block(b, rec, obj.n_sub)
        e = (Y - b.Y) / b.scale
        e[~np.isfinite(e)] = PENALTY
        parts.append((e * np.sqrt(w / (W * b.Y.shape[0]))).reshape(-1))
    r: np.ndarray = np.concatenate(parts) if parts else np.zeros(1)
    r[~np.isfinite(r)] = PENALTY
    return r


def cost(blocks: dict[str, Block], obj: Objective, z: np.ndarray) -> float:
    """J(z) = ||r(z)||: the weighted RMS of the per-channel NRMSE."""
    r = residuals(blocks, obj, z)
    return float(math.sqrt(float(r @ r)))


def channel_nrmse(block: Block, rec: Any, n_sub: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(NRMSE (2,), fit percent (2,)) of the block's trajectory: fit = 100 (1 - ||yhat - y|| / ||y - mean y||)."""
    Y = simulate_block(block, rec, n_sub)
    err = Y - block.Y
    err = np.where(np.isfinite(err), err, PENALTY * block.scale[None, :])
    rms = np.sqrt(np.mean(err**2, axis=0))
    dev = np.sqrt(np.mean((block.Y - block.Y.mean(axis=0)) ** 2, axis=0))
    fit = 100.0 * (1.0 - rms / np.maximum(dev, 1e-12))
    return rms / block.scale, fit


def static_rms(block: Block, rec: Any, tscale: tuple[float, float]) -> np.ndarray:
    """(2,) RMS over the settled windows of the net torque / S_c of each axis (NaN without windows)."""
    from ..plants import get_profile

    if block.windows.shape[0] == 0:
        return np.full(2, np.nan)
    r = _static_residual(block, tscale, rec, get_profile(block.profile).pack(rec)).reshape(-1, 2)
    return np.sqrt(np.mean(r**2, axis=0))
