"""Twin against rig: simulate the twin open-loop on a log's inputs and measure the fit (``ricsmc validate``).

From the logged initial state (the logged plant state when the log has one, as a twin's does; else the
scenario's start, trimmed or at rest, at the first logged angles) the twin with the scenario's *nominal*
plant parameters is integrated with the logged inputs u1, u2, u3 held over each row (the compiled
``advance_py``, no noise, no quantisation; external torques only with ``disturbances=True``). Per measured
channel: NRMSE = rms(e) / range(y_log), the largest |e|, and the fit 100 (1 - |e| / |y_log - mean|) [%],
with e = y_log - y_twin over the rows with a finite measurement. It tells a lab how far its rig is from the
twin, and feeds the identification work (an open-loop-unstable elevation drifts: compare short logs, or
windows with ``window_s``, which restarts the twin from the logged angles every ``window_s``).
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ValidationReport", "validate_log", "MIN_VALIDATE_S"]

#: shortest log the fit is computed on [s]: below it the angles barely leave their start
MIN_VALIDATE_S = 1.0


@dataclass
class ValidationReport:
    """Fit of the twin to a log, per channel (``psi``, ``phi``)."""

    log: str
    rows: int
    channels: dict[str, dict[str, float]]
    t: np.ndarray = field(repr=False)
    logged: np.ndarray = field(repr=False)
    twin: np.ndarray = field(repr=False)
    notes: list[str] = field(default_factory=list)
    figure: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"log": self.log, "rows": self.rows, "channels": self.channels, "notes": self.notes,
                "figure": self.figure}  # fmt: skip


def _fit(y: np.ndarray, ys: np.ndarray) -> dict[str, float]:
    ok = np.isfinite(y) & np.isfinite(ys)
    if not ok.any():
        return {"nrmse": math.nan, "max_error_deg": math.nan, "fit_percent": math.nan, "rows": 0}
    e = y[ok] - ys[ok]
    span = float(y[ok].max() - y[ok].min())
    dev = float(np.linalg.norm(y[ok] - y[ok].mean()))
    return {
        "nrmse": float(np.sqrt(np.mean(e * e)) / span) if span > 0 else math.nan,
        "max_error_deg": float(np.degrees(np.abs(e).max())),
        "fit_percent": float(100.0 * (1.0 - np.linalg.norm(e) / dev)) if dev > 0 else math.nan,
        "rows": int(ok.sum()),
    }


def _read(path: str | Path, window_s: float) -> tuple[dict[str, Any], dict[str, Any], Any]:
    """The log's columns, its metadata and its embedded scenario, checked for what the validation needs."""
    from ..io.logs import materialize_inputs, read_log
    from ..scenario import scenario_from_dict

    cols, meta = read_log(path)
    for key in ("t", "u1", "u2", "u3", "psi_meas", "phi_meas"):
        if key not in cols:
            raise ValueError(f"{str(path)!r} lacks the column {key!r}")
    if "scenario" not in meta:
        raise ValueError(f"{str(path)!r} has no embedded scenario (metadata key 'scenario')")
    if window_s < 0:
        raise ValueError(f"--window must be >= 0 s, got {window_s:g}")
    with tempfile.TemporaryDirectory(prefix="ricsmc-validate-") as tmp:
        sc = scenario_from_dict(materialize_inputs(meta["scenario"], meta.get("inputs") or {}, tmp))
    return cols, meta, sc


def validate_log(path: str | Path, out: str | Path | None = None, disturbances: bool = False,
                 window_s: float = 0.0) -> ValidationReport:  # fmt: skip
    """Simulate the twin on the inputs of the log at ``path``; figure to ``out`` (a .png path) when given."""
    from .._jit import plant_kernels
    from ..disturbances import Disturbances

    cols, meta, sc = _read(path, window_s)
    prof = sc.profile
    every = int(meta.get("every", 1))
    t = np.asarray(cols["t"], dtype=np.float64)
    U = np.ascontiguousarray(np.column_stack([cols["u1"], cols["u2"], cols["u3"]]), dtype=np.float64)
    Y = np.column_stack([cols["psi_meas"], cols["phi_meas"]]).astype(np.float64)
    n = t.size
    notes = []
    kp, xmax = prof.pack(sc.plant), prof.state_bounds(sc.plant)
    km = plant_kernels(prof.kernel_module)
    X0 = np.column_stack([np.asarray(cols.get(f"x_{s}", np.full(n, np.nan)), dtype=np.float64)
                          for s in prof.state_names])  # fmt: skip
    u3 = float(U[0, 2]) if n and math.isfinite(U[0, 2]) else 0.0

    def start(i: int) -> np.ndarray:
        if np.isfinite(X0[i]).all():
            return X0[i].copy()
        psi, phi = float(Y[i, 0]), float(Y[i, 1])
        if i == 0 and sc.initial.trim:
            return prof.trim(sc.plant, psi, phi, u3)[0]
        x = prof.rest(sc.plant, psi, phi, u3)
        return x

    span = float(t[-1] - t[0]) + every * sc.Ts if n else 0.0
    if span < MIN_VALIDATE_S:
        raise ValueError(f"{path}: too short to validate: {n} row(s) over {1e3 * span:.3g} ms; the fit needs at "
                         f"least {MIN_VALIDATE_S:g} s of log")  # fmt: skip
    if not np.isfinite(X0[0]).all():
        notes.append("the log has no plant state: the twin starts from the scenario's start at the first angles")
    x = start(0)
    ys = np.full((n, 2), np.nan)
    y = np.zeros(2)
    info = np.zeros(4)
    ts, n_sub = sc.Ts, sc.substeps
    dist = Disturbances((sc.wind, sc.torque_steps))
    zero_dt = np.zeros((3 * n_sub, 2))
    win = int(round(window_s / (every * ts))) if window_s > 0 else 0
    diverged = False
    for i in range(n):
        if win and i and i % win == 0 and np.isfinite(Y[i]).all():
            x = start(i)
            notes_w = "windows restart from the logged state" if np.isfinite(X0[i]).all() else "from the logged angles"
            if notes_w not in notes:
                notes.append(notes_w)
        km.sense_py(x, np.zeros(2), 0.0, y)
        ys[i] = y
        if i + 1 == n or diverged:
            continue
        u = U[i] if np.isfinite(U[i]).all() else np.zeros(3)
        for j in range(every):
            k = int(round(t[i] / ts)) + j
            dt = dist.stage_table(k, 1, ts, n_sub, km) if disturbances else zero_dt
            if km.advance_py(x, u, kp, xmax, dt, k * ts, ts, n_sub, k, info) < 0:
                notes.append(f"the twin left its state bounds at t = {k * ts:.3f} s (open-loop drift); later rows NaN")
                diverged = True
                x[:] = np.nan
                break
    channels = {"psi": _fit(Y[:, 0], ys[:, 0]), "phi": _fit(Y[:, 1], ys[:, 1])}
    for name, c in channels.items():
        if not math.isfinite(c["fit_percent"]):
            notes.append(f"{name} does not move in the log (or has no finite rows): its NRMSE and fit are undefined")
    rep = ValidationReport(str(path), n, channels, t, Y, ys, notes)
    if out is not None:
        rep.figure = str(_figure(rep, Path(out)))
    return rep


def _figure(rep: ValidationReport, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex=True)
    for j, (name, label) in enumerate((("psi", "elevation ψ"), ("phi", "azimuth φ"))):
        c = rep.channels[name]
        ax = axes[0, j]
        ax.plot(rep.t, np.degrees(rep.logged[:, j]), label="log (rig)", lw=1.0)
        ax.plot(rep.t, np.degrees(rep.twin[:, j]), label="twin, open loop", lw=1.0, ls="--")
        ax.set_title(f"{label}: NRMSE {c['nrmse']:.3g}, fit {c['fit_percent']:.1f} %")
        ax.set_ylabel("deg")
        ax.legend(loc="best", fontsize=8)
        axes[1, j].plot(rep.t, np.degrees(rep.logged[:, j] - rep.twin[:, j]), lw=0.8, color="C3")
        axes[1, j].set_ylabel("log − twin [deg]")
        axes[1, j].set_xlabel("t [s]")
    fig.suptitle(Path(rep.log).name)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
