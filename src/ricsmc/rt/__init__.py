"""Real-time experiments: the same laws and compiled pieces as the simulator, paced by the wall clock.

:func:`run_realtime` runs a scenario's controller against a backend (:mod:`ricsmc.rt.backends`: the compiled
twin, a UDP twin server, or a Humusoft MF624 card through Linux UIO) and streams a log in the simulator's
format with timing columns added. ``docs/realtime.md`` describes the loop, the safety behaviour and the
protocol. Names are imported lazily (the records of the ``[realtime]`` table are :mod:`ricsmc.rtconfig`).
"""

from __future__ import annotations

from typing import Any

__all__ = ["run_realtime", "RtResult", "RealtimeConfig", "SimClock", "WallClock", "backend_names"]

_LAZY = {
    "run_realtime": ".loop",
    "RtResult": ".loop",
    "RealtimeConfig": ".config",
    "SimClock": ".timing",
    "WallClock": ".timing",
    "backend_names": ".backends",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
