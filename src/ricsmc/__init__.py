"""ricsmc: RIC-based integral sliding mode control, rotorcraft twins (Humusoft CE 150, Feedback TRMS).

Public surface (stable across refactors; see CHANGELOG.md for aliases)::

    from ricsmc import load_scenario, simulate
    result = simulate(load_scenario("paper-sim"), controller="ric-ismc-retuned")
    result.t, result.psi, result.psi_ref, result.phi, result.phi_ref, result.u, result.sigma
"""

from __future__ import annotations

import math
from typing import Any

from ._config import ConfigError
from .disturbances import WindParams
from .laws import get_law, law_kinds
from .linearize import linearize
from .plants import get_profile, profile_names
from .plants.ce150 import CE150Params
from .scenario import Scenario, list_scenarios, load_scenario
from .sim.ensemble import EnsembleResult, simulate_many
from .sim.result import SimResult, SimulationError
from .sim.simulator import Controller, simulate

__version__ = "0.2.0"

#: Alias kept for 0.1 code: the flat controller record is now one record per law kind.
from .laws.ric_ismc import RicIsmcConfig as ControllerConfig  # noqa: E402


def build_controller(name: str, cfg: Any, nominal: Any, ts: float, y0: tuple[float, float] = (0.0, 0.0),
                     u0: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Controller:  # fmt: skip
    """A :class:`Controller` for law config ``cfg`` designed on the nominal parameter record ``nominal``.

    ``y0`` [rad] and ``u0`` [MU] are the start angles and applied inputs (bumpless start).
    """
    from .laws import DesignModel

    law = get_law(cfg.kind, f"controllers.{name}.kind")
    prof = get_profile(nominal.profile)
    model = DesignModel(prof, nominal, prof.nominal(nominal), tuple(map(float, y0)), tuple(map(float, u0)))  # type: ignore[arg-type]
    if not math.isfinite(ts) or ts <= 0:
        raise ConfigError(f"Ts must be > 0 s, got {ts!r}")
    return Controller(name, law, cfg, law.design(cfg, model, ts, f"controllers.{name}"), ts)


__all__ = [
    "CE150Params", "ConfigError", "Controller", "ControllerConfig", "EnsembleResult", "Scenario", "SimResult",
    "SimulationError", "WindParams", "build_controller", "get_law", "get_profile", "law_kinds", "linearize",
    "list_scenarios", "load_scenario", "profile_names", "simulate", "simulate_many", "__version__",
]  # fmt: skip
