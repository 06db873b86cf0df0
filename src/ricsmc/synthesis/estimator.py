"""Velocity estimation from the encoder angle: a second-order filtered derivative.

    v_hat(s) = wf^2 s / (s^2 + 2 zf wf s + wf^2) y(s)

realised as the tracking filter x1' = x2, x2' = wf^2 (y - x1) - 2 zf wf x2 (v_hat = x2), integrated by
semi-implicit Euler at the controller's sample time Ts. With a = wf Ts the discrete characteristic
polynomial is z^2 - (2 - 2 zf a - a^2) z + (1 - 2 zf a); by Jury's test it is stable iff
a < min(1/zf, 2 (sqrt(zf^2 + 1) - zf)) (:func:`velocity_filter_limit`).
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["velocity_filter_update", "velocity_filter_limit"]


@njit(inline="always")
def velocity_filter_update(x1, x2, y, wf, zf, ts):
    """One step of the filter; returns the new (x1, x2)."""
    x2 = x2 + ts * (wf * wf * (y - x1) - 2.0 * zf * wf * x2)
    x1 = x1 + ts * x2
    return x1, x2


def velocity_filter_limit(zf: float) -> float:
    """Largest stable wf*Ts of the discrete filter for damping ``zf`` (strict bound)."""
    return min(1.0 / zf, 2.0 * (math.sqrt(zf * zf + 1.0) - zf))
