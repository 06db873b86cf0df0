"""The reference prefilter recurrence, compiled (used by the kernel template and by ``prefilter`` directly)."""

from numba import njit


@njit(inline="always")
def prefilter_recurrence(ad, bd, x, r, out):
    """x <- ad x + bd r_k over a chunk, ``ad`` (3, 3), ``bd`` (3,); ``out[k]`` = x before the update."""
    for k in range(r.shape[0]):
        out[k, 0] = x[0]
        out[k, 1] = x[1]
        out[k, 2] = x[2]
        xn0 = ad[0, 0] * x[0] + ad[0, 1] * x[1] + ad[0, 2] * x[2] + bd[0] * r[k]
        xn1 = ad[1, 0] * x[0] + ad[1, 1] * x[1] + ad[1, 2] * x[2] + bd[1] * r[k]
        xn2 = ad[2, 0] * x[0] + ad[2, 1] * x[1] + ad[2, 2] * x[2] + bd[2] * r[k]
        x[0], x[1], x[2] = xn0, xn1, xn2


@njit
def prefilter_run(ad, bd, x, r, out):
    """:func:`prefilter_recurrence` as a callable kernel (not cached; the simulator passes the cached copy of
    its generated kernel module)."""
    prefilter_recurrence(ad, bd, x, r, out)
