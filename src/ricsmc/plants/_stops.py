"""Mechanical stops of a two-axis rig, shared by the profiles whose state starts (angle 1, rate 1, angle 2,
rate 2): the CE 150 and the TRMS 33-220. Compiled, inlined into each profile's ``apply_stops``."""

from numba import njit

__all__ = ["two_axis_stops"]


@njit(inline="always")
def two_axis_stops(x, p):
    """Project the state onto the mechanical stops (a hard break after each integration substep).

    ``x[0]``, ``x[2]`` are the two angles and ``x[1]``, ``x[3]`` their rates; ``p`` has ``psi_lo``, ``psi_hi``,
    ``phi_lo``, ``phi_hi`` (kernel frame) and ``restitution``. A body past a stop is put back on it and its
    velocity into the stop is reversed and scaled by the coefficient of restitution (0 = inelastic). Returns 1 if
    a stop was hit, else 0.
    """
    hit = 0
    e = p.restitution
    if x[0] < p.psi_lo:
        x[0] = p.psi_lo
        if x[1] < 0.0:
            x[1] = -e * x[1]
        hit = 1
    elif x[0] > p.psi_hi:
        x[0] = p.psi_hi
        if x[1] > 0.0:
            x[1] = -e * x[1]
        hit = 1
    if x[2] < p.phi_lo:
        x[2] = p.phi_lo
        if x[3] < 0.0:
            x[3] = -e * x[3]
        hit = 1
    elif x[2] > p.phi_hi:
        x[2] = p.phi_hi
        if x[3] > 0.0:
            x[3] = -e * x[3]
        hit = 1
    return hit
