"""Smooth reference generation supplying q, dq, ddq (model_facts §4: a raw step has no ddq).

A raw signal r(t) (constant, steps, sine, ramp or CSV samples held) passes, optionally, through a command
shaper (a slew-rate limiter, |dr_s/dt| <= R, ``max_rate_deg_s``) and then through the critically damped
third-order prefilter F(s) = w^3 / (s + w)^3, whose states are q_ref, dq_ref, ddq_ref. The filter is
discretised exactly for a ZOH input at the sample time (matrix exponential), so q_ref is C^1 and ddq_ref
continuous; the prefilter starts at rest at the initial plant angle. :class:`ReferenceStream` produces it
chunk by chunk, carrying the filter state, so that a long run never holds its whole reference.

The shaper bounds what the reference asks of the actuators, the same for every controller: the prefilter's
impulse response w^3 t^2 exp(-w t)/2 is positive, so a shaped signal with |dr_s/dt| <= R gives
|dq_ref| <= R and |ddq_ref| <= R max_t w^3 t^2 exp(-w t)/2 = 2 e^-2 w R (at t = 2/w). It starts at the
prefilter's start q0 and moves towards the raw signal by at most R Ts per period; with R = 0 it is off and the
reference is the prefilter of the raw signal, to the last bit. The logged ``psi_ref`` / ``phi_ref`` are the
shaped and filtered references the controller tracked.
"""

from __future__ import annotations

import csv
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg
from numba import njit

from .._config import ConfigError, param

__all__ = [
    "AxisReference",
    "raw_signal",
    "prefilter",
    "discrete_prefilter",
    "ReferenceStream",
    "read_csv",
    "signal_range",
    "MAX_CSV_BYTES",
    "slew_limit",
]

MAX_CSV_BYTES = 16 << 20  # larger input files are refused (they are embedded in every log)


def check_csv_file(path: str, where: str) -> Path:
    """The file of a ``csv_path`` field: a regular text file of at most MAX_CSV_BYTES (ConfigError otherwise)."""
    p = Path(path)
    try:
        regular = p.is_file()
        if regular:
            size = p.stat().st_size
            with p.open("rb") as fh:
                head = fh.read(4096)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{where}.csv_path {path[:200]!r} cannot be read: {exc}") from None
    if not regular:
        raise ConfigError(f"{where}.csv_path {path[:200]!r} does not exist or is not a regular file")
    if size > MAX_CSV_BYTES:
        raise ConfigError(f"{where}.csv_path {path!r} is {size} bytes; input files must be at most {MAX_CSV_BYTES}")
    if b"\0" in head:
        raise ConfigError(f"{where}.csv_path {path!r} is not a text file (it contains NUL bytes)")
    return p


@dataclass(frozen=True)
class AxisReference:
    """Reference of one axis (TOML table ``[reference.psi]`` or ``[reference.phi]``), user-frame angles."""

    kind: str = param("constant", doc="raw signal", choices=("constant", "steps", "sine", "ramp", "csv"))
    values_deg: tuple[float, ...] = param((0.0,), "deg", -180.0, 180.0, "step levels (steps) or the constant")
    times: tuple[float, ...] = param((0.0,), "s", 0.0, 1e6, "step instants, one per level (steps)")
    offset_deg: float = param(0.0, "deg", -180.0, 180.0, "sine offset / ramp start")
    amplitude_deg: float = param(0.0, "deg", 0.0, 180.0, "sine amplitude")
    frequency_hz: float = param(0.02, "Hz", 0.0, 100.0, "sine frequency")
    slope_deg_s: float = param(0.0, "deg/s", -100.0, 100.0, "ramp slope (clipped at the output limits)")
    csv_path: str = param("", doc="CSV file with columns t [s], value_deg [deg] (csv), held between rows")
    smoothing: float = param(2.0, "rad/s", 0.01, 1000.0, "prefilter bandwidth w of w^3/(s+w)^3")
    max_rate_deg_s: float = param(0.0, "deg/s", 0.0, 1e4, "command shaper: slew-rate limit R of the raw signal "
                                  "before the prefilter (|dq_ref| <= R); 0 = off")  # fmt: skip

    def check(self, path: str) -> None:
        """Cross-field checks: at least one level; for steps one instant per level, non-decreasing."""
        if not self.values_deg:
            raise ConfigError(f"{path}.values_deg must have at least one element")
        if self.kind == "steps":
            if len(self.times) != len(self.values_deg):
                raise ConfigError(
                    f"{path}.times and {path}.values_deg must have equal length, got {len(self.times)} and "
                    f"{len(self.values_deg)}"
                )
            if any(b < a for a, b in zip(self.times, self.times[1:], strict=False)):
                raise ConfigError(f"{path}.times must be non-decreasing")


def read_csv(path: str, where: str = "reference") -> tuple[np.ndarray, np.ndarray]:
    """Columns t [s] and value_deg [deg] of a reference CSV file."""
    p = check_csv_file(path, where)
    ts, vs = [], []
    try:
        with p.open(newline="", encoding="utf-8") as fh:
            for row in csv.DictReader(fh):
                ts.append(float(row["t"]))
                vs.append(float(row["value_deg"]))
    except (KeyError, ValueError, TypeError, UnicodeDecodeError, csv.Error, OSError) as exc:
        raise ConfigError(f"{where}.csv_path {path!r} needs numeric columns t, value_deg: {exc}"[:400]) from None
    if not ts:
        raise ConfigError(f"{where}.csv_path {path!r} has no rows")
    t, v = np.asarray(ts), np.asarray(vs)
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
        raise ConfigError(f"{where}.csv_path {path!r} has non-finite values")
    return t, v


def raw_signal(ref: AxisReference, t: np.ndarray, lo_deg: float, hi_deg: float, path: str,
               table: tuple[np.ndarray, np.ndarray] | None = None, check: bool = True) -> np.ndarray:  # fmt: skip
    """Raw reference [rad] on the grid ``t``; levels outside [lo_deg, hi_deg] are an error naming ``path``.

    ``table`` is the (t, value_deg) content of a CSV reference, read once by the caller (read here if None).
    """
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
        tc, vc = table if table is not None else read_csv(ref.csv_path, path)
        idx = np.clip(np.searchsorted(tc, t, side="right") - 1, 0, None)
        v = vc[idx]
    if check and v.size:
        _check_range(path, float(v.min()), float(v.max()), lo_deg, hi_deg)
    return np.radians(v)


def _check_range(path: str, vmin: float, vmax: float, lo_deg: float, hi_deg: float) -> None:
    if vmin < lo_deg - 1e-9 or vmax > hi_deg + 1e-9:
        raise ConfigError(f"{path} must stay within the output range [{lo_deg:g}, {hi_deg:g}] deg, got "
                          f"[{vmin:g}, {vmax:g}] deg")  # fmt: skip


def signal_range(ref: AxisReference, table: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[float, float]:
    """Smallest and largest raw value [deg] the signal takes at any time (ramps: before clipping)."""
    if ref.kind == "constant":
        return ref.values_deg[0], ref.values_deg[0]
    if ref.kind == "steps":
        return min(ref.values_deg), max(ref.values_deg)
    if ref.kind == "sine":
        return ref.offset_deg - ref.amplitude_deg, ref.offset_deg + ref.amplitude_deg
    if ref.kind == "ramp":
        return ref.offset_deg, ref.offset_deg
    assert table is not None
    return float(table[1].min()), float(table[1].max())


def discrete_prefilter(w: float, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH-exact (Ad, Bd) of w^3/(s+w)^3 with states (q, dq, ddq) (fresh copies of a cached result)."""
    ad, bd = _discrete_prefilter(float(w), float(ts))
    return ad.copy(), bd.copy()


@functools.lru_cache(maxsize=64)
def _discrete_prefilter(w: float, ts: float) -> tuple[np.ndarray, np.ndarray]:
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-(w**3), -3 * w**2, -3 * w]])
    b = np.array([0.0, 0.0, w**3])
    m = np.zeros((4, 4))
    m[:3, :3] = a * ts
    m[:3, 3] = b * ts
    e = scipy.linalg.expm(m)
    return e[:3, :3].copy(), e[:3, 3].copy()


@njit(cache=True)
def slew_limit(r: np.ndarray, x0: float, step: float, out: np.ndarray) -> float:
    """Command shaper: out[k] = out[k-1] + clip(r[k] - out[k-1], -step, step), out[-1] = x0; returns out[-1].

    ``step`` = R Ts, the largest change per period."""
    x = x0
    for k in range(r.shape[0]):
        d = r[k] - x
        if d > step:
            d = step
        elif d < -step:
            d = -step
        x += d
        out[k] = x
    return x


def _default_run() -> Callable[..., None]:
    from ..blocks.prefilter import prefilter_run

    return prefilter_run


def prefilter(r: np.ndarray, w: float, ts: float, q0: float) -> np.ndarray:
    """(N, 3) array of q, dq, ddq from raw samples ``r`` through w^3/(s+w)^3, ZOH-exact at ``ts``."""
    ad, bd = discrete_prefilter(w, ts)
    out = np.empty((r.shape[0], 3))
    _default_run()(ad, bd, np.array([q0, 0.0, 0.0]), np.ascontiguousarray(r, dtype=np.float64), out)
    return out


class ReferenceStream:
    """Smoothed reference of one axis, produced chunk by chunk with the prefilter state carried over."""

    def __init__(self, ref: AxisReference, ts: float, q0: float, lo_deg: float, hi_deg: float, path: str,
                 run: Callable[..., None] | None = None):  # fmt: skip
        self.ref, self.lo, self.hi, self.path = ref, lo_deg, hi_deg, path
        self.ad, self.bd = discrete_prefilter(ref.smoothing, ts)
        self.x = np.array([q0, 0.0, 0.0])
        self.slew_step = math.radians(ref.max_rate_deg_s) * ts  # rad per period; 0 = no shaper
        self.shaped = q0  # the shaper's output at the last period
        self.table = read_csv(ref.csv_path, path) if ref.kind == "csv" else None
        self.run = run or _default_run()
        raw_signal(ref, np.zeros(1), lo_deg, hi_deg, path, self.table)  # validates the spec
        _check_range(path, *signal_range(ref, self.table), lo_deg, hi_deg)

    def chunk(self, t: np.ndarray) -> np.ndarray:
        """(m, 3) q, dq, ddq [rad, rad/s, rad/s^2] at the times ``t`` of the next chunk."""
        r = raw_signal(self.ref, t, self.lo, self.hi, self.path, self.table, check=False)
        if self.slew_step > 0.0:
            shaped = np.empty_like(r)
            self.shaped = slew_limit(np.ascontiguousarray(r), self.shaped, self.slew_step, shaped)
            r = shaped
        out = np.empty((t.shape[0], 3))
        self.run(self.ad, self.bd, self.x, np.ascontiguousarray(r), out)
        return out


def axis_reference(ref: AxisReference, t: np.ndarray, ts: float, q0: float, lo_deg: float, hi_deg: float,
                   path: str) -> np.ndarray:  # fmt: skip
    """Smooth (N, 3) reference q, dq, ddq for one axis over the whole grid ``t``."""
    return ReferenceStream(ref, ts, q0, lo_deg, hi_deg, path).chunk(t)
