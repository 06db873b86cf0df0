"""What a real-time run does before its clock starts: the scenario, the log's files, the compiled pieces loaded,
the references made in chunks (:func:`ricsmc.rt.run_realtime`)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from .._config import ConfigError
from ..laws._spec import ND
from ..scenario import Scenario, load_scenario

__all__ = ["run_scenario", "angle_offset", "warm", "References", "LogFiles", "open_log_files"]


def run_scenario(scenario: str | Path | Scenario, duration: float | None) -> Scenario:
    if isinstance(scenario, Scenario):
        sc = scenario
        if duration is not None:
            if not duration > 0:
                raise ConfigError(f"--duration must be > 0 s, got {duration:g}")
            sc = dataclasses.replace(sc, duration=float(duration))
            sc.check("")
        return sc
    return load_scenario(scenario, {"duration": float(duration)} if duration is not None else None)


def angle_offset(run: Any) -> np.ndarray:
    """User-frame angles of the zero state (a state for a rig's log: x_psi = y_psi - offset, etc.)."""
    y = np.zeros(2)
    run.kmod.sense_py(np.zeros(run.scenario.profile.nx), np.zeros(2), 0.0, y)
    return y


def warm(run: Any, step: Any, compiled: bool) -> None:
    """Call every compiled piece once on copies (loads or compiles them before the clock starts)."""
    km = run.kmod
    x, y, u, cmd = run.x0.copy(), np.zeros(2), np.zeros(3), np.zeros(3)
    diag, info, r = np.zeros((2, ND)), np.zeros(4), np.zeros((3, 3))
    S = run.ctrl.init()
    km.sense_py(x, np.zeros(2), run.res, y)
    if compiled:
        step(run.ctrl.design.params, S, 0.0, y, r, run.fb0.copy(), cmd, diag)
    km.check_law_py(cmd, S, 0, info)
    km.actuate_py(run.ap, run.ast0.copy(), cmd, u, run.fb0.copy())
    M = run.plan.arrays()
    km.metrics_py(M, 0, 0.0, x, r, u, diag, 0)
    km.metrics_y_py(M, 0, 0.0, y, r, u, diag, 0)
    L = (np.zeros((1, x.size)), np.zeros((1, 2)), np.zeros((1, 3)), np.zeros((1, 2, ND)), np.zeros((1, 3, 3)))
    km.rt_log_py(0, x, y, u, diag, r, *L)
    km.advance_py(x, u, run.kp, run.xmax, np.zeros((3 * run.scenario.substeps, 2)), 0.0, run.scenario.Ts,
                  run.scenario.substeps, 0, info)  # fmt: skip


class References:
    """References of the run, produced in order in chunks (the prefilter state carried)."""

    def __init__(self, run: Any, chunk: int = 250):
        self.run, self.chunk = run, chunk
        self.k0, self.m, self.next = 0, 0, 0
        self.R = np.zeros((0, 3, 3))

    def row(self, k: int) -> int:
        while not self.k0 <= k < self.k0 + self.m:
            k0, m = self.next, self.chunk
            self.R, self.k0, self.m, self.next = self.run.references(k0, m), k0, m, k0 + m  # the simulator's rows
        return k - self.k0


@dataclasses.dataclass(frozen=True)
class LogFiles:
    """Where the run's log goes: the final file (None: memory only), the stream, the temporary folder if any."""

    final: Path | None
    partial: Path
    tmpdir: Any


def open_log_files(out: str | Path | None, sc_name: str, ctrl_name: str, fmt: str, force: bool) -> LogFiles:
    from ..io.paths import log_file, prepare_out

    if out is None:
        import tempfile

        tmpdir = tempfile.TemporaryDirectory(prefix="ricsmc-rt-")
        return LogFiles(None, Path(tmpdir.name) / "run.partial.arrows", tmpdir)
    folder = prepare_out(Path(out))
    final = log_file(folder, sc_name, ctrl_name, fmt)
    partial = final.with_name(final.name.rsplit(".", 1)[0] + ".partial.arrows")
    if not force and (final.exists() or partial.exists()):
        raise ConfigError(f"{final if final.exists() else partial} exists; use --force to overwrite it")
    partial.unlink(missing_ok=True)
    return LogFiles(final, partial, None)
