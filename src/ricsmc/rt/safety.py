"""The safety envelope and the safe stop's output ramp.

:class:`Envelope` is checked every period on the measured angles (too close to the ends of the output range),
on their rates (difference over ``rate_window_s``) and on the inputs after the actuator stage. Leaving it
names the quantity, its value and the bound. :func:`ramp_value` is the main rotor's command during a safe
stop: linear from the last command to 0 over ``safe_ramp_s`` (the CE 150 at altitude sinks onto its stop
rather than dropping); the other outputs go to 0 at once.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["Envelope", "ramp_value", "SAFE_U"]

#: the safe inputs [MU]: 0 V on every output
SAFE_U = (0.0, 0.0, 0.0)


class Envelope:
    """Checks of ``[realtime.envelope]`` for a scenario's output range (user frame).

    The angle check of an axis arms once its angle is inside the envelope: a rig that starts at rest on a stop
    may lift off it.
    """

    def __init__(self, cfg: Any, sc: Any):
        (plo, phi), (alo, ahi) = sc.profile.output_limits_deg(sc.plant)
        m = cfg.stop_margin_deg
        self.enabled = bool(cfg.enabled)
        self.lo = np.radians([plo + m[0], alo + m[1]])
        self.hi = np.radians([phi - m[0], ahi - m[1]])
        self.rate_max = np.radians(cfg.max_rate_deg_s)
        # the tighter of the configured bound and the profile's own input limits (MU on the CE 150, V on the TRMS)
        lim = [max(abs(lo), abs(hi)) for lo, hi in sc.profile.input_limits(sc.plant)]
        self.u_max = np.minimum(np.asarray(cfg.max_command_mu, dtype=np.float64), lim)
        self.w = max(1, int(round(cfg.rate_window_s / sc.Ts)))
        self.hist = np.zeros((self.w, 2))
        self.n = 0
        self.dt = self.w * sc.Ts
        self.armed = [False, False]  # an axis that starts outside (at rest on a stop) is checked once inside

    def check_y(self, y: np.ndarray) -> str:
        """'' or why the measured angles ``y`` leave the envelope (called once per period, in order)."""
        if not self.enabled:
            return ""
        for i, name in ((0, "psi"), (1, "phi")):
            v = float(y[i])
            if not math.isfinite(v):
                return f"measured {name} is not finite ({v})"
            inside = self.lo[i] <= v <= self.hi[i]
            if inside:
                self.armed[i] = True
            elif self.armed[i]:
                return (f"measured {name} = {math.degrees(v):.2f} deg outside the envelope "
                        f"[{math.degrees(self.lo[i]):.2f}, {math.degrees(self.hi[i]):.2f}] deg "
                        "(realtime.envelope.stop_margin_deg)")  # fmt: skip
        j = self.n % self.w
        if self.n >= self.w:
            for i, name in ((0, "psi"), (1, "phi")):
                rate = (float(y[i]) - self.hist[j, i]) / self.dt
                if abs(rate) > self.rate_max[i]:
                    return (
                        f"measured d{name}/dt = {math.degrees(rate):.1f} deg/s beyond "
                        f"{math.degrees(self.rate_max[i]):.1f} deg/s (realtime.envelope.max_rate_deg_s)"
                    )
        self.hist[j, 0] = y[0]
        self.hist[j, 1] = y[1]
        self.n += 1
        return ""

    def check_u(self, u: np.ndarray) -> str:
        """'' or why the inputs ``u`` (3,) [MU] leave the envelope."""
        if not self.enabled:
            return ""
        for i in range(3):
            if not abs(float(u[i])) <= self.u_max[i]:
                return (f"input u{i + 1} = {float(u[i]):.4g} beyond {self.u_max[i]:g} (the smaller of "
                        "realtime.envelope.max_command_mu and the plant's input limit)")  # fmt: skip
        return ""


def ramp_value(u1: float, i: int, steps: int) -> float:
    """Main-rotor command at step ``i`` (1 .. steps) of a ramp from ``u1`` to 0."""
    if steps <= 0 or i >= steps:
        return 0.0
    return u1 * (1.0 - i / steps)
