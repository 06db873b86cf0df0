"""Tracking and control-effort metrics of a closed-loop run, one row per axis.

All quantities are in SI units: errors in rad, time in s, inputs in machine units (MU). Integrals use the
rectangle rule at the sample time Ts (the ZOH value of each period), which is exact for the piecewise-constant
signals the digital controller produces and within O(Ts) of the continuous integral otherwise.

=================  =====================================================================================
key                definition
=================  =====================================================================================
iae                integral of |e| dt [rad s]
ise                integral of e^2 dt [rad^2 s]
itae               integral of t |e| dt [rad s^2]
rms_error          sqrt(mean(e^2)) [rad]
max_abs_error      max |e| [rad]
overshoot          per step of the raw reference: max excursion of the angle beyond the new level, in % of
                   the step size; the maximum over steps (NaN without steps)
settling_time      per step: time from the step until the angle enters and stays within
                   max(2 % of the step size, 0.5 deg) of the new level; the mean over steps [s]
                   (inf when a step never settles within its segment, NaN without steps)
ss_error           mean |e| over the last 10 % of each step segment; the maximum over segments [rad]
control_tv         total variation sum |u[k+1] - u[k]| divided by the duration [MU/s] (chattering)
control_energy     integral of u^2 dt [MU^2 s]
sat_fraction       fraction of samples with u at or beyond a limit (within 1e-9 MU)
=================  =====================================================================================
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["METRIC_COLUMNS", "axis_metrics", "compute_metrics", "AXES"]

#: Columns of ``metrics.csv``, in order (extra keys may follow).
METRIC_COLUMNS = (
    "scenario", "controller", "axis", "iae", "ise", "itae", "rms_error", "max_abs_error", "overshoot",
    "ss_error", "control_tv", "sat_fraction",
)  # fmt: skip

#: Axes of a :class:`~ricsmc.sim.result.SimResult`: (name, error column, input column, limit names).
AXES = (("psi", 0, 0, ("u1_min", "u1_max")), ("phi", 1, 1, ("u2_min", "u2_max")))

SETTLE_REL = 0.02  # settling band, fraction of the step size
SETTLE_MIN = math.radians(0.5)  # rad, smallest settling band
SAT_TOL = 1e-9  # MU


def _finite_prefix(*arrays: np.ndarray) -> int:
    """Length of the longest prefix where every array is finite (a diverged run may end in NaN)."""
    ok = np.ones(arrays[0].shape[0], dtype=bool)
    for a in arrays:
        ok &= np.isfinite(a)
    bad = np.flatnonzero(~ok)
    return int(bad[0]) if bad.size else int(ok.size)


def _segments(t: np.ndarray, step_times: Sequence[float]) -> list[tuple[int, int]]:
    """Index ranges [a, b) between consecutive step times (and from t[0] to the first step)."""
    edges = sorted({int(np.searchsorted(t, s, side="left")) for s in step_times} | {0, t.size})
    return [(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True) if b > a]


def axis_metrics(
    t: np.ndarray,
    e: np.ndarray,
    u: np.ndarray,
    u_min: float,
    u_max: float,
    ref: np.ndarray | None = None,
    step_times: Sequence[float] | None = None,
    step_levels: Sequence[float] | None = None,
) -> dict[str, float]:
    """Metrics of one axis (see the module table for definitions and units).

    Parameters
    ----------
    t : (N,) uniformly spaced sample times [s].
    e : (N,) tracking error q - q_ref [rad].
    u : (N,) commanded input of the axis [MU].
    u_min, u_max : input limits [MU].
    ref : (N,) reference q_ref [rad]; with ``step_times`` it gives the angle q = e + ref for overshoot and
        settling time.
    step_times : instants of the raw reference steps [s]; steps of (near) zero size are ignored.
    step_levels : raw level after each step [rad]; default: ``ref`` at the end of each step's segment.

    Returns
    -------
    dict with keys iae, ise, itae, rms_error, max_abs_error, overshoot, settling_time, ss_error, control_tv,
    control_energy, sat_fraction. Only the finite prefix of the signals is used.
    """
    t = np.asarray(t, dtype=np.float64)
    e = np.asarray(e, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    arrays = [e, u] + ([np.asarray(ref, dtype=np.float64)] if ref is not None else [])
    n = min(_finite_prefix(*arrays), t.size)
    t, e, u = t[:n], e[:n], u[:n]
    nan = float("nan")
    if n == 0:
        keys = ("iae", "ise", "itae", "rms_error", "max_abs_error", "overshoot", "settling_time", "ss_error",
                "control_tv", "control_energy", "sat_fraction")  # fmt: skip
        return dict.fromkeys(keys, nan)
    dt = float(t[1] - t[0]) if n > 1 else 0.0
    ae = np.abs(e)
    out: dict[str, float] = {
        "iae": float(ae.sum() * dt),
        "ise": float((e * e).sum() * dt),
        "itae": float((t * ae).sum() * dt),
        "rms_error": float(np.sqrt(np.mean(e * e))),
        "max_abs_error": float(ae.max()),
    }
    # step response figures
    overshoots: list[float] = []
    settles: list[float] = []
    if ref is not None and step_times is not None and len(step_times) > 0:
        r = np.asarray(ref, dtype=np.float64)[:n]
        q = e + r
        times = [float(s) for s in step_times]
        for i, ts in enumerate(times):
            k0 = int(np.searchsorted(t, ts, side="left"))
            if k0 >= n:
                continue
            k1 = int(np.searchsorted(t, times[i + 1], side="left")) if i + 1 < len(times) else n
            k1 = min(k1, n)
            if k1 <= k0:
                continue
            new = float(step_levels[i]) if step_levels is not None else float(r[k1 - 1])
            if step_levels is not None and i > 0:
                prev = float(step_levels[i - 1])
            else:
                prev = float(r[k0 - 1]) if k0 > 0 else float(q[k0])
            size = new - prev
            if abs(size) < 1e-9:
                continue
            seg = q[k0:k1]
            beyond = (seg - new) * math.copysign(1.0, size)
            overshoots.append(max(0.0, float(beyond.max())) / abs(size) * 100.0)
            band = max(SETTLE_REL * abs(size), SETTLE_MIN)
            outside = np.flatnonzero(np.abs(seg - new) > band)
            if outside.size == 0:
                settles.append(0.0)
            elif outside[-1] == seg.size - 1:
                settles.append(math.inf)
            else:
                settles.append(float(t[k0 + outside[-1] + 1] - t[k0]))
    out["overshoot"] = max(overshoots) if overshoots else nan
    out["settling_time"] = float(np.mean(settles)) if settles else nan
    ss = []
    for a, b in _segments(t, step_times or ()):
        m = max(1, int(round(0.1 * (b - a))))
        ss.append(float(ae[b - m : b].mean()))
    out["ss_error"] = max(ss)
    duration = float(t[-1] - t[0])
    out["control_tv"] = float(np.abs(np.diff(u)).sum() / duration) if duration > 0 else 0.0
    out["control_energy"] = float((u * u).sum() * dt)
    out["sat_fraction"] = float(np.mean((u <= u_min + SAT_TOL) | (u >= u_max - SAT_TOL)))
    return out


def _steps(axis_ref: Any) -> tuple[list[float] | None, list[float] | None]:
    """Step times [s] and levels [rad] of a scenario's axis reference (None unless kind == "steps")."""
    if getattr(axis_ref, "kind", None) != "steps":
        return None, None
    return [float(v) for v in axis_ref.times], [math.radians(v) for v in axis_ref.values_deg]


def compute_metrics(result: Any) -> list[dict[str, Any]]:
    """One metrics row per axis ("psi", "phi") of a :class:`~ricsmc.sim.result.SimResult`.

    Each row starts with ``METRIC_COLUMNS`` followed by settling_time, control_energy and the run status.
    The psi axis uses input u1 and limits u1_min/u1_max of the true plant, phi uses u2 and u2_min/u2_max.
    """
    err = result.error()
    refs = {"psi": result.psi_ref, "phi": result.phi_ref}
    rows = []
    for axis, ie, iu, (lo, hi) in AXES:
        times, levels = _steps(getattr(result.scenario.reference, axis))
        m = axis_metrics(result.t, err[:, ie], result.u[:, iu], getattr(result.true_plant, lo),
                         getattr(result.true_plant, hi), ref=refs[axis], step_times=times,
                         step_levels=levels)  # fmt: skip
        row: dict[str, Any] = {
            "scenario": result.scenario.name,
            "controller": result.controller,
            "axis": axis,
        }
        for k in METRIC_COLUMNS[3:]:
            row[k] = m[k]
        row["settling_time"] = m["settling_time"]
        row["control_energy"] = m["control_energy"]
        row["status"] = result.status
        rows.append(row)
    return rows
