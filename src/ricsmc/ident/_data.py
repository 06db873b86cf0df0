"""Identification data: an experiment log read into the arrays the output-error fit needs.

A log is any file :func:`ricsmc.io.logs.read_log` reads (the simulator's and the real-time loop's standard
log; extra columns, such as the real-time loop's timing columns, are ignored). The fit needs the columns
``t``, ``u1``, ``u2``, ``u3`` (applied inputs), ``psi_meas``, ``phi_meas`` (encoder angles, user frame) and, for
the settled windows of closed-loop static experiments, ``psi_ref`` and ``phi_ref``. The initial state is the
logged plant state ``x_*`` at the first row when the log has it, else the rest state at the first measured
angles (motors stopped, ballast at the first u3): the standard experiments start at rest, where both agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._config import ConfigError, build

__all__ = ["LogDataError", "Experiment", "load_experiment", "REQUIRED_COLUMNS", "MIN_ROWS", "MAX_JITTER"]

REQUIRED_COLUMNS = ("t", "u1", "u2", "u3", "psi_meas", "phi_meas")
MIN_ROWS = 20  # fewer rows than this cannot carry a transient
MAX_JITTER = 0.05  # largest relative deviation of a row spacing from the median spacing


class LogDataError(ConfigError):
    """An experiment log cannot be used for identification; the message names the file and the problem."""


@dataclass(frozen=True)
class Experiment:
    """One experiment log: uniform rows k = 0 .. N-1 at t_k = t_0 + k dt.

    ``u`` (N, 3) are the inputs applied over [t_k, t_k + dt); ``y`` (N, 2) the measured user-frame angles
    [rad] at t_k; ``ref`` (N, 2) the logged references (NaN when absent); ``x0`` the initial plant state.
    """

    name: str
    path: str
    profile: str
    t: np.ndarray
    u: np.ndarray
    y: np.ndarray
    ref: np.ndarray
    x0: np.ndarray
    dt: float
    plant: dict[str, Any] = field(default_factory=dict)  # the scenario's [plant] table (nominal, as run)
    true_plant: dict[str, Any] | None = None  # the simulated plant (simulator and twin logs only)
    controller: str = ""

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0] + self.dt)


def _fail(path: Path, problem: str) -> LogDataError:
    return LogDataError(f"identification log {str(path)!r}: {problem}")


def load_experiment(path: str | Path, profile: str | None = None) -> Experiment:
    """Read and check one log (LogDataError naming the file and the problem: unreadable, missing columns,
    too short, non-finite values, non-uniform time, unknown profile, a diverged run)."""
    from ..io.logs import LogReadError, read_log
    from ..plants import get_profile

    p = Path(path)
    if not p.is_file():
        raise _fail(p, "does not exist or is not a regular file")
    try:
        cols, meta = read_log(p)
    except LogReadError as exc:  # it names the file: keep the problem
        raise _fail(p, str(exc).removeprefix(f"{p}: ")) from None
    except Exception as exc:  # pyarrow, scipy.io and the CSV reader raise many kinds
        raise _fail(p, f"cannot be read as a ricsmc log ({type(exc).__name__}: {str(exc)[:200]})") from None
    missing = [c for c in REQUIRED_COLUMNS if c not in cols]
    if missing:
        raise _fail(p, f"missing column(s) {', '.join(missing)} (identification needs {', '.join(REQUIRED_COLUMNS)})")
    n = int(np.asarray(cols["t"]).shape[0])
    if n < MIN_ROWS:
        raise _fail(p, f"too short: {n} rows, identification needs at least {MIN_ROWS}")
    if meta.get("status") == "diverged":
        raise _fail(p, f"the run diverged ({str(meta.get('message', ''))[:200]}); its rows are not a plant response")
    data = {}
    for c in REQUIRED_COLUMNS:
        v = np.asarray(cols[c], dtype=np.float64)
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            k = int(bad[0])
            raise _fail(p, f"column {c} has {bad.size} non-finite value(s) (NaN or inf), the first at row {k}")
        data[c] = v
    t = data["t"]
    steps = np.diff(t)
    dt = float(np.median(steps))
    if not dt > 0 or np.any(np.abs(steps - dt) > MAX_JITTER * dt):
        k = int(np.argmax(np.abs(steps - dt))) if dt > 0 else 0
        raise _fail(p, f"column t is not uniform: spacing {steps[k]:.6g} s at row {k + 1} against the median "
                       f"{dt:.6g} s (allowed deviation {100 * MAX_JITTER:g} %)")  # fmt: skip
    raw_scen = meta.get("scenario")
    scen: dict[str, Any] = raw_scen if isinstance(raw_scen, dict) else {}  # absent or corrupted: unused
    true_plant = meta.get("true_plant") if isinstance(meta.get("true_plant"), dict) else None
    name = str(scen.get("name") or p.stem.split("__")[0])
    prof_name = profile or meta.get("profile") or (true_plant or {}).get("profile")
    if not isinstance(prof_name, str):
        raise _fail(p, "metadata names no plant profile (ricsmc.profile); pass the profile explicitly")
    try:
        prof = get_profile(prof_name)
    except ConfigError as exc:
        raise _fail(p, str(exc)) from None
    plant = scen.get("plant") or {"profile": prof.name}
    if not isinstance(plant, dict):
        raise _fail(p, f"its scenario plant is not a table (got {type(plant).__name__})")
    plant = dict(plant)
    if plant.get("profile", prof.name) != prof.name:
        raise _fail(p, f"its scenario plant is profile {plant.get('profile')!r}, not {prof.name!r}")
    try:
        record = build(prof.params_type, {**plant, "profile": prof.name}, "plant")
    except ConfigError as exc:
        raise _fail(p, f"its scenario plant is invalid: {exc}") from None
    u = np.column_stack([data["u1"], data["u2"], data["u3"]])
    y = np.column_stack([data["psi_meas"], data["phi_meas"]])
    ref = np.column_stack([
        np.asarray(cols[c], dtype=np.float64) if c in cols else np.full(n, np.nan) for c in ("psi_ref", "phi_ref")
    ])  # fmt: skip
    x_cols = [f"x_{s}" for s in prof.state_names]
    x0 = None
    if all(c in cols for c in x_cols):
        x0 = np.array([float(np.asarray(cols[c])[0]) for c in x_cols])
        if not np.all(np.isfinite(x0)):
            x0 = None
    if x0 is None:
        x0 = prof.rest(record, float(y[0, 0]), float(y[0, 1]), float(u[0, 2]) if prof.has_ballast else 0.0)
    if not math.isfinite(float(np.sum(x0))):
        raise _fail(p, "the initial state is not finite")
    return Experiment(name, str(p), prof.name, t, u, y, ref, np.asarray(x0, dtype=np.float64), dt, plant, true_plant,
                      str(meta.get("controller", "")))  # fmt: skip
