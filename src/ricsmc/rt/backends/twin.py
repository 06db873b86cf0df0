"""``twin``: the compiled twin in the loop's process, advanced one sample time per period of the clock.

Each write holds the inputs over the period and integrates the twin to the next one (the same compiled
pieces and inputs as :func:`ricsmc.sim.simulator.simulate`, so that on a simulated clock a run reproduces the
simulator bit for bit). Periods the loop skips (``overrun = "skip"``) are integrated with the inputs held,
so the twin stays on the wall clock.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..._config import ConfigError, short_repr
from ..twin import TwinPlant
from . import BackendClass, BackendError, BaseBackend

__all__ = ["TwinBackend", "BACKEND"]


class TwinBackend(BaseBackend):
    """The twin of the prepared run (spec ``twin``; no ``[realtime]`` table of its own)."""

    name = "twin"
    spec_syntax = "twin"
    applies_disturbances = True  # the twin's plant integrates the scenario's disturbance torques

    @classmethod
    def parse_arg(cls, rest: str, spec: str) -> str | None:
        if rest not in ("", ":"):
            raise ConfigError(f"--backend twin takes no argument, got {short_repr(spec)}")
        return ""

    def __init__(self, arg: str = "", cfg: Any = None):
        self.plant: TwinPlant | None = None
        self.state: np.ndarray = np.zeros(0)
        self.hit = 0
        self.u = np.zeros(3)

    def open(self, run: Any, clock: Any) -> None:
        self.plant = TwinPlant(run)
        self.plant._ensure(0)  # the first chunk of noise and stage torques before the clock starts
        self.state = self.plant.x.copy()
        self.u[:] = run.u0

    def _advance(self) -> None:
        assert self.plant is not None
        hit = self.plant.advance(self.u)
        if hit < 0:
            info = self.plant.info
            raise BackendError(f"twin state left its bounds at period {int(info[1])} (state index {int(info[2])} "
                               f"= {info[3]:.6g})")  # fmt: skip
        self.hit |= hit

    def read(self, k: int, y: np.ndarray) -> None:
        p = self.plant
        assert p is not None
        while p.k < k:  # periods skipped by the loop: inputs held
            self._advance()
        self.hit = 0
        p.sense(y)
        self.state[:] = p.x

    def write(self, k: int, u: np.ndarray) -> None:
        self.u[:] = u
        self._advance()

    def safe(self) -> None:
        self.u[:] = 0.0

    def close(self) -> None:
        self.safe()


BACKEND: BackendClass = TwinBackend
