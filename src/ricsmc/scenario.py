"""Scenarios: versioned TOML files that build a plant, controllers, references and disturbances.

``load_scenario(name_or_path, overrides=None)`` reads a shipped scenario (``ricsmc/scenarios/NAME.toml``)
or a user file. A user file may set ``base = "paper-sim"`` to start from a shipped scenario and override
any key. Controllers come from ``ricsmc/scenarios/controllers.toml`` (presets) merged with the scenario's
``[controllers.NAME]`` tables. Unknown keys and out-of-range values raise :class:`ConfigError`.
"""

from __future__ import annotations

import copy
import dataclasses
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ._config import ConfigError, build, param, to_dict
from .control.controllers import ControllerConfig
from .control.reference import AxisReference
from .plant.params import CE150Params, WindParams

__all__ = [
    "Scenario", "SensorConfig", "UncertaintyConfig", "BallastConfig", "InitialConfig", "ReferenceConfig",
    "OpenLoopConfig", "load_scenario", "list_scenarios", "scenario_from_dict", "perturb", "WORST_CASE_SIGNS",
]  # fmt: skip

PERTURBABLE = (
    "a_psi", "B_psi", "C_psi", "tau_g", "m_l", "k_G", "a_phi", "B_phi", "C_phi", "T1", "a1", "b1", "T2",
    "a2", "b2", "K", "Tz", "Tp", "K_b", "T_b",
)  # fmt: skip

# Named worst case: sign of each relative deviation of the true plant from the nominal model.
# Reasoning (docs/uncertainty.md): lighter bodies (the nominal a_n overestimates -> higher loop gain),
# slower motors (more phase lag), less viscous damping, more Coulomb friction and coupling, a weaker tail.
WORST_CASE_SIGNS = {
    "a_psi": -1, "a_phi": -1, "T1": +1, "T2": +1, "B_psi": -1, "B_phi": -1, "C_psi": +1, "C_phi": +1,
    "k_G": +1, "m_l": +1, "K": +1, "a2": -1, "b2": -1, "Tz": +1, "Tp": -1, "tau_g": +1, "a1": -1, "b1": -1,
    "K_b": +1, "T_b": +1,
}  # fmt: skip


@dataclass(frozen=True)
class SensorConfig:
    """Encoder model (``[sensor]``): y = round((q + n) / res) * res, res = 2 pi / counts_per_rev."""

    counts_per_rev: int = param(4096, "counts/rev", 16, 10_000_000, "quadrature counts per revolution (assumed)")
    quantize: bool = param(False, doc="quantise the angles to the encoder resolution")
    noise_std_deg: float = param(0.0, "deg", 0.0, 10.0, "white Gaussian angle noise before quantisation")


@dataclass(frozen=True)
class UncertaintyConfig:
    """Parametric uncertainty (``[uncertainty]``): true = nominal * (1 + delta), |delta| <= level."""

    mode: str = param("none", doc="none | worst (WORST_CASE_SIGNS) | random (uniform, seeded)",
                      choices=("none", "worst", "random"))  # fmt: skip
    level: float = param(0.3, "", 0.0, 0.9, "relative bound of every deviation (paper: 0.3)")
    parameters: tuple[str, ...] = param(
        ("a_psi", "a_phi", "B_psi", "B_phi", "C_psi", "C_phi", "k_G", "m_l", "K", "T1", "T2", "a2", "b2"),
        doc="plant parameters perturbed; tau_g, a1, b1 excluded by default (hover infeasible past ~12 %)",
    )


@dataclass(frozen=True)
class BallastConfig:
    """Ballast servo command (``[ballast]``), u3 in MU of stroke."""

    initial: float = param(0.0, "MU", -1.0, 0.0, "u3 from t = 0 (mid-stroke = -0.5)")
    move_time: float = param(-1.0, "s", -1.0, 1e6, "time of the move; -1 = never")
    target: float = param(-1.0, "MU", -1.0, 0.0, "u3 after the move (end of stroke = -1)")


@dataclass(frozen=True)
class InitialConfig:
    """Initial condition (``[initial]``), Table I angles."""

    psi_deg: float = param(0.0, "deg", -45.0, 45.0, "initial elevation")
    phi_deg: float = param(0.0, "deg", -130.0, 130.0, "initial azimuth")
    trim: bool = param(True, doc="start in hover equilibrium (motors spinning, controller preloaded)")


@dataclass(frozen=True)
class ReferenceConfig:
    """References of both axes (``[reference.psi]``, ``[reference.phi]``)."""

    psi: AxisReference = param(AxisReference())
    phi: AxisReference = param(AxisReference())


@dataclass(frozen=True)
class OpenLoopConfig:
    """Input schedule for the ``open-loop`` controller (``[openloop]``): breakpoints held until the next."""

    times: tuple[float, ...] = param((0.0,), "s", 0.0, 1e6, "breakpoint times")
    u1: tuple[float, ...] = param((0.0,), "MU", -1.0, 1.0, "main motor voltage")
    u2: tuple[float, ...] = param((0.0,), "MU", -1.0, 1.0, "tail motor voltage")
    u3: tuple[float, ...] = param((0.0,), "MU", -1.0, 1.0, "ballast command")
    csv_path: str = param("", doc="CSV with columns t,u1,u2,u3 (replaces the arrays when set)")


@dataclass(frozen=True)
class Scenario:
    """A resolved, validated scenario."""

    name: str = param("custom", doc="scenario name")
    description: str = param("", doc="one-line description")
    duration: float = param(30.0, "s", 0.0, 1e5, "simulated time", open_lo=True)
    Ts: float = param(1e-3, "s", 0.0, 0.1, "controller sample time (ZOH)", open_lo=True)
    substeps: int = param(1, "", 1, 1000, "RK4 substeps per Ts")
    seed: int = param(0, "", 0, 2**63 - 1, "seed of noise and random uncertainty draws")
    controller: str = param("ric-ismc", doc="default controller name")
    plant: CE150Params = param(CE150Params())
    wind: WindParams = param(WindParams())
    uncertainty: UncertaintyConfig = param(UncertaintyConfig())
    sensor: SensorConfig = param(SensorConfig())
    reference: ReferenceConfig = param(ReferenceConfig())
    ballast: BallastConfig = param(BallastConfig())
    initial: InitialConfig = param(InitialConfig())
    openloop: OpenLoopConfig = param(OpenLoopConfig())
    controllers: tuple[tuple[str, ControllerConfig], ...] = dataclasses.field(default=(), compare=True)

    def check(self, path: str) -> None:
        for p in self.uncertainty.parameters:
            if p not in PERTURBABLE:
                raise ConfigError(f"uncertainty.parameters: unknown parameter {p!r}; allowed: {', '.join(PERTURBABLE)}")

    def controller_config(self, name: str) -> ControllerConfig:
        """The configuration of controller ``name`` (preset merged with scenario overrides)."""
        for n, c in self.controllers:
            if n == name:
                return c
        names = ", ".join(n for n, _ in self.controllers) + ", open-loop"
        raise ConfigError(f"unknown controller {name!r}; available: {names}")

    @property
    def controller_names(self) -> list[str]:
        return [n for n, _ in self.controllers]

    def to_dict(self) -> dict[str, Any]:
        d = to_dict(dataclasses.replace(self, controllers=()))
        d["controllers"] = {n: to_dict(c) for n, c in self.controllers}
        return d


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _shipped(name: str) -> dict[str, Any]:
    f = resources.files("ricsmc") / "scenarios" / f"{name}.toml"
    if not f.is_file():
        raise ConfigError(f"unknown scenario {name!r}; shipped scenarios: {', '.join(list_scenarios())}")
    return tomllib.loads(f.read_text())


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios."""
    d = resources.files("ricsmc") / "scenarios"
    return sorted(p.name[:-5] for p in d.iterdir() if p.name.endswith(".toml") and p.name != "controllers.toml")


def _read(name_or_path: str | Path) -> dict[str, Any]:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise ConfigError(f"scenario file {str(p)!r} does not exist")
        try:
            data = tomllib.loads(p.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"scenario file {str(p)!r} is not valid TOML: {exc}") from exc
        base = data.pop("base", None)
        if base is not None:
            data = _merge(_read(base), data)
        return data
    return _shipped(str(name_or_path))


def scenario_from_dict(data: dict[str, Any]) -> Scenario:
    """Validate a plain mapping into a :class:`Scenario` (controllers merged over the presets)."""
    data = dict(data)
    presets = tomllib.loads((resources.files("ricsmc") / "scenarios" / "controllers.toml").read_text())
    ctrl = _merge(presets, data.pop("controllers", {}) or {})
    if not isinstance(ctrl, dict):
        raise ConfigError("controllers must be a table of tables")
    built = tuple((n, build(ControllerConfig, c, f"controllers.{n}")) for n, c in ctrl.items())
    sc = build(Scenario, data)
    return dataclasses.replace(sc, controllers=built)


def load_scenario(name_or_path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """Load a shipped scenario by name or a TOML file, with optional nested ``overrides``."""
    data = _read(name_or_path)
    if overrides:
        data = _merge(data, overrides)
    return scenario_from_dict(data)


def perturb(nominal: CE150Params, unc: UncertaintyConfig, seed: int) -> tuple[CE150Params, dict[str, float]]:
    """True plant parameters and the relative deviations delta used (true = nominal * (1 + delta))."""
    if unc.mode == "none" or unc.level == 0.0:
        return nominal, {}
    if unc.mode == "worst":
        delta = {p: WORST_CASE_SIGNS.get(p, 1) * unc.level for p in unc.parameters}
    else:
        rng = np.random.default_rng([seed, 0x5EED])
        delta = {p: float(rng.uniform(-unc.level, unc.level)) for p in unc.parameters}
    values = {p: getattr(nominal, p) * (1.0 + d) for p, d in delta.items()}
    return build(CE150Params, {**to_dict(nominal), **values}, "plant (perturbed)"), delta
