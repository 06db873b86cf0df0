"""ricsmc: RIC-based integral sliding mode control and a Humosoft CE 150 digital twin."""

from ._config import ConfigError
from .control.controllers import Controller, ControllerConfig, build_controller
from .plant.params import CE150Params, WindParams
from .scenario import Scenario, list_scenarios, load_scenario
from .sim.result import SimResult, SimulationError
from .sim.simulator import simulate

__version__ = "0.1.0"

__all__ = [
    "CE150Params", "ConfigError", "Controller", "ControllerConfig", "Scenario", "SimResult", "SimulationError",
    "WindParams", "build_controller", "list_scenarios", "load_scenario", "simulate", "__version__",
]  # fmt: skip
