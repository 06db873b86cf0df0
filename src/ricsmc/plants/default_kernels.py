"""The kernels of the default profile (:data:`ricsmc.plants.DEFAULT_PROFILE`), which the kernel template
:mod:`ricsmc.sim._kernels` binds as it stands (the generated kernel modules bind a run's own profile)."""

from .ce150 import apply_stops, measure, rhs_into

__all__ = ["apply_stops", "measure", "rhs_into"]
