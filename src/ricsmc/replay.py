"""Replay of a log: does it reproduce, bit for bit?

:func:`replay_log` re-runs a simulated log from what it embeds (the resolved scenario, the controller, the seed,
the log decimation and the contents of its CSV inputs) and compares every column, every row, bit for bit. An
interrupted or incomplete log is compared over the rows it holds.

:func:`replay_measurements` feeds the log's measured angles and references through the law's ``step`` and the
actuator stage (:func:`ricsmc.actuator.actuator_step`), from the design's initial state, and compares the
commands with the logged inputs u1, u2, u3. It needs only the standard columns (and a scenario and controller,
from the log or given), so it also checks logs of the real-time loop or a rig.
"""

from __future__ import annotations

import dataclasses
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "ReplayReport",
    "replay_log",
    "replay_measurements",
    "first_difference",
    "MEASUREMENT_COLUMNS",
    "is_realtime_log",
]

#: columns --measurements needs
MEASUREMENT_COLUMNS = ("t", "psi_meas", "phi_meas", "psi_ref", "dpsi_ref", "ddpsi_ref", "phi_ref", "dphi_ref",
                       "ddphi_ref", "u3_ref", "u1", "u2", "u3")  # fmt: skip


@dataclass
class ReplayReport:
    """Outcome of a replay: ``ok`` when every compared value is bit-identical."""

    ok: bool
    rows: int
    columns: list[str]
    mismatch: dict[str, Any] | None = None  # column, row, t, logged, replayed
    notes: list[str] = field(default_factory=list)
    controller: str = ""  # the law replayed (measurements replay)
    logged_controller: str = ""  # the law that produced the log
    differences: dict[str, dict[str, float]] = field(default_factory=dict)  # column -> max_abs, rms (measurements)
    warnings: list[str] = field(default_factory=list)  # what makes the comparison say little (a short log)

    @property
    def other_law(self) -> bool:
        """True when another law than the logged one was replayed (a difference is then a finding, not a failure)."""
        return bool(self.controller) and bool(self.logged_controller) and self.controller != self.logged_controller

    def difference_summary(self) -> str:
        """One line per column: largest and rms difference replayed - logged."""
        return "; ".join(f"{c}: max |d| {d['max_abs']:.4g}, rms {d['rms']:.4g} MU" for c, d in self.differences.items())

    def summary(self) -> str:
        """One line: what was compared and the first difference, if any."""
        what = f"{self.rows} rows x {len(self.columns)} columns"
        if self.ok:
            return f"reproduces bit for bit: {what}"
        m = self.mismatch or {}
        if "row" not in m:
            return f"does not reproduce: {m.get('why', 'differs')}"
        return (
            f"does not reproduce: first difference in column {m['column']} at row {m['row']} (t = {m['t']:.6g} s): "
            f"logged {m['logged']!r}, replayed {m['replayed']!r} ({what} compared)"
        )


def _bits(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    if a.dtype.kind == "f":
        return a.astype(np.float64).view(np.int64)
    return a.astype(np.int64)


def first_difference(logged: np.ndarray, replayed: np.ndarray) -> int | None:
    """Index of the first row whose bits differ (or where one array ends), None when identical."""
    n = min(logged.shape[0], replayed.shape[0])
    diff = np.flatnonzero(_bits(logged[:n]) != _bits(replayed[:n]))
    if diff.size:
        return int(diff[0])
    return None if logged.shape[0] == replayed.shape[0] else n


def _value(a: np.ndarray, i: int) -> Any:
    return a[i].item() if i < a.shape[0] else "(no row)"


def _compare(logged: dict[str, np.ndarray], replayed: dict[str, np.ndarray], names: list[str],
             t: np.ndarray) -> ReplayReport:  # fmt: skip
    rows = int(logged[names[0]].shape[0]) if names else 0
    best: dict[str, Any] | None = None
    for name in names:
        i = first_difference(logged[name], replayed[name])
        if i is not None and (best is None or i < best["row"]):
            best = {"column": name, "row": i, "t": float(t[i]) if i < t.size else float("nan"),
                    "logged": _value(logged[name], i), "replayed": _value(replayed[name], i)}  # fmt: skip
    return ReplayReport(best is None, rows, names, best)


def _scenario(meta: dict[str, Any], tmp: str, scenario: str | None) -> Any:
    from .io.logs import materialize_inputs
    from .scenario import load_scenario, scenario_from_dict

    if scenario is not None:
        return load_scenario(scenario)
    if "scenario" not in meta:
        raise ValueError("the log has no embedded scenario (metadata key 'scenario'); give one with --scenario")
    return scenario_from_dict(materialize_inputs(meta["scenario"], meta.get("inputs") or {}, tmp))


def replay_log(path: str | Path) -> ReplayReport:
    """Re-simulate the log at ``path`` from its metadata and compare every column bit for bit."""
    from ._version import __version__
    from .io.logs import read_log
    from .sim.simulator import simulate

    cols, meta = read_log(path)
    for key in ("scenario", "controller", "seed"):
        if key not in meta:
            raise ValueError(f"{str(path)!r} cannot be replayed: metadata key {key!r} missing (not a simulated log)")
    every = int(meta.get("every", 1))
    rows = int(cols["t"].shape[0]) if "t" in cols else 0
    notes = []
    if meta.get("version") != __version__:
        notes.append(f"the log was written by ricsmc {meta.get('version')}, this is {__version__}")
    with tempfile.TemporaryDirectory(prefix="ricsmc-replay-") as tmp:
        sc = _scenario(meta, tmp, None)
        if meta.get("status") == "interrupted" or meta.get("incomplete"):
            notes.append(f"the run was interrupted: its {rows} logged rows are compared")
            if rows == 0:
                return ReplayReport(True, 0, list(cols), notes=notes)
            sc = dataclasses.replace(sc, duration=rows * every * sc.Ts)
        res = simulate(sc, str(meta["controller"]), seed=int(meta["seed"]), raise_on_failure=False, log_every=every)
    got = res.columns()
    if set(got) != set(cols):
        extra = sorted(set(got) ^ set(cols))
        return ReplayReport(False, rows, list(cols), {"why": f"column sets differ: {', '.join(extra)}"}, notes)
    report = _compare(cols, got, list(cols), cols["t"])
    report.notes = notes
    if report.ok and str(meta.get("status")) not in ("interrupted", res.status):
        report.notes.append(f"status: logged {meta.get('status')}, replayed {res.status}")
    return report


#: shortest log on which replaying another law than the logged one is a comparison [s]
MIN_COMPARE_S = 1.0


def replay_measurements(path: str | Path, scenario: str | None = None, controller: str | None = None) -> ReplayReport:
    """Feed the logged measurements and references through the law and the actuator stage; compare u1..u3."""
    from .actuator import actuator_step
    from .io.logs import read_log
    from .laws import ND
    from .sim.simulator import prepare

    cols, meta = read_log(path)
    missing = [c for c in MEASUREMENT_COLUMNS if c not in cols]
    if missing:
        raise ValueError(f"{str(path)!r} lacks the standard columns {', '.join(missing)}")
    every = int(meta.get("every", 1))
    if every != 1:
        raise ValueError(f"--measurements needs a log of every period; this one logs every {every}-th")
    name = controller or meta.get("controller")
    if not name:
        raise ValueError("the log names no controller (metadata key 'controller'); give one with --controller")
    with tempfile.TemporaryDirectory(prefix="ricsmc-replay-") as tmp:
        sc = _scenario(meta, tmp, scenario)
        run = prepare(sc, str(name), seed=int(meta.get("seed", sc.seed)))
    ctrl = run.ctrl
    t = np.asarray(cols["t"], dtype=np.float64)
    Y = np.ascontiguousarray(np.column_stack([cols["psi_meas"], cols["phi_meas"]]), dtype=np.float64)
    n = t.size  # rows without a finite measurement end the replay only where the law stepped (below)
    R = np.zeros((t.size, 3, 3))
    for i, ax in enumerate(("psi", "phi")):
        R[:, i, 0], R[:, i, 1], R[:, i, 2] = cols[f"{ax}_ref"], cols[f"d{ax}_ref"], cols[f"dd{ax}_ref"]
    R[:, 2, 0] = cols["u3_ref"]
    # a real-time log (ricsmc.rt): rows of skipped periods (rt_mode 1) hold u without a law step; the safe stop's
    # rows (rt_mode 2) come after the law's and are not replayed
    mode = np.asarray(cols["rt_mode"], dtype=np.int64) if "rt_mode" in cols else np.zeros(t.size, dtype=np.int64)
    law_rows = mode == 0
    if (mode == 2).any():
        n = min(n, int(np.flatnonzero(mode == 2)[0]))
    bad = np.flatnonzero(law_rows[:n] & ~np.isfinite(Y[:n]).all(axis=1))
    n = int(bad[0]) if bad.size else n
    S, ast, fb = ctrl.init(), run.ast0.copy(), run.fb0.copy()
    P, step, ap = ctrl.design.params, ctrl.law.step, run.ap
    cmd, u, diag = np.zeros(3), np.zeros(3), np.zeros((2, ND))
    U = np.full((t.size, 3), np.nan)
    if n and not law_rows[0]:
        u[:] = np.nan
    for k in range(n):
        if law_rows[k]:
            cmd[0] = cmd[1] = 0.0
            cmd[2] = R[k, 2, 0]
            step(P, S, float(t[k]), Y[k], R[k], fb, cmd, diag)
            actuator_step(ap, ast, cmd, u, fb)
        U[k] = u
    logged = {c: np.asarray(cols[c])[:n] for c in ("u1", "u2", "u3")}
    replayed = {c: U[:n, i] for i, c in enumerate(("u1", "u2", "u3"))}
    report = _compare(logged, replayed, ["u1", "u2", "u3"], t)
    report.controller, report.logged_controller = str(name), str(meta.get("controller", ""))
    for c in ("u1", "u2", "u3"):
        d = replayed[c] - np.asarray(logged[c], dtype=np.float64)
        d = d[np.isfinite(d)]
        report.differences[c] = {"max_abs": float(np.abs(d).max()) if d.size else 0.0,
                                 "rms": float(np.sqrt(np.mean(d * d))) if d.size else 0.0}  # fmt: skip
    if (mode[:n] == 1).any():
        report.notes.append(
            f"{int((mode[:n] == 1).sum())} skipped period(s) (overrun policy skip): u held, no law step"
        )
    if n < t.size:
        report.notes.append(f"{t.size - n} last row(s) not replayed (safe stop, or no finite measurements)")
    span = float(t[n - 1] - t[0]) + sc.Ts if n else 0.0
    if report.other_law and span < MIN_COMPARE_S:
        report.warnings.append(
            f"the log holds {n} replayed row(s), {1e3 * span:.3g} ms: too short to compare two laws (at least "
            f"{MIN_COMPARE_S:g} s, {int(round(MIN_COMPARE_S / sc.Ts))} rows at Ts = {1e3 * sc.Ts:g} ms); both "
            "laws start from the same trim, so a short log shows little or no difference"
        )
    return report


def is_realtime_log(path: str | Path) -> bool:
    """True for a log of the real-time loop (``ricsmc rt``: metadata key ``realtime``)."""
    from .io.logs import read_log

    _cols, meta = read_log(path)
    return "realtime" in meta
