"""Design models of the linear baselines (LQG, PLQ, MPC): the twin's own kernel, linearised and discretised.

Every model-based baseline takes its model from :func:`ricsmc.linearize.linearize` on the *nominal* parameter
record of the scenario (``DesignModel.params``): the full MIMO model with the motors, the reaction coupling and
the gyroscopic term, computed from the kernel the twin integrates, never typed by hand. In deviations from the
trimmed rest point (x0, u0, y0)::

    dx/dt = A dx + B du + E dtau,   dy = C dx          (E: external torques on the two axes)

States no input can move (the CE 150 ballast servo x_b, driven by u3 alone and held at its trim) are dropped:
their row of [A B E] is zero but for the diagonal. The ZOH discretisation at the sample time h is exact
(:func:`zoh`); white process noise of intensity W on the inputs E is discretised by Van Loan's method
(:func:`zoh_noise`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numba import njit

from .._config import ConfigError
from ..linearize import linearize
from ._spec import DesignModel

__all__ = [
    "PlantModel",
    "plant_model",
    "zoh",
    "zoh_noise",
    "schedule_models",
    "bryson",
    "check_schedule",
    "segment",
    "lerp",
]


@dataclass(frozen=True)
class PlantModel:
    """The reduced continuous model of the nominal twin at one rest point (deviation coordinates)."""

    psi: float  # rad, user-frame elevation of the rest point
    A: np.ndarray  # (n, n)
    B: np.ndarray  # (n, 2) inputs u1, u2 [MU | V]
    E: np.ndarray  # (n, 2) external torques on the elevation and azimuth [N*m]
    C: np.ndarray  # (2, n) user-frame angles
    x0: np.ndarray  # (n,) trimmed state, kernel frame
    u0: np.ndarray  # (2,) trim inputs
    y0: np.ndarray  # (2,) user-frame angles of the rest point
    names: tuple[str, ...]  # the kept states, named as the profile names them

    @property
    def n(self) -> int:
        return self.A.shape[0]

    def index(self, name: str) -> int:
        """Position of the state ``name`` in the reduced model."""
        return self.names.index(name)


def plant_model(model: DesignModel, psi: float, path: str) -> PlantModel:
    """Linearise the nominal twin about rest at user-frame elevation ``psi`` [rad] (azimuth 0, ballast at u3 of
    the run's start), Coulomb friction left out (:func:`ricsmc.linearize.linearize`), autonomous states dropped.

    A point that cannot be linearised (outside the output range, untrimmable, a trim input on its limit) raises
    ConfigError naming ``path``.
    """
    prof = model.profile
    op = (psi, 0.0, float(model.u0[2])) if prof.has_ballast else (psi, 0.0)
    try:
        sys = linearize(model.params, op, disturbance_inputs=True)
    except ConfigError as exc:
        raise ConfigError(f"{path} = {math.degrees(psi):g} deg: {exc}"[:600]) from None
    A, BE, C = np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C)
    n = A.shape[0]
    keep = [j for j in range(n) if np.any(np.delete(A[j], j) != 0.0) or np.any(BE[j] != 0.0)]
    info = sys.linearization
    ix = np.ix_(keep, keep)
    return PlantModel(
        psi=float(psi), A=A[ix].copy(), B=BE[keep, :2].copy(), E=BE[keep, 2:4].copy(), C=C[:, keep].copy(),
        x0=np.asarray(info.x0, dtype=np.float64)[keep].copy(), u0=np.asarray(info.u0[:2], dtype=np.float64).copy(),
        y0=np.asarray(info.y0, dtype=np.float64).copy(), names=tuple(sys.state_labels[j] for j in keep),
    )  # fmt: skip


def zoh(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretisation: Ad = exp(A h), Bd = int_0^h exp(A s) ds B (one matrix exponential)."""
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = a * h, b * h
    e = scipy.linalg.expm(big)
    return e[:n, :n].copy(), e[:n, n:].copy()


def zoh_noise(a: np.ndarray, g: np.ndarray, w: np.ndarray, h: float) -> np.ndarray:
    """Covariance Qd = int_0^h exp(A s) G W G' exp(A' s) ds of white noise of intensity W entering through G,
    accumulated over one period (Van Loan 1978), symmetrised."""
    n = a.shape[0]
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n], big[:n, n:], big[n:, n:] = -a * h, g @ w @ g.T * h, a.T * h
    e = scipy.linalg.expm(big)
    ad = e[n:, n:].T
    qd = ad @ e[:n, n:]
    return 0.5 * (qd + qd.T)


def check_schedule(values_deg: Sequence[float], path: str) -> np.ndarray:
    """Strictly increasing design elevations [deg] -> rad; ConfigError naming ``path`` otherwise."""
    grid = np.radians(np.asarray(values_deg, dtype=np.float64))
    if grid.size < 1 or grid.size > 16:
        raise ConfigError(f"{path} must have 1 to 16 elevations, got {grid.size}")
    if np.any(np.diff(grid) <= 0.0):
        raise ConfigError(f"{path} must be strictly increasing, got {list(values_deg)}")
    return grid


def schedule_models(model: DesignModel, values_deg: Sequence[float], path: str) -> list[PlantModel]:
    """One :class:`PlantModel` per design elevation of ``values_deg`` (``path[i]`` named on failure)."""
    grid = check_schedule(values_deg, path)
    out = [plant_model(model, float(psi), f"{path}[{i}]") for i, psi in enumerate(grid)]
    if len({m.names for m in out}) != 1:  # the same states everywhere (a state idle at one point only)
        raise ConfigError(f"{path}: the linear models of the design points keep different states")
    return out


def bryson(pm: PlantModel, angle_max_deg: Sequence[float], rate_max_deg: Sequence[float]) -> np.ndarray:
    """Bryson's rule on the plant states: Q_ii = 1 / x_i,max^2 for the angles and rates, 0 for the rest [1/rad^2,
    s^2/rad^2]."""
    q = np.zeros(pm.n)
    for i, (ang, rate) in enumerate((("psi", "dpsi"), ("phi", "dphi"))):
        q[pm.index(ang)] = 1.0 / math.radians(angle_max_deg[i]) ** 2
        q[pm.index(rate)] = 1.0 / math.radians(rate_max_deg[i]) ** 2
    return np.diag(q)


@njit(inline="always")
def segment(grid, s):
    """Index j and weight a of the linear interpolation at ``s`` between grid[j] and grid[j + 1] (clipped)."""
    n = grid.shape[0]
    if n == 1 or s <= grid[0]:
        return 0, 0.0
    if s >= grid[n - 1]:
        return n - 2, 1.0
    j = 0
    while grid[j + 1] < s:
        j += 1
    return j, (s - grid[j]) / (grid[j + 1] - grid[j])


@njit(inline="always")
def lerp(tab, j, a, n1):
    """(1 - a) tab[j] + a tab[j + 1] (tab[j] when n1 == 1) as a new array."""
    if n1 == 1 or a == 0.0:
        return tab[j].copy()
    return (1.0 - a) * tab[j] + a * tab[j + 1]
