"""Alias of :mod:`ricsmc.rtconfig` (the records of a scenario's ``[realtime]`` table moved below the scenario, so
that :mod:`ricsmc.scenario` does not import the real-time package; CHANGELOG.md, 0.3)."""

from ..rtconfig import *  # noqa: F403
from ..rtconfig import __all__  # noqa: F401
