"""ricsmc: RIC-based integral sliding mode control, rotorcraft twins (Humusoft CE 150, Feedback TRMS).

Public surface (stable across refactors; see CHANGELOG.md for aliases)::

    from ricsmc import load_scenario, simulate
    result = simulate(load_scenario("paper-sim"), controller="ric-ismc-retuned")
    result.t, result.psi, result.psi_ref, result.phi, result.phi_ref, result.u, result.sigma
"""

from __future__ import annotations

import importlib
import importlib.util
import math
from typing import TYPE_CHECKING, Any

from ._config import ConfigError
from ._version import __version__
from .linearize import linearize  # eager: the submodule's name is the function's (imports python-control lazily)

#: public name -> (module, attribute), imported on first use (PEP 562): ``import ricsmc`` and ``ricsmc --version``
#: stay cheap, and numba, scipy and python-control load only when a name that needs them is used.
_LAZY = {
    "WindParams": ("ricsmc.disturbances", "WindParams"),
    "get_law": ("ricsmc.laws", "get_law"),
    "law_kinds": ("ricsmc.laws", "law_kinds"),
    "get_profile": ("ricsmc.plants", "get_profile"),
    "profile_names": ("ricsmc.plants", "profile_names"),
    "CE150Params": ("ricsmc.plants.ce150", "CE150Params"),
    "Scenario": ("ricsmc.scenario", "Scenario"),
    "list_scenarios": ("ricsmc.scenario", "list_scenarios"),
    "load_scenario": ("ricsmc.scenario", "load_scenario"),
    "EnsembleResult": ("ricsmc.sim.ensemble", "EnsembleResult"),
    "simulate_many": ("ricsmc.sim.ensemble", "simulate_many"),
    "SimResult": ("ricsmc.sim.result", "SimResult"),
    "SimulationError": ("ricsmc.sim.result", "SimulationError"),
    "read_result": ("ricsmc.sim.result", "read_result"),
    "nlsys": ("ricsmc.iosys", "nlsys"),
    "Controller": ("ricsmc.sim.simulator", "Controller"),
    "simulate": ("ricsmc.sim.simulator", "simulate"),
    #: Alias kept for 0.1 code: the flat controller record is now one record per law kind.
    "ControllerConfig": ("ricsmc.laws.ric_ismc", "RicIsmcConfig"),
}

if TYPE_CHECKING:
    from .disturbances import WindParams
    from .iosys import nlsys
    from .laws import get_law, law_kinds
    from .laws.ric_ismc import RicIsmcConfig as ControllerConfig
    from .plants import get_profile, profile_names
    from .plants.ce150 import CE150Params
    from .scenario import Scenario, list_scenarios, load_scenario
    from .sim.ensemble import EnsembleResult, simulate_many
    from .sim.result import SimResult, SimulationError, read_result
    from .sim.simulator import Controller, simulate


def __getattr__(name: str) -> Any:
    """The public names of ``_LAZY``, imported on first access and then cached in the module; a subpackage or
    module name (``ricsmc.sim`` after ``import ricsmc``, as when the package imported everything) is imported."""
    if name in _LAZY:
        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
    elif not name.startswith("__") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module 'ricsmc' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


def build_controller(name: str, cfg: Any, nominal: Any, ts: float, y0: tuple[float, float] = (0.0, 0.0),
                     u0: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Controller:  # fmt: skip
    """A :class:`Controller` for law config ``cfg`` designed on the nominal parameter record ``nominal``.

    ``y0`` [rad] and ``u0`` [MU] are the start angles and applied inputs (bumpless start).
    """
    from .laws import DesignModel, get_law
    from .plants import get_profile
    from .sim.simulator import Controller

    law = get_law(cfg.kind, f"controllers.{name}.kind")
    prof = get_profile(nominal.profile)
    model = DesignModel(prof, nominal, prof.nominal(nominal), tuple(map(float, y0)), tuple(map(float, u0)))  # type: ignore[arg-type]
    if not math.isfinite(ts) or ts <= 0:
        raise ConfigError(f"Ts must be > 0 s, got {ts!r}")
    return Controller(name, law, cfg, law.design(cfg, model, ts, f"controllers.{name}"), ts)


__all__ = [
    "CE150Params", "ConfigError", "Controller", "ControllerConfig", "EnsembleResult", "Scenario", "SimResult",
    "SimulationError", "WindParams", "build_controller", "get_law", "get_profile", "law_kinds", "linearize",
    "list_scenarios", "load_scenario", "nlsys", "profile_names", "read_result", "simulate", "simulate_many",
    "__version__",
]  # fmt: skip
