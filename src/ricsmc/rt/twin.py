"""The compiled twin as a plant that advances one sample time at a time (twin backend, UDP server, emulator).

It holds the true plant of a prepared :class:`~ricsmc.sim.simulator.Run` (state, packed parameters, sensor
noise, external torques) and steps it with the generated kernel module's pieces, exactly as the simulator's
period does: :meth:`sense` is ``sense_py``, :meth:`advance` is ``advance_py`` over the stage torques of the
period. Noise and stage torques are produced in chunks of ``chunk`` periods, in order, so that they are the
same numbers the simulator draws for the same seed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["TwinPlant"]


class TwinPlant:
    """The true plant of ``run`` at period ``k`` (state ``x`` at t = k Ts); inputs ``u`` in MU."""

    def __init__(self, run: Any, chunk: int = 250):
        sc = run.scenario
        self.run = run
        self.kmod = run.kmod
        self.ts, self.n_sub = float(sc.Ts), int(sc.substeps)
        self.x = run.x0.copy()
        self.u = run.u0.copy()
        self.k = 0
        self.info = np.zeros(4)
        self.chunk = int(chunk)
        self._k0 = 0
        self._m = 0
        self._DT = np.zeros((0, 2))
        self._NOISE = np.zeros((0, 2))
        self._next = 0  # first period of the next chunk to draw (the noise stream is sequential)

    def _ensure(self, k: int) -> int:
        """Row of period ``k`` in the current chunk (drawing chunks in order up to it)."""
        while not self._k0 <= k < self._k0 + self._m:
            r = self.run
            k0, m = self._next, self.chunk
            self._DT = r.disturbances.stage_table(k0, m, self.ts, self.n_sub, self.kmod)
            self._NOISE = r.noise.chunk(m)
            self._k0, self._m, self._next = k0, m, k0 + m
        return k - self._k0

    def sense(self, y: np.ndarray) -> None:
        """Encoder angles of the current state into ``y`` (2,) [rad] (noise and quantisation of the scenario)."""
        j = self._ensure(self.k)
        self.kmod.sense_py(self.x, self._NOISE[j], self.run.res, y)

    def advance(self, u: np.ndarray) -> int:
        """Hold ``u`` (3,) over period k and integrate to k + 1; stop contact (0/1), or -1 when the state left
        its bounds (``info`` holds the check's code, period, index and value)."""
        j = self._ensure(self.k)
        n = 3 * self.n_sub
        dt = self._DT[n * j : n * (j + 1)]
        k = self.k
        hit = self.kmod.advance_py(self.x, u, self.run.kp, self.run.xmax, dt, k * self.ts, self.ts, self.n_sub, k,
                                   self.info)  # fmt: skip
        self.k = k + 1
        return int(hit)
