"""The search space: the unit cube, each tunable gain mapped to its declared bounds (log scale where
declared: :class:`ricsmc.laws.Tunable`), and the candidate configurations built from it."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..laws._spec import Tunable


def decode(z: np.ndarray, tunables: Sequence[Tunable]) -> list[float]:
    """Gains from unit-cube coordinates ``z`` (clipped to [0, 1]): lo + z (hi - lo), or geometric on a log scale."""
    out = []
    for zi, t in zip(np.clip(z, 0.0, 1.0), tunables, strict=True):
        out.append(
            math.exp(math.log(t.lo) + zi * (math.log(t.hi) - math.log(t.lo))) if t.log else t.lo + zi * (t.hi - t.lo)
        )
    return out


def encode(values: Sequence[float], tunables: Sequence[Tunable]) -> np.ndarray:
    """Unit-cube coordinates of gains (the inverse of :func:`decode`, clipped to the bounds)."""
    z = []
    for v, t in zip(values, tunables, strict=True):
        v = min(max(float(v), t.lo), t.hi)
        z.append(
            (math.log(v) - math.log(t.lo)) / (math.log(t.hi) - math.log(t.lo)) if t.log else (v - t.lo) / (t.hi - t.lo)
        )
    return np.asarray(z)


def candidate_config(base: dict[str, Any], tunables: Sequence[Tunable], values: Sequence[float]) -> dict[str, Any]:
    """``base`` (a config dict) with the tunable elements set to ``values`` (rounded to 4 significant digits)."""
    cfg = json.loads(json.dumps(base))
    for t, v in zip(tunables, values, strict=True):
        v = float(f"{v:.4g}")
        if t.index is None:
            cfg[t.key] = v
        else:
            cfg[t.key][t.index] = v
    return cfg


def _current(cfg: dict[str, Any], tunables: Sequence[Tunable]) -> list[float]:
    return [float(cfg[t.key] if t.index is None else cfg[t.key][t.index]) for t in tunables]
