"""Alias of :mod:`ricsmc.synthesis` (renamed in 0.3: ``ricsmc.control`` sat beside python-control, imported as
``control``; CHANGELOG.md). ``import ricsmc.control.reference`` and ``from ricsmc.control.design import ...`` keep
working; new code imports :mod:`ricsmc.synthesis`."""

import importlib
import sys

for _name in ("design", "estimator", "reference", "surface"):
    sys.modules[f"{__name__}.{_name}"] = importlib.import_module(f"ricsmc.synthesis.{_name}")
del _name
