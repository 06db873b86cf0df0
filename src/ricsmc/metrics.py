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
hf_rms             RMS of the high-frequency part of u: u - u[0] through a 4th-order Butterworth high-pass
                   at 5 Hz (bilinear, zero initial state) [MU]; NaN when 1/Ts <= 10 Hz
stop_time          time with mechanical stop contact [s] (per run, the same on both rows)
sliding_fraction   fraction of periods with |sigma| within the law's sliding band (``sigma_band`` of its
                   design), excluding 2 s after each reference step; NaN for laws without a band
=================  =====================================================================================

The metrics of a run are accumulated inside the compiled loop (:mod:`ricsmc.blocks.metrics_kernel`), every
period, whatever the log rate; :func:`axis_metrics` computes the same from full-rate arrays with numpy.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["METRIC_COLUMNS", "METRIC_KEYS", "WINDOW_KEYS", "STEP_KEYS", "axis_metrics", "compute_metrics", "AXES",
           "MetricPlan", "hf_sos", "HF_CUTOFF_HZ", "SIGMA_GRACE", "default_windows"]  # fmt: skip

#: Columns of ``metrics.csv``, in order (extra keys may follow).
METRIC_COLUMNS = (
    "scenario", "controller", "axis", "iae", "ise", "itae", "rms_error", "max_abs_error", "overshoot",
    "ss_error", "control_tv", "sat_fraction", "hf_rms",
)  # fmt: skip
#: Every metric of one axis, in order.
METRIC_KEYS = ("iae", "ise", "itae", "rms_error", "max_abs_error", "overshoot", "settling_time", "ss_error",
               "control_tv", "control_energy", "sat_fraction", "hf_rms", "stop_time", "sliding_fraction")  # fmt: skip
HF_CUTOFF_HZ = 5.0
HF_ORDER = 4
SIGMA_GRACE = 2.0  # s after each reference step left out of the sliding fraction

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


def _grid_index(n: int, ts: float, s: float) -> int:
    """``np.searchsorted(np.arange(n) * ts, s, side="left")`` without building the grid (a run may have 1e9
    periods): the first k in [0, n] with k ts >= s, the products rounded exactly as numpy rounds them."""
    if not s > 0.0:
        return 0
    k = min(n, math.ceil(s / ts))
    while k > 0 and (k - 1) * ts >= s:
        k -= 1
    while k < n and k * ts < s:
        k += 1
    return k


def _grid_segments(n: int, ts: float, step_times: Sequence[float]) -> list[tuple[int, int]]:
    """:func:`_segments` on the grid k ts, k < n."""
    edges = sorted({_grid_index(n, ts, s) for s in step_times} | {0, n})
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
    control_energy, sat_fraction, hf_rms. Only the finite prefix of the signals is used.
    """
    t = np.asarray(t, dtype=np.float64)
    e = np.asarray(e, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    arrays = [e, u] + ([np.asarray(ref, dtype=np.float64)] if ref is not None else [])
    n = min(_finite_prefix(*arrays), t.size)
    t, e, u = t[:n], e[:n], u[:n]
    nan = float("nan")
    if n == 0:
        return dict.fromkeys(METRIC_KEYS[:12], nan)
    dt = float(t[1] - t[0]) if n > 1 else 0.0
    ae = np.abs(e)
    out: dict[str, float] = {
        "iae": float(ae.sum() * dt),
        "ise": float((e * e).sum() * dt),
        "itae": float((t * ae).sum() * dt),
        "rms_error": float(np.sqrt(np.mean(e * e))),
        "max_abs_error": float(ae.max()),
    }
    overshoots, settles = _step_figures(t, e, ref, step_times, step_levels, n)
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
    out["hf_rms"] = hf_rms(u, dt)
    return out


def _step_figures(t: np.ndarray, e: np.ndarray, ref: np.ndarray | None, step_times: Sequence[float] | None,
                  step_levels: Sequence[float] | None, n: int) -> tuple[list[float], list[float]]:  # fmt: skip
    """Overshoot [%] and settling time [s] of each reference step of non-zero size (module table)."""
    overshoots: list[float] = []
    settles: list[float] = []
    if ref is None or step_times is None or len(step_times) == 0:
        return overshoots, settles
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
    return overshoots, settles


def hf_sos(ts: float) -> np.ndarray | None:
    """Second-order sections (2, 6) of the 5 Hz, 4th-order Butterworth high-pass at sample time ``ts``.

    Bilinear transform with prewarping: analog cut-off W = 2 fs tan(pi fc / fs); the analog prototype poles
    p_k = exp(j pi (2k + N + 1) / (2N)) map to high-pass poles W / p_k and to z = (2 fs + s)/(2 fs - s); the four
    zeros sit at z = 1 (s = 0); the gain makes |H(-1)| = 1 (the analog high-pass gain 1 at s = inf). Rows
    (b0, b1, b2, 1, a1, a2), all the gain in the first section (as scipy.signal.zpk2sos). None when the cut-off
    is not below the Nyquist frequency. (Written out to spare importing scipy.signal, ~0.5 s, at start-up.)
    """
    fs = 1.0 / ts
    if fs <= 2.0 * HF_CUTOFF_HZ:
        return None
    n = HF_ORDER
    w = 2.0 * fs * math.tan(math.pi * HF_CUTOFF_HZ / fs)
    sos = np.zeros((n // 2, 6))
    gain = 1.0
    for k in range(n // 2):
        p = np.exp(1j * math.pi * (2 * k + n + 1) / (2 * n))  # upper-half prototype pole of each conjugate pair
        s_hp = w / p
        z = (2.0 * fs + s_hp) / (2.0 * fs - s_hp)
        a1, a2 = -2.0 * z.real, abs(z) ** 2
        sos[k] = (1.0, -2.0, 1.0, 1.0, a1, a2)
        gain *= (1.0 - a1 + a2) / 4.0  # |A(-1)| / |B(-1)| of this section
    sos = sos[::-1].copy()  # the pair nearest the unit circle last
    sos[0, :3] *= gain
    return sos


def hf_rms(u: np.ndarray, dt: float) -> float:
    """RMS of the part of ``u`` above 5 Hz (see the module table) [MU]; scipy.signal.sosfilt of :func:`hf_sos`."""
    import scipy.signal

    sos = hf_sos(dt) if dt > 0 else None
    if sos is None or u.size == 0:
        return float("nan")
    y = scipy.signal.sosfilt(sos, u - u[0])
    return float(np.sqrt(np.mean(y * y)))


def _steps(axis_ref: Any) -> tuple[list[float] | None, list[float] | None]:
    """Step times [s] and levels [rad] of a scenario's axis reference (None unless kind == "steps")."""
    if getattr(axis_ref, "kind", None) != "steps":
        return None, None
    return [float(v) for v in axis_ref.times], [math.radians(v) for v in axis_ref.values_deg]


def _row(result: Any, axis: str, m: dict[str, float]) -> dict[str, Any]:
    row: dict[str, Any] = {"scenario": result.scenario.name, "controller": result.controller, "axis": axis}
    for k in METRIC_COLUMNS[3:]:
        row[k] = m[k]
    for k in METRIC_KEYS:
        row.setdefault(k, m.get(k, float("nan")))
    row["status"] = result.status
    return row


def compute_metrics(result: Any) -> list[dict[str, Any]]:
    """One metrics row per axis ("psi", "phi") of a :class:`~ricsmc.sim.result.SimResult`.

    The rows accumulated every period by the compiled loop (``result.metrics``) when present, else the numpy
    computation of :func:`axis_metrics` on the recorded samples. Each row starts with ``METRIC_COLUMNS``,
    then the remaining ``METRIC_KEYS`` and the run status. The psi axis uses u1, the phi axis u2, with the
    true plant's input limits.
    """
    if getattr(result, "metrics", None):
        return [{**r, "status": result.status} for r in result.metrics]
    err = result.error()
    refs = {"psi": result.psi_ref, "phi": result.phi_ref}
    limits = result.profile.input_limits(result.true_plant)
    rows = []
    for axis, ie, iu, _ in AXES:
        times, levels = _steps(getattr(result.scenario.reference, axis))
        lo, hi = limits[iu]
        m = axis_metrics(result.t, err[:, ie], result.u[:, iu], lo, hi, ref=refs[axis], step_times=times,
                         step_levels=levels)  # fmt: skip
        m["stop_time"] = float(np.count_nonzero(result.stops)) * result.Ts * result.log_every
        m["sliding_fraction"] = float("nan")
        rows.append(_row(result, axis, m))
    return rows


#: Metrics of an evaluation window (rows of ``result.window_metrics``), in order.
WINDOW_KEYS = ("iae", "ise", "rms_error", "max_abs_error", "control_tv", "control_energy", "sat_fraction", "hf_rms",
               "stop_time", "sliding_fraction")  # fmt: skip
#: Per-step metrics (rows of ``result.step_metrics``).
STEP_KEYS = ("overshoot", "settling_time", "ss_error")


def default_windows(sc: Any) -> list[tuple[str, float, float]]:
    """Evaluation windows of a scenario: after the ballast move (``after_ballast``) when there is one."""
    out = []
    b = getattr(sc, "ballast", None)
    if b is not None and sc.profile.has_ballast and 0.0 <= b.move_time < sc.duration:
        out.append(("after_ballast", float(b.move_time), float(sc.duration)))
    return out


class MetricPlan:
    """Index tables of the compiled metrics accumulator for a run of ``n`` periods (see
    :mod:`ricsmc.blocks.metrics_kernel`), and :meth:`finalize` turning the accumulators into rows.

    ``windows`` are named evaluation windows (name, t_start, t_end) [s] with their own sums (default
    :func:`default_windows`).
    """

    def __init__(self, sc: Any, n: int, u_limits: Any, sigma_band: Any = None,
                 windows: list[tuple[str, float, float]] | None = None):  # fmt: skip
        ts = sc.Ts
        self.ts, self.n = ts, n
        self.windows = list(default_windows(sc) if windows is None else windows)
        self.win = np.array([[_grid_index(n, ts, a), _grid_index(n, ts, b)] for _, a, b in self.windows],
                            dtype=np.float64).reshape(-1, 2)  # fmt: skip
        self.step_times: list[list[float]] = []
        steps, ssw, excl = [], [], []
        for axis in ("psi", "phi"):
            times, levels = _steps(getattr(sc.reference, axis))
            rows = []
            if times is not None and levels is not None:
                for i, st in enumerate(times):
                    k0 = _grid_index(n, ts, st)
                    if k0 >= n:
                        continue
                    k1 = _grid_index(n, ts, times[i + 1]) if i + 1 < len(times) else n
                    k1 = min(k1, n)
                    if k1 <= k0:
                        continue
                    prev = float(levels[i - 1]) if i > 0 else math.nan
                    rows.append((k0, k1, float(levels[i]), prev))
            steps.append(rows)
            self.step_times.append([r[0] * ts for r in rows])
            ssw.append([(b - max(1, int(round(0.1 * (b - a)))), b) for a, b in _grid_segments(n, ts, times or ())])
            win: list[list[int]] = []
            for st in times or ():
                a = _grid_index(n, ts, st)
                b = _grid_index(n, ts, st + SIGMA_GRACE)
                if b <= a:
                    continue
                if win and a <= win[-1][1]:
                    win[-1][1] = max(win[-1][1], b)
                else:
                    win.append([a, b])
            excl.append(win)
        self.steps, self.ssw, self.excl = steps, ssw, excl
        self.u_limits = np.asarray([u_limits[0], u_limits[1]], dtype=np.float64)
        band = np.full(2, np.nan) if sigma_band is None else np.asarray(sigma_band, dtype=np.float64)
        self.band = band
        self.sos = hf_sos(ts)

    @staticmethod
    def _pad(rows: list[list[Any]], width: int) -> np.ndarray:
        size = max(1, max(len(r) for r in rows))
        out = np.full((2, size, width), -1.0)
        for i, r in enumerate(rows):
            for j, v in enumerate(r):
                out[i, j, : len(v)] = v
        return out

    def arrays(self) -> tuple[np.ndarray, ...]:
        """Fresh accumulator tuple M for the compiled loop (layout in :mod:`ricsmc.blocks.metrics_kernel`)."""
        from .blocks import metrics_kernel as K

        acc = np.zeros((2, K.NACC))
        steps = self._pad(self.steps, 4)
        stepacc = np.zeros((2, steps.shape[1], 5))
        ssw = self._pad(self.ssw, 2)
        ssacc = np.zeros((2, ssw.shape[1]))
        excl = self._pad(self.excl, 2)
        sos = np.zeros((2, 6)) if self.sos is None else np.ascontiguousarray(self.sos)
        hf_on = np.array([0.0 if self.sos is None else 1.0])
        win = self.win.copy()
        wacc = np.zeros((win.shape[0], 2, K.NWACC))
        return (acc, steps, stepacc, ssw, ssacc, excl, self.band.copy(), self.u_limits.copy(), sos, hf_on, win, wacc)

    def finalize(self, M: tuple[np.ndarray, ...], scenario: str, controller: str, status: str) -> list[dict[str, Any]]:
        """Metrics rows (as :func:`compute_metrics`) from the accumulators after a run."""
        from .blocks import metrics_kernel as K

        acc_all, steps, stepacc, ssw, ssacc, _excl, band, _ul, _sos, hf_on, _win, _wacc = M
        ts = self.ts
        rows = []
        for i, axis in enumerate(("psi", "phi")):
            acc = acc_all[i]
            n = int(acc[K.N])
            nan = float("nan")
            m: dict[str, float] = dict.fromkeys(METRIC_KEYS, nan)
            if n > 0:
                m["iae"] = acc[K.SUM_AE] * ts
                m["ise"] = acc[K.SUM_E2] * ts
                m["itae"] = acc[K.SUM_TAE] * ts
                m["rms_error"] = math.sqrt(acc[K.SUM_E2] / n)
                m["max_abs_error"] = acc[K.MAX_AE]
                over, settle = [], []
                for j, (a, b, _new, _prev) in enumerate(self.steps[i]):
                    sa = stepacc[i, j]
                    if sa[4] == 0.0 or abs(sa[0]) < 1e-9:
                        continue
                    over.append(max(0.0, sa[2]) / abs(sa[0]) * 100.0)
                    length = min(b, n) - a
                    last = int(sa[3])
                    if last < 0:
                        settle.append(0.0)
                    elif last == length - 1:
                        settle.append(math.inf)
                    else:
                        settle.append((last + 1) * ts)
                m["overshoot"] = max(over) if over else nan
                m["settling_time"] = float(np.mean(settle)) if settle else nan
                ss = [ssacc[i, j] / (b - a) for j, (a, b) in enumerate(self.ssw[i]) if b <= n]
                m["ss_error"] = max(ss) if ss else nan
                duration = (n - 1) * ts
                m["control_tv"] = acc[K.TV] / duration if duration > 0 else 0.0
                m["control_energy"] = acc[K.ENERGY] * ts
                m["sat_fraction"] = acc[K.NSAT] / n
                m["hf_rms"] = math.sqrt(acc[K.HF_SS] / n) if hf_on[0] > 0.5 else nan
                m["stop_time"] = acc_all[0, K.STOP_N] * ts
                if not math.isnan(band[i]) and acc[K.SIG_N] > 0:
                    m["sliding_fraction"] = acc[K.SIG_IN] / acc[K.SIG_N]
            row: dict[str, Any] = {"scenario": scenario, "controller": controller, "axis": axis}
            for k in (*METRIC_COLUMNS[3:], *METRIC_KEYS):
                row[k] = float(m[k])
            row["status"] = status
            rows.append(row)
        return rows

    def finalize_windows(self, M: tuple[np.ndarray, ...], scenario: str, controller: str) -> list[dict[str, Any]]:
        """One row per window and axis: ``WINDOW_KEYS`` over the window's periods."""
        from .blocks import metrics_kernel as K

        wacc, hf_on, band = M[11], M[9], M[6]
        ts, rows = self.ts, []
        for j, (name, a, b) in enumerate(self.windows):
            for i, axis in enumerate(("psi", "phi")):
                w = wacc[j, i]
                n = int(w[K.W_N])
                m = dict.fromkeys(WINDOW_KEYS, float("nan"))
                if n > 0:
                    m.update(
                        iae=w[K.W_SUM_AE] * ts, ise=w[K.W_SUM_E2] * ts, rms_error=math.sqrt(w[K.W_SUM_E2] / n),
                        max_abs_error=w[K.W_MAX_AE], control_tv=w[K.W_TV] / ((n - 1) * ts) if n > 1 else 0.0,
                        control_energy=w[K.W_ENERGY] * ts, sat_fraction=w[K.W_NSAT] / n,
                        hf_rms=math.sqrt(w[K.W_HF_SS] / n) if hf_on[0] > 0.5 else float("nan"),
                        stop_time=wacc[j, 0, K.W_STOP_N] * ts,
                        sliding_fraction=w[K.W_SIG_IN] / w[K.W_SIG_N] if w[K.W_SIG_N] > 0 and band[i] == band[i]
                        else float("nan"),
                    )  # fmt: skip
                rows.append({"scenario": scenario, "controller": controller, "window": name, "t_start": a,
                             "t_end": b, "axis": axis, **{k: float(v) for k, v in m.items()}})  # fmt: skip
        return rows

    def finalize_steps(self, M: tuple[np.ndarray, ...], scenario: str, controller: str) -> list[dict[str, Any]]:
        """One row per reference step and axis: step time, size, overshoot [%], settling time [s] and the
        steady-state error of its segment [rad] (the definitions of the module table, per step)."""
        from .blocks import metrics_kernel as K

        acc_all, stepacc, ssacc = M[0], M[2], M[4]
        ts, rows = self.ts, []
        for i, axis in enumerate(("psi", "phi")):
            n = int(acc_all[i, K.N])
            ss_by_end = {b: j for j, (_a, b) in enumerate(self.ssw[i])}
            for j, (a, b, new, _prev) in enumerate(self.steps[i]):
                sa = stepacc[i, j]
                row = {
                    "scenario": scenario,
                    "controller": controller,
                    "axis": axis,
                    "step": j,
                    "t_step": a * ts,
                    "level": float(new),
                    "size": float(sa[0]) if sa[4] else float("nan"),
                }
                over = settle = ss = float("nan")  # fmt: skip
                if sa[4] and abs(sa[0]) >= 1e-9:
                    over = max(0.0, sa[2]) / abs(sa[0]) * 100.0
                    last, length = int(sa[3]), min(b, n) - a
                    settle = 0.0 if last < 0 else (math.inf if last == length - 1 else (last + 1) * ts)
                w = ss_by_end.get(b)
                if w is not None and b <= n:
                    wa, wb = self.ssw[i][w]
                    ss = ssacc[i, w] / (wb - wa)
                rows.append({**row, "overshoot": float(over), "settling_time": float(settle), "ss_error": float(ss)})
        return rows
