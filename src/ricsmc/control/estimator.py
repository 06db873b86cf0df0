"""Velocity estimation from the encoder angle: a second-order filtered derivative.

    v_hat(s) = wf^2 s / (s^2 + 2 zf wf s + wf^2) y(s)

realised as the tracking filter x1' = x2, x2' = wf^2 (y - x1) - 2 zf wf x2 (v_hat = x2), integrated by
semi-implicit Euler at the controller's sample time Ts (stable for wf*Ts < 1; validated at build).
"""

from __future__ import annotations

from numba import njit

__all__ = ["velocity_filter_update"]


@njit(cache=True, inline="always")
def velocity_filter_update(x1, x2, y, wf, zf, ts):
    """One step of the filter; returns the new (x1, x2)."""
    x2 = x2 + ts * (wf * wf * (y - x1) - 2.0 * zf * wf * x2)
    x1 = x1 + ts * x2
    return x1, x2
