"""Plant profiles: one module per rig, named in one table.

A profile is data (a frozen parameter record) plus numba kernels chosen by name, never a compile-time
constant of the simulator. Adding a rig is one module exporting ``PROFILE`` plus one line in ``_MODULES``.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any

from .._config import ConfigError, short_repr
from ._profile import NominalModel, PlantProfile

__all__ = ["PROFILES", "DEFAULT_PROFILE", "get_profile", "profile_names", "params_of", "NominalModel", "PlantProfile"]

#: the profile of a scenario without ``plant.profile``, of the controller presets (scenarios/controllers.toml),
#: of a log written before profiles existed, and the rig of the paper (its map, ricsmc.analysis.paper_map)
DEFAULT_PROFILE = "ce150"

#: profile name -> module defining ``PROFILE``
_MODULES: dict[str, str] = {
    "ce150": "ricsmc.plants.ce150",
    "trms-33-220": "ricsmc.plants.trms",
}

_CACHE: dict[str, PlantProfile] = {}


def profile_names() -> list[str]:
    """Names of the registered plant profiles."""
    return list(_MODULES)


def get_profile(name: str) -> PlantProfile:
    """The registered profile ``name`` (ConfigError naming the choices otherwise)."""
    if name not in _MODULES:
        raise ConfigError(f"plant.profile must be one of {', '.join(_MODULES)}; got {short_repr(name)}")
    if name not in _CACHE:
        _CACHE[name] = importlib.import_module(_MODULES[name]).PROFILE
    return _CACHE[name]


class _Profiles:
    """Read-only mapping view of the registry (imports each profile module on first access)."""

    def __getitem__(self, name: str) -> PlantProfile:
        return get_profile(name)

    def __iter__(self):  # type: ignore[no-untyped-def]
        return iter(_MODULES)

    def __len__(self) -> int:
        return len(_MODULES)

    def __contains__(self, name: object) -> bool:
        return name in _MODULES


PROFILES = _Profiles()


def params_of(plant: Any) -> Any:
    """The nominal parameter record of ``plant``: a profile's parameter record itself, or a Scenario's ``plant``
    (ConfigError otherwise)."""
    inner = getattr(plant, "plant", None)
    if inner is not None and hasattr(inner, "profile"):
        return inner
    if not (dataclasses.is_dataclass(plant) and isinstance(getattr(plant, "profile", None), str)):
        raise ConfigError(f"plant must be a profile parameter record or a Scenario, got {type(plant).__name__}")
    return plant
