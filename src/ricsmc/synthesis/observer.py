"""Discrete models of the actuator-aware law's design: the extended-state observer of q'' = (tau + d)/a_n and its
gain by pole placement, and the exact ZOH of the motor lags (:mod:`ricsmc.laws.ric_ismc_aware`, the baselines'
shared stage :mod:`ricsmc.laws._baseline`)."""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
import scipy.linalg

from .._config import ConfigError

__all__ = ["observer_gain", "motor_zoh", "observer_model"]


def observer_gain(ad: np.ndarray, omega_o: float, ts: float) -> np.ndarray:
    """Gain L (n,) placing the n eigenvalues of (I - L C) Ad, C = (1, 0, ..., 0), at exp(-omega_o Ts).

    (I - L C) Ad = Ad - L (C Ad): the observer of the pair (Ad, C Ad); Ackermann's formula
    L = phi(Ad) O^-1 e_n with O = [C Ad; C Ad^2; ...; C Ad^n] and phi(z) = (z - p)^n (n = 3 or 4).
    """
    n = ad.shape[0]
    p = math.exp(-omega_o * ts)
    c = np.zeros(n)
    c[0] = 1.0
    rows = [c @ np.linalg.matrix_power(ad, j) for j in range(1, n + 1)]
    obs = np.vstack(rows)
    eye = np.eye(n)
    phi = ad - p * eye
    for _ in range(n - 1):
        phi = phi @ (ad - p * eye)
    e_n = np.zeros(n)
    e_n[-1] = 1.0
    return phi @ np.linalg.solve(obs, e_n)


def _frozen(*arrays: np.ndarray) -> Any:
    """Read-only arrays (results of the cached design functions are shared between calls)."""
    for a in arrays:
        a.setflags(write=False)
    return arrays


@functools.lru_cache(maxsize=64)
def motor_zoh(order: int, t_m: float, gain: float, ts: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact ZOH of gain/(T s + 1)^order with states (first stage, speed): Phi (2, 2), Gamma (2,), and the row
    ``avg`` (3,) giving the mean speed over the period, avg . (first stage, speed, u) = (1/Ts) int w dt.

    ``order = 0`` is an ideal actuator: the speed over the period is gain * u (Phi = 0, Gamma = (0, gain)).
    """
    if order == 0:
        return _frozen(np.zeros((2, 2)), np.array([0.0, gain]), np.array([0.0, 0.0, gain]))
    if order == 2:
        a = np.array([[-1.0 / t_m, 0.0], [1.0 / t_m, -1.0 / t_m]])
        b = np.array([gain / t_m, 0.0])
    elif order == 1:
        a = np.array([[0.0, 0.0], [0.0, -1.0 / t_m]])
        b = np.array([0.0, gain / t_m])
    else:
        raise ConfigError(f"motor_order must be 0, 1 or 2, got {order}")
    # z = (x, u) with u' = 0: z' = M z; [[M, I], [0, 0]] Ts gives exp(M Ts) and int_0^Ts exp(M s) ds
    m = np.zeros((3, 3))
    m[:2, :2], m[:2, 2] = a, b
    big = np.zeros((6, 6))
    big[:3, :3], big[:3, 3:] = m * ts, np.eye(3) * ts
    e = scipy.linalg.expm(big)
    phi, gam = e[:2, :2].copy(), e[:2, 2].copy()
    avg = e[1, 3:6] / ts  # speed row of the integral
    if order == 1:
        phi[0, 0], gam[0] = 1.0, 0.0  # the unused first stage holds
        avg[0] = 0.0
    return _frozen(phi, gam, avg.copy())


@functools.lru_cache(maxsize=64)
def observer_model(a_n: float, ts: float, order: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """ZOH (Ad, Bd) of q'' = (tau + d)/a_n with d' = 0, states (q, q', d) (order 3), or d' = d1, d1' = 0,
    states (q, q', d, d1) (order 4); input tau."""
    if order == 3:
        a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0 / a_n], [0.0, 0.0, 0.0]])
        b = np.array([0.0, 1.0 / a_n, 0.0])
    else:
        a = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0 / a_n, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]])
        b = np.array([0.0, 1.0 / a_n, 0.0, 0.0])
    n = order
    m = np.zeros((n + 1, n + 1))
    m[:n, :n] = a * ts
    m[:n, n] = b * ts
    e = scipy.linalg.expm(m)
    return _frozen(e[:n, :n].copy(), e[:n, n].copy())
