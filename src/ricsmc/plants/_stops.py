"""Mechanical stops of a two-axis rig, shared by the profiles whose state starts (angle 1, rate 1, angle 2,
rate 2): the CE 150 and the TRMS 33-220. Compiled, inlined into each profile's ``apply_stops``."""

from numba import njit

__all__ = ["two_axis_stops"]


@njit(inline="always")
def _axis_stop(x, i, lo, hi, e):
    """Angle ``x[i]`` back onto [lo, hi]; its rate ``x[i + 1]`` into the stop reversed and scaled by ``e``.
    Returns 1 if the stop was hit, else 0."""
    if x[i] < lo:
        x[i] = lo
        if x[i + 1] < 0.0:
            x[i + 1] = -e * x[i + 1]
        return 1
    if x[i] > hi:
        x[i] = hi
        if x[i + 1] > 0.0:
            x[i + 1] = -e * x[i + 1]
        return 1
    return 0


@njit(inline="always")
def two_axis_stops(x, p):
    """Project the state onto the mechanical stops (a hard break after each integration substep).

    ``x[0]``, ``x[2]`` are the two angles and ``x[1]``, ``x[3]`` their rates; ``p`` has ``psi_lo``, ``psi_hi``,
    ``phi_lo``, ``phi_hi`` (kernel frame) and ``restitution``. A body past a stop is put back on it and its
    velocity into the stop is reversed and scaled by the coefficient of restitution (0 = inelastic). Returns 1 if
    a stop was hit, else 0.
    """
    hit_psi = _axis_stop(x, 0, p.psi_lo, p.psi_hi, p.restitution)
    hit_phi = _axis_stop(x, 2, p.phi_lo, p.phi_hi, p.restitution)
    return max(hit_psi, hit_phi)
