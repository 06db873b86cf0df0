"""Law ``open-loop``: an input schedule (identification experiments, replay of logged inputs).

``P`` is a (M, 4) table of breakpoints [t, u1, u2, u3] held until the next row (ZOH); ``S`` (1,) holds the
current row index. The output is voltages, including u3, in the profile's input unit (CE 150: MU in [-1, 1];
TRMS: V), clipped to the plant's input limits by the actuator stage.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .._config import ConfigError, param
from ..actuator import ActuatorDesign
from ._spec import Design, DesignModel, Law

__all__ = ["OpenLoopConfig", "design", "step", "LAW", "schedule_table"]


@dataclass(frozen=True)
class OpenLoopConfig:
    """Input schedule (``[openloop]``, or ``[controllers.NAME]`` with ``kind = "open-loop"``)."""

    kind: str = param("open-loop", doc="control law", choices=("open-loop",))
    times: tuple[float, ...] = param((0.0,), "s", 0.0, 1e6, "breakpoint times")
    u1: tuple[float, ...] = param((0.0,), "MU|V", -10.0, 10.0, "main motor input (clipped to the plant's limits)")
    u2: tuple[float, ...] = param((0.0,), "MU|V", -10.0, 10.0, "tail motor input (clipped to the plant's limits)")
    u3: tuple[float, ...] = param((0.0,), "MU", -1.0, 1.0, "ballast command (CE 150)")
    csv_path: str = param("", doc="CSV with columns t,u1,u2,u3 (replaces the arrays when set)")


def schedule_table(cfg: OpenLoopConfig, path: str = "openloop") -> np.ndarray:
    """(M, 4) breakpoint table [t, u1, u2, u3] of the schedule, validated."""
    if cfg.csv_path:
        from ..synthesis.reference import check_csv_file

        f = check_csv_file(cfg.csv_path, path)
        try:
            with f.open(newline="", encoding="utf-8") as fh:
                rows = [[float(r[c]) for c in ("t", "u1", "u2", "u3")] for r in csv.DictReader(fh)]
        except (KeyError, ValueError, TypeError, UnicodeDecodeError, csv.Error, OSError) as exc:
            msg = f"{path}.csv_path {cfg.csv_path!r} needs numeric columns t,u1,u2,u3: {exc}"
            raise ConfigError(msg[:400]) from None
        table = np.asarray(rows, dtype=np.float64).reshape(-1, 4)
    else:
        n = len(cfg.times)
        for key in ("u1", "u2", "u3"):
            if len(getattr(cfg, key)) != n:
                raise ConfigError(
                    f"{path}.{key} must have {n} elements (one per {path}.times), got {len(getattr(cfg, key))}"
                )
        table = np.column_stack([cfg.times, cfg.u1, cfg.u2, cfg.u3]).astype(np.float64)
    if table.shape[0] < 1:
        raise ConfigError(f"{path} needs at least one breakpoint")
    if np.any(np.diff(table[:, 0]) < 0):
        raise ConfigError(f"{path}.times must be non-decreasing")
    if not math.isfinite(float(table.sum())):
        raise ConfigError(f"{path} values must be finite")
    return np.ascontiguousarray(table)


def design(cfg: OpenLoopConfig, model: DesignModel, ts: float, path: str = "openloop") -> Design:
    """The schedule table as parameters; voltages straight to the actuator's limits."""
    return Design(schedule_table(cfg, path), np.zeros(1), ActuatorDesign("voltage"))


@njit
def step(P, S, t, y, r, fb, cmd, diag):
    """Step contract: the row of the schedule holding at ``t``."""
    j = int(S[0])
    while j + 1 < P.shape[0] and P[j + 1, 0] <= t + 1e-12:
        j += 1
    S[0] = j
    cmd[0] = P[j, 1]
    cmd[1] = P[j, 2]
    cmd[2] = P[j, 3]
    for i in range(diag.shape[0]):
        for c in range(diag.shape[1]):
            diag[i, c] = np.nan


LAW = Law(
    kind="open-loop",
    summary="open-loop input schedule (identification, replay)",
    config=OpenLoopConfig,
    design=design,
    step=step,
    compiled=True,
    module=__name__,
    feedback=False,
)
