"""Open-loop input schedule as a controller (for identification and replay).

``cp`` is a (M, 4) table of breakpoints [t, u1, u2, u3] held constant until the next row (ZOH);
``cs`` is a (1, 1) state holding the current row index.
"""

from __future__ import annotations

from numba import njit

__all__ = ["step"]


@njit(cache=True)
def step(cp, cs, t, y, r, u, diag):
    """Controller step contract; see :func:`ricsmc.control.ric_ismc.step`."""
    j = int(cs[0, 0])
    while j + 1 < cp.shape[0] and cp[j + 1, 0] <= t + 1e-12:
        j += 1
    cs[0, 0] = j
    u[0] = cp[j, 1]
    u[1] = cp[j, 2]
    u[2] = cp[j, 3]
    for i in range(diag.shape[0]):
        for c in range(diag.shape[1]):
            diag[i, c] = 0.0
