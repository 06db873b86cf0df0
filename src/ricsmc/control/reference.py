"""Smooth reference generation supplying q, dq, ddq (model_facts §4: a raw step has no ddq).

A raw signal r(t) (constant, steps, sine, ramp or CSV samples held) passes through the critically damped
third-order prefilter F(s) = w^3 / (s + w)^3, whose states are q_ref, dq_ref, ddq_ref. The filter is
discretised exactly for a ZOH input at the sample time (matrix exponential), so q_ref is C^1 and ddq_ref
continuous; the prefilter starts at rest at the initial plant angle.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg
from numba import njit

from .._config import ConfigError, param

__all__ = ["AxisReference", "raw_signal", "prefilter", "axis_reference"]


@dataclass(frozen=True)
class AxisReference:
    """Reference of one axis (TOML table ``[reference.psi]`` or ``[reference.phi]``), Table I angles."""

    kind: str = param("constant", doc="raw signal", choices=("constant", "steps", "sine", "ramp", "csv"))
    values_deg: tuple[float, ...] = param((0.0,), "deg", -180.0, 180.0, "step levels (steps) or the constant")
    times: tuple[float, ...] = param((0.0,), "s", 0.0, 1e6, "step instants, one per level (steps)")
    offset_deg: float = param(0.0, "deg", -180.0, 180.0, "sine offset / ramp start")
    amplitude_deg: float = param(0.0, "deg", 0.0, 180.0, "sine amplitude")
    frequency_hz: float = param(0.02, "Hz", 0.0, 100.0, "sine frequency")
    slope_deg_s: float = param(0.0, "deg/s", -100.0, 100.0, "ramp slope (clipped at the output limits)")
    csv_path: str = param("", doc="CSV file with columns t [s], value_deg [deg] (csv), held between rows")
    smoothing: float = param(2.0, "rad/s", 0.01, 1000.0, "prefilter bandwidth w of w^3/(s+w)^3")


def _read_csv(path: str) -> tuple[np.ndarray, np.ndarray]:
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"reference csv_path {path!r} does not exist")
    ts, vs = [], []
    with p.open(newline="") as fh:
        for row in csv.DictReader(fh):
            try:
                ts.append(float(row["t"]))
                vs.append(float(row["value_deg"]))
            except (KeyError, ValueError) as exc:
                raise ConfigError(f"reference csv {path!r} needs numeric columns t, value_deg: {exc}") from exc
    if not ts:
        raise ConfigError(f"reference csv {path!r} has no rows")
    return np.asarray(ts), np.asarray(vs)


def raw_signal(ref: AxisReference, t: np.ndarray, lo_deg: float, hi_deg: float, path: str) -> np.ndarray:
    """Raw reference [rad] on the grid ``t``; levels outside [lo_deg, hi_deg] are an error naming ``path``."""
    if ref.kind == "constant":
        v = np.full_like(t, ref.values_deg[0])
    elif ref.kind == "steps":
        if len(ref.times) != len(ref.values_deg):
            raise ConfigError(
                f"{path}.times and {path}.values_deg must have equal length, got {len(ref.times)} and "
                f"{len(ref.values_deg)}"
            )
        if any(b < a for a, b in zip(ref.times, ref.times[1:], strict=False)):
            raise ConfigError(f"{path}.times must be non-decreasing")
        idx = np.searchsorted(np.asarray(ref.times), t, side="right") - 1
        v = np.where(idx >= 0, np.asarray(ref.values_deg)[np.clip(idx, 0, None)], ref.values_deg[0])
    elif ref.kind == "sine":
        v = ref.offset_deg + ref.amplitude_deg * np.sin(2 * math.pi * ref.frequency_hz * t)
    elif ref.kind == "ramp":
        v = np.clip(ref.offset_deg + ref.slope_deg_s * t, lo_deg, hi_deg)
    else:
        tc, vc = _read_csv(ref.csv_path)
        idx = np.clip(np.searchsorted(tc, t, side="right") - 1, 0, None)
        v = vc[idx]
    if v.size and (v.min() < lo_deg - 1e-9 or v.max() > hi_deg + 1e-9):
        raise ConfigError(
            f"{path} must stay within the output range [{lo_deg:g}, {hi_deg:g}] deg, got [{v.min():g}, {v.max():g}] deg"
        )
    return np.radians(v)


@njit(cache=True)
def _run_filter(ad, bd, x0, r, out):
    x = x0.copy()
    for k in range(r.shape[0]):
        out[k, 0] = x[0]
        out[k, 1] = x[1]
        out[k, 2] = x[2]
        xn0 = ad[0, 0] * x[0] + ad[0, 1] * x[1] + ad[0, 2] * x[2] + bd[0] * r[k]
        xn1 = ad[1, 0] * x[0] + ad[1, 1] * x[1] + ad[1, 2] * x[2] + bd[1] * r[k]
        xn2 = ad[2, 0] * x[0] + ad[2, 1] * x[1] + ad[2, 2] * x[2] + bd[2] * r[k]
        x[0], x[1], x[2] = xn0, xn1, xn2


def prefilter(r: np.ndarray, w: float, ts: float, q0: float) -> np.ndarray:
    """(N, 3) array of q, dq, ddq from raw samples ``r`` through w^3/(s+w)^3, ZOH-exact at ``ts``."""
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-(w**3), -3 * w**2, -3 * w]])
    b = np.array([0.0, 0.0, w**3])
    m = np.zeros((4, 4))
    m[:3, :3] = a * ts
    m[:3, 3] = b * ts
    e = scipy.linalg.expm(m)
    out = np.empty((r.shape[0], 3))
    _run_filter(e[:3, :3].copy(), e[:3, 3].copy(), np.array([q0, 0.0, 0.0]), np.ascontiguousarray(r), out)
    return out


def axis_reference(ref: AxisReference, t: np.ndarray, ts: float, q0: float, lo_deg: float, hi_deg: float,
                   path: str) -> np.ndarray:  # fmt: skip
    """Smooth (N, 3) reference q, dq, ddq [rad, rad/s, rad/s^2] for one axis."""
    return prefilter(raw_signal(ref, t, lo_deg, hi_deg, path), ref.smoothing, ts, q0)
