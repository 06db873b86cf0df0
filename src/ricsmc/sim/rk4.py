"""Fixed-step classical Runge-Kutta integrator (order 4) for the plant kernel ``rhs_into(t, x, u, p, out, work)``.

The right-hand side is bound at compile time (inlined) rather than passed as an argument: passing numba
functions as arguments prevents inlining and costs about 40 % of the loop time (benchmarks/README.md).
"""

from __future__ import annotations

from numba import njit

from ..plant.ce150 import rhs_into

__all__ = ["ORDER", "rk4_step"]

ORDER = 4  # declared convergence order; verified by tests/test_integrator.py


@njit(cache=True, inline="always")
def rk4_step(t, x, u, p, h, k1, k2, k3, k4, xt, work):
    """Advance ``x`` in place by one RK4 step of size ``h`` with input ``u`` held constant (ZOH).

    x_{n+1} = x_n + h/6 (k1 + 2 k2 + 2 k3 + k4).
    """
    n = x.shape[0]
    rhs_into(t, x, u, p, k1, work)
    for i in range(n):
        xt[i] = x[i] + 0.5 * h * k1[i]
    rhs_into(t + 0.5 * h, xt, u, p, k2, work)
    for i in range(n):
        xt[i] = x[i] + 0.5 * h * k2[i]
    rhs_into(t + 0.5 * h, xt, u, p, k3, work)
    for i in range(n):
        xt[i] = x[i] + h * k3[i]
    rhs_into(t + h, xt, u, p, k4, work)
    for i in range(n):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
