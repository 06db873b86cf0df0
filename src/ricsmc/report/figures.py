"""Figures of a comparison (PNG, matplotlib Agg): angles, errors, inputs, sliding variables, bands, loops.

The time plots take ``results``: a mapping label -> :class:`~ricsmc.sim.result.SimResult` (one line or one
column per controller) and write one PNG. Angles are in deg in the profile's user frame (CE 150: Table I),
with the mechanical stops drawn on the angle plots and the ballast move marked where the scenario has one.
Curves are decimated to at most ``MAX_POINTS`` samples (min/max envelope). A run that did not finish (status
not ``ok`` or ``degraded``) is drawn up to its last finite sample, marked with a cross, and its legend entry
says where it stopped. NaN is never plotted. :func:`fig_percentiles` draws bands over seeds,
:func:`fig_bode` the loops of ``loops.json`` and :func:`fig_verdicts` the intervals of the claims.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["fig_angles", "fig_errors", "fig_inputs", "fig_sigma", "fig_inputs_side", "fig_inputs_zoom",
           "fig_sigma_bands", "fig_percentiles", "fig_bode", "fig_verdicts", "MAX_POINTS", "axis_index",
           "decimate"]  # fmt: skip

MAX_POINTS = 20_000
_AXIS = {"psi": 0, "elevation": 0, "phi": 1, "azimuth": 1}
_AXIS_LABEL = ("elevation psi", "azimuth phi")


def axis_index(axis: str) -> int:
    """0 for "psi"/"elevation", 1 for "phi"/"azimuth"."""
    try:
        return _AXIS[axis]
    except KeyError:
        raise ValueError(f"axis must be one of {', '.join(_AXIS)}, got {axis!r}") from None


def decimate(n: int, y: np.ndarray) -> np.ndarray:
    """Indices of at most ``MAX_POINTS`` samples of ``y[:n]`` keeping each bucket's min and max.

    A plain stride would alias a chattering input into a false slow pattern; the min/max envelope
    keeps the band the signal fills.
    """
    if n <= MAX_POINTS:
        return np.arange(n)
    s = math.ceil(2 * n / (MAX_POINTS - 1))
    m = n // s * s
    Y = y[:m].reshape(-1, s)
    base = np.arange(0, m, s)
    i1, i2 = Y.argmin(axis=1), Y.argmax(axis=1)
    idx = np.stack([base + np.minimum(i1, i2), base + np.maximum(i1, i2)], axis=1).ravel()
    return np.append(idx, n - 1) if idx[-1] != n - 1 else idx


def _valid(*arrays: np.ndarray) -> int:
    """Number of leading samples where all arrays are finite."""
    ok = np.ones(arrays[0].shape[0], dtype=bool)
    for a in arrays:
        ok &= np.isfinite(a) if a.ndim == 1 else np.isfinite(a).all(axis=tuple(range(1, a.ndim)))
    bad = np.flatnonzero(~ok)
    return int(bad[0]) if bad.size else int(ok.size)


def _label(name: str, r: Any, n: int) -> str:
    if r.status not in ("ok", "degraded") and n > 0:
        return f"{name} (diverged at t={r.t[n - 1]:.2f} s)"
    return name


def _line(ax: Any, name: str, r: Any, t: np.ndarray, y: np.ndarray, **kw: Any) -> None:
    n = _valid(t, y)
    idx = decimate(n, y)
    (line,) = ax.plot(t[idx], y[idx], label=_label(name, r, n), lw=1.0, **kw)
    if r.status not in ("ok", "degraded") and n > 0:
        ax.plot([t[n - 1]], [y[n - 1]], marker="x", ms=9, mew=2, color=line.get_color())


def _save(fig: Any, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _finish_single(fig: Any, ax: Any, ylabel: str, title: str, path: str | Path) -> Path:
    """Label, grid and legend of a one-axes time plot, then save it."""
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return _save(fig, path)


def _reference(ax: Any, results: Mapping[str, Any], i: int) -> None:
    """The reference of the longest run (all runs of one scenario share it)."""
    if not results:
        return
    r = max(results.values(), key=lambda x: x.t.size)
    ref = np.degrees(r.ref[:, i, 0])
    n = _valid(r.t, ref)
    idx = decimate(n, ref)
    ax.plot(r.t[idx], ref[idx], "k--", lw=1.2, label="reference")


def _ballast_move(results: Mapping[str, Any]) -> float | None:
    """Time of the ballast move [s] of the runs' scenario (None without one within the run)."""
    r = next(iter(results.values()), None)
    if r is None:
        return None
    sc = r.scenario
    b = getattr(sc, "ballast", None)
    if b is None or not sc.profile.has_ballast or not 0.0 <= b.move_time < sc.duration:
        return None
    return float(b.move_time)


def _mark_move(ax: Any, move: float | None, label: bool = True) -> None:
    if move is not None:
        ax.axvline(move, color="tab:purple", ls="--", lw=0.9, label="ballast move" if label else None)


def _stops(ax: Any, results: Mapping[str, Any], i: int) -> None:
    """The mechanical stops of axis ``i`` [deg, user frame] of the first run's true plant."""
    r = next(iter(results.values()), None)
    if r is None:
        return
    lo, hi = r.profile.output_limits_deg(r.true_plant)[i]
    for k, v in enumerate((lo, hi)):
        ax.axhline(v, color="firebrick", ls="-.", lw=0.9, label="mechanical stop" if k == 0 else None)


def fig_angles(results: Mapping[str, Any], axis: str, path: str | Path, title: str = "") -> Path:
    """Reference and true angle [deg] of ``axis`` vs time, one line per controller, with the mechanical stops
    and the ballast move (paper Figs. 8, 9)."""
    i = axis_index(axis)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    _reference(ax, results, i)
    for name, r in results.items():
        q = r.psi if i == 0 else r.phi
        _line(ax, name, r, r.t, np.degrees(q))
    _stops(ax, results, i)
    _mark_move(ax, _ballast_move(results))
    return _finish_single(fig, ax, f"{_AXIS_LABEL[i]} [deg]", title or f"{_AXIS_LABEL[i]} tracking", path)


def fig_errors(results: Mapping[str, Any], axis: str, path: str | Path, title: str = "") -> Path:
    """Tracking error q - q_ref [deg] of ``axis`` vs time, one line per controller (paper Figs. 10, 11)."""
    i = axis_index(axis)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for name, r in results.items():
        _line(ax, name, r, r.t, np.degrees(r.error()[:, i]))
    ax.axhline(0.0, color="k", lw=0.6)
    _mark_move(ax, _ballast_move(results))
    label = f"{_AXIS_LABEL[i]} error [deg]"
    return _finish_single(fig, ax, label, title or f"{_AXIS_LABEL[i]} tracking error", path)


def fig_inputs(results: Mapping[str, Any], path: str | Path, title: str = "") -> Path:
    """Inputs u1 (main motor), u2 (tail motor), u3 (ballast) [MU] vs time with the limits (paper Fig. 12)."""
    fig, axes = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True)
    names = ("u1 main motor", "u2 tail motor", "u3 ballast")
    for j, ax in enumerate(axes):
        for name, r in results.items():
            _line(ax, name, r, r.t, r.u[:, j])
        first = next(iter(results.values()), None)
        if first is not None:
            p = first.true_plant
            for lim in (f"u{j + 1}_min", f"u{j + 1}_max"):
                if hasattr(p, lim):
                    ax.axhline(getattr(p, lim), color="gray", ls=":", lw=0.8)
        ax.set_ylabel(f"{names[j]} [MU]")
        ax.grid(True, alpha=0.3)
    axes[0].set_title(title or "control inputs")
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    return _save(fig, path)


def fig_sigma(results: Mapping[str, Any], path: str | Path, title: str = "") -> Path:
    """Sliding variables sigma of both axes [rad/s] vs time, one line per controller (see also
    :func:`fig_sigma_bands`)."""
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for j, ax in enumerate(axes):
        for name, r in results.items():
            _line(ax, name, r, r.t, r.sigma[:, j])
        ax.set_ylabel(f"sigma {_AXIS_LABEL[j].split()[1]} [rad/s]")
        ax.grid(True, alpha=0.3)
    axes[0].set_title(title or "sliding variables")
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    return _save(fig, path)


def _columns_of(results: Mapping[str, Any], rows: int, height: float) -> tuple[Any, Any]:
    n = max(1, len(results))
    fig, axes = plt.subplots(rows, n, figsize=(4.6 * n + 0.8, height), sharex=True, squeeze=False)
    return fig, axes


def fig_inputs_side(results: Mapping[str, Any], path: str | Path, title: str = "",
                    zoom: tuple[float, float] | None = None) -> Path:  # fmt: skip
    """Inputs u1, u2, u3 [MU] vs time, one column per controller (same y range per row), with the input
    limits (dotted), the ballast move and the ``zoom`` window shaded (paper Fig. 12)."""
    fig, axes = _columns_of(results, 3, 7.5)
    names = ("u1 main motor", "u2 tail motor", "u3 ballast")
    move = _ballast_move(results)
    for col, (name, r) in enumerate(results.items()):
        for j in range(3):
            ax = axes[j, col]
            _line(ax, name, r, r.t, r.u[:, j], color=f"C{col}")
            for lim in (f"u{j + 1}_min", f"u{j + 1}_max"):
                if hasattr(r.true_plant, lim):
                    ax.axhline(getattr(r.true_plant, lim), color="gray", ls=":", lw=0.8)
            if zoom is not None:
                ax.axvspan(zoom[0], zoom[1], color="gold", alpha=0.25, label="zoom window" if j == 0 else None)
            _mark_move(ax, move, label=j == 0)
            ax.grid(True, alpha=0.3)
            if col == 0:
                ax.set_ylabel(f"{names[j]} [MU]")
        axes[0, col].set_title(name, fontsize=10)
        axes[0, col].legend(loc="best", fontsize=7)
        axes[-1, col].set_xlabel("t [s]")
    for j in range(3):
        _share_y(axes[j])
    if title:
        fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def _share_y(row: Any) -> None:
    lo = min(ax.get_ylim()[0] for ax in row)
    hi = max(ax.get_ylim()[1] for ax in row)
    for ax in row:
        ax.set_ylim(lo, hi)


def fig_inputs_zoom(results: Mapping[str, Any], path: str | Path, title: str = "") -> Path:
    """Full-rate inputs u1, u2 [MU] of the zoom logs (a window around the ballast move), one column per
    controller, the same y range per row: the chattering is read off directly."""
    fig, axes = _columns_of(results, 2, 5.5)
    move = _ballast_move(results)
    for col, (name, r) in enumerate(results.items()):
        for j in range(2):
            ax = axes[j, col]
            if r.t.size:
                ax.plot(r.t, r.u[:, j], lw=0.5, color=f"C{col}")
            if move is not None and r.t.size and r.t[0] <= move <= r.t[-1]:
                _mark_move(ax, move, label=j == 0)
            ax.grid(True, alpha=0.3)
            if col == 0:
                ax.set_ylabel(f"u{j + 1} [MU]")
        note = "" if r.status in ("ok", "degraded") else f" ({r.status})"
        axes[0, col].set_title(f"{name}{note}", fontsize=10)
        axes[-1, col].set_xlabel("t [s]")
        if move is not None:
            axes[0, col].legend(loc="best", fontsize=7)
    for j in range(2):
        _share_y(axes[j])
    if title:
        fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def fig_sigma_bands(results: Mapping[str, Any], bands: Mapping[str, Sequence[float]], path: str | Path,
                    title: str = "", sliding: Mapping[str, Sequence[float]] | None = None) -> Path:  # fmt: skip
    """Sliding variable sigma [rad/s] of both axes, one column per controller, with its sliding band
    ``+-bands[name][axis]`` shaded (the boundary layer, or 5 lambda2 Ts with sgn) and, in the titles, the
    fraction of periods inside it (``sliding``). The y range is the larger of 4 bands and the 99th
    percentile of |sigma|, so the band stays visible."""
    fig, axes = _columns_of(results, 2, 6.0)
    for col, (name, r) in enumerate(results.items()):
        for j in range(2):
            ax = axes[j, col]
            sig = r.sigma[:, j]
            _line(ax, name, r, r.t, sig, color=f"C{col}")
            band = float(bands.get(name, (math.nan, math.nan))[j])
            finite = np.abs(sig[np.isfinite(sig)])
            top = float(np.percentile(finite, 99)) if finite.size else 1.0
            if math.isfinite(band) and band > 0:
                ax.axhspan(-band, band, color="tab:green", alpha=0.25, label=f"band ±{band:.3g} rad/s")
                top = max(top, 4 * band)
            ax.set_ylim(-1.1 * top, 1.1 * top)
            ax.grid(True, alpha=0.3)
            frac = (sliding or {}).get(name)
            head = f"{name}, sigma {_AXIS_LABEL[j].split()[1]}"
            if frac is not None and math.isfinite(float(frac[j])):
                head += f": {100 * float(frac[j]):.0f} % in band"
            ax.set_title(head, fontsize=9)
            ax.legend(loc="upper right", fontsize=7)
            if col == 0:
                ax.set_ylabel("sigma [rad/s]")
        _mark_move(axes[0, col], _ballast_move(results), label=False)
        _mark_move(axes[1, col], _ballast_move(results), label=False)
        axes[-1, col].set_xlabel("t [s]")
    if title:
        fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def fig_percentiles(bands: Mapping[str, Mapping[str, Any]], path: str | Path, title: str = "",
                    move: float | None = None) -> Path:  # fmt: skip
    """Tracking error [deg] over seeds: median line and p5-p95 band per controller, one row per axis.

    ``bands[name]`` holds ``t`` (s), ``n`` (runs), and per axis ``psi``/``phi`` a (3, len(t)) array of the
    5th, 50th and 95th percentile [rad] over the runs still running at t.
    """
    fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for j, axis in enumerate(("psi", "phi")):
        ax = axes[j]
        for col, (name, b) in enumerate(bands.items()):
            t, q = np.asarray(b["t"]), np.degrees(np.asarray(b[axis]))
            ok = np.isfinite(q).all(axis=0)
            ax.fill_between(t[ok], q[0, ok], q[2, ok], color=f"C{col}", alpha=0.25, lw=0,
                            label=f"{name} p5-p95 (n = {b['n']})")  # fmt: skip
            ax.plot(t[ok], q[1, ok], color=f"C{col}", lw=0.9, label=f"{name} median")
        ax.axhline(0.0, color="k", lw=0.6)
        _mark_move(ax, move, label=j == 0)
        ax.set_ylabel(f"{_AXIS_LABEL[j]} error [deg]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=7)
    axes[0].set_title(title or "tracking error over seeds")
    axes[-1].set_xlabel("t [s]")
    return _save(fig, path)


def fig_bode(entries: Sequence[Mapping[str, Any]], omega: Sequence[float], path: str | Path,
             title: str = "") -> Path:  # fmt: skip
    """Bode plots of the loop return ratios L (``loops.json`` entries): magnitude [dB] and phase [deg] per
    axis, one colour per controller, one line style per elevation; the 0 dB and -180 deg lines dotted. Each
    phase curve is shifted by a multiple of 360 deg so that its value at the gain crossover lies in (-360, 0]:
    the phase margin is its distance above the -180 deg line."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True, squeeze=False)
    w = np.asarray(omega, dtype=np.float64)
    ctrls = list(dict.fromkeys(e["controller"] for e in entries))
    psis = list(dict.fromkeys(e["psi_deg"] for e in entries))
    styles = ("-", "--", ":", "-.")
    for e in entries:
        if e.get("error") or "bode" not in e:
            continue
        col, ls = ctrls.index(e["controller"]), styles[psis.index(e["psi_deg"]) % len(styles)]
        for j in range(2):
            mag = np.asarray([float(v) for v in e["bode"][j]["mag"]])
            ph = np.asarray([float(v) for v in e["bode"][j]["phase_deg"]])
            cross = np.flatnonzero((mag[:-1] > 1.0) & (mag[1:] <= 1.0))
            if cross.size:  # the branch with the phase at the gain crossover in (-360, 0]: PM read off -180
                ph = ph - 360.0 * math.ceil(ph[int(cross[-1])] / 360.0)
            with np.errstate(divide="ignore"):
                axes[0, j].semilogx(w, 20 * np.log10(mag), color=f"C{col}", ls=ls, lw=0.9,
                                    label=f"{e['controller']}, psi {e['psi_deg']:g} deg")  # fmt: skip
            axes[1, j].semilogx(w, ph, color=f"C{col}", ls=ls, lw=0.9)
    for j in range(2):
        axes[0, j].axhline(0.0, color="k", ls=":", lw=0.8)
        axes[0, j].set_title(f"L at u{j + 1} ({_AXIS_LABEL[j]} loop)", fontsize=10)
        axes[0, j].set_ylabel("|L| [dB]")
        axes[0, j].set_ylim(-60, 60)
        lo, hi = axes[1, j].get_ylim()
        lo, hi = max(lo, -720.0), min(hi, 180.0)  # the discrete loop's phase falls without bound near Nyquist
        for k in range(math.ceil((lo + 180) / 360), math.floor((hi + 180) / 360) + 1):
            axes[1, j].axhline(-180.0 + 360.0 * k, color="k", ls=":", lw=0.8)
        axes[1, j].set_ylim(lo, hi)
        axes[1, j].set_ylabel("phase [deg]")
        axes[1, j].set_xlabel("omega [rad/s]")
        for a in axes[:, j]:
            a.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="lower left", fontsize=6)
    if title:
        fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def fig_verdicts(rows: Sequence[Mapping[str, Any]], path: str | Path, title: str = "") -> Path:
    """Forest plot of comparative claim rows: the median paired difference RIC - DOB and its interval in % of
    the DOB-SMC's median, the margin shaded, coloured by verdict; intervals beyond +-100 % are clipped (arrow)."""
    colours = {"yes": "tab:green", "no": "tab:red", "tie": "tab:gray", "inconclusive": "tab:orange"}
    n = max(1, len(rows))
    fig, ax = plt.subplots(figsize=(9, 0.28 * n + 1.4))
    labels = []
    clip = 100.0
    for k, r in enumerate(rows):
        y = n - 1 - k
        scale = abs(float(r["median_dob"])) if math.isfinite(float(r["median_dob"])) else math.nan
        labels.append(f"{r['metric']} {r['axis']} ({r['scenario']})")
        if not scale > 0 or math.isnan(float(r["diff"])):  # no interval to draw (n = 0, or no DOB scale)
            ax.plot([0], [y], marker="o", mfc="none", color="tab:orange")
            continue
        d, lo, hi, m = (100 * float(r[k_]) / scale for k_ in ("diff", "lo", "hi", "margin"))
        c = colours.get(str(r["verdict"]), "k")
        ax.fill_betweenx([y - 0.4, y + 0.4], -m, m, color="0.85", lw=0)
        lo_c, hi_c = max(lo, -clip), min(hi, clip)
        ax.plot([lo_c, hi_c], [y, y], color=c, lw=2)
        ax.plot([max(min(d, clip), -clip)], [y], marker="o", color=c)
        for end, raw in ((lo_c, lo), (hi_c, hi)):
            if raw != end:
                tip = (end + (3 if end > 0 else -3), y)
                ax.annotate("", tip, (end, y), arrowprops={"arrowstyle": "->", "color": c})
    ax.axvline(0.0, color="k", lw=0.6)
    ax.set_yticks(range(n))
    ax.set_yticklabels(labels[::-1], fontsize=7)
    ax.set_xlim(-clip - 8, clip + 8)
    ax.set_xlabel("RIC-ISMC - DOB-SMC, median paired difference [% of DOB-SMC median]; grey: margin")
    ax.set_title(title or "verdicts", fontsize=10)
    ax.grid(True, axis="x", alpha=0.3)
    return _save(fig, path)
