"""The integral sliding surface and the switching function.

sigma = e' + 2 Lambda e + Lambda^2 int(e) dt      (paper (5) corrected, model_facts §4)

with e = q - q_ref (3). With this sigma, (8), (9) and (22) hold.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["sliding_variable", "switching"]


@njit(inline="always")
def sliding_variable(e, de, ie, lam):
    """sigma = de + 2 lam e + lam^2 ie  [rad/s]."""
    return de + 2.0 * lam * e + lam * lam * ie


@njit(inline="always")
def switching(sigma, phi_bl):
    """sgn(sigma) when ``phi_bl == 0``; else the boundary layer sat(sigma / phi_bl)."""
    if phi_bl <= 0.0:
        if sigma > 0.0:
            return 1.0
        if sigma < 0.0:
            return -1.0
        return 0.0
    return max(-1.0, min(1.0, sigma / phi_bl)) if math.isfinite(sigma) else sigma
