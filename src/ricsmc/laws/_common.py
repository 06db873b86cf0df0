"""Design-time helpers shared by the laws: argument checks and the bumpless start."""

from __future__ import annotations

import math
from typing import Any

from .._config import ConfigError
from ..synthesis.estimator import velocity_filter_limit

__all__ = ["check_velocity_filter", "preload_sigma", "sliding_band", "AXES"]

AXES = ("elevation", "azimuth")


def check_velocity_filter(path: str, cutoff: tuple[float, float], damping: float, ts: float) -> None:
    """Reject a velocity-filter cutoff whose discrete filter would be unstable at ``ts``."""
    lim = velocity_filter_limit(damping)
    for i, ax in enumerate(AXES):
        if cutoff[i] * ts >= lim:
            raise ConfigError(
                f"{path}.velocity_cutoff[{i}] ({ax}) must be < {lim / ts:.6g} rad/s for a stable discrete filter "
                f"at Ts = {ts:g} s and velocity_damping = {damping:g} (cutoff*Ts < {lim:.4f}), got {cutoff[i]:g}"
            )


def preload_sigma(target: float, eta1: float, eta2: float, phi_bl: float) -> float:
    """sigma solving g(sigma) = eta1 sigma + eta2 sw(sigma) = target; g is monotone.

    With sgn (phi_bl = 0) and |target| <= eta2 no exact solution exists (the switching term's average
    carries the torque); sigma = 0 is returned.
    """
    if phi_bl > 0.0 and abs(target) <= (eta1 + eta2 / phi_bl) * phi_bl:
        return target / (eta1 + eta2 / phi_bl)  # inside the boundary layer: g linear
    if abs(target) <= eta2:
        return 0.0
    return (target - math.copysign(eta2, target)) / eta1


def sliding_band(cfg: Any, ts: float) -> list[float]:
    """Per axis, the band of |sigma| that counts as sliding: the boundary layer Phi, or 5 lambda2 Ts with sgn
    (the discrete chattering amplitude of eta2 sgn(sigma)/a_n held over Ts, with a factor 5 of margin)."""
    bl = cfg.boundary_layer
    l2 = cfg.lambda2
    return [bl[i] if bl[i] > 0.0 else 5.0 * l2[i] * ts for i in range(2)]
