"""Scenarios: versioned TOML files that name a plant profile, controllers, references and disturbances.

``load_scenario(name_or_path, overrides=None)`` reads a shipped scenario (``ricsmc/scenarios/NAME.toml``)
or a user file. A user file may set ``base = "paper-sim"`` (a shipped name, or a path relative to the
including file) to start from another scenario and override any key; chains are followed with cycle and
depth checks. Controllers come from ``ricsmc/scenarios/controllers.toml`` (presets) merged with the
scenario's ``[controllers.NAME]`` tables, each validated by its law's record (``kind``). Every malformed
input raises :class:`ConfigError` naming the field.
"""

from __future__ import annotations

import copy
import dataclasses
import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ._config import ConfigError, build, param, short_repr, to_dict
from .disturbances import BallastConfig, SensorConfig, TorqueSteps, WindParams
from .laws import get_law
from .laws.open_loop import OpenLoopConfig
from .plants import DEFAULT_PROFILE, get_profile
from .rtconfig import RealtimeConfig
from .scenario_files import list_scenarios, resolve
from .status import StatusConfig
from .synthesis.reference import AxisReference

__all__ = [
    "Scenario", "SensorConfig", "UncertaintyConfig", "BallastConfig", "InitialConfig", "ReferenceConfig",
    "OpenLoopConfig", "TorqueSteps", "load_scenario", "list_scenarios", "scenario_from_dict", "perturb",
    "read_toml", "MAX_BASE_DEPTH", "StatusConfig", "DEFAULT_CONTROLLER",
]  # fmt: skip

MAX_BASE_DEPTH = 16  # longest base chain
MAX_NESTING = 32  # deepest table/array nesting accepted in a scenario file
MAX_FILE_BYTES = 1 << 20
#: the controller a scenario runs when it names none: one that works on the twin (the paper-literal ``ric-ismc``
#: limit-cycles between the stops, docs/retuning.md)
DEFAULT_CONTROLLER = "ric-ismc-tuned"


@dataclass(frozen=True)
class UncertaintyConfig:
    """Parametric uncertainty (``[uncertainty]``): true = nominal * (1 + delta), |delta| <= level."""

    mode: str = param("none", doc="none | worst (the profile's named worst case) | random (uniform, seeded) | "
                      "given (the deviations in deltas, e.g. a vertex of the box)",
                      choices=("none", "worst", "random", "given"))  # fmt: skip
    level: float = param(0.3, "", 0.0, 0.9, "relative bound of every deviation (paper: 0.3)")
    parameters: tuple[str, ...] = param(
        ("a_psi", "a_phi", "B_psi", "B_phi", "C_psi", "C_phi", "k_G", "m_l", "K", "T1", "T2", "a2", "b2"),
        doc="plant parameters perturbed (default: the profile's list; CE 150: tau_g, a1, b1 excluded since "
        "hover is infeasible past ~12 %)",
    )
    deltas: tuple[float, ...] = param((), "", -0.9, 0.9, "mode = given: the relative deviation of each of "
                                      "parameters, in order, each within [-level, level]")  # fmt: skip

    def check(self, path: str) -> None:
        """mode = given needs one deviation per parameter, each inside the box [-level, level]."""
        if self.mode != "given":
            return
        if len(self.deltas) != len(self.parameters):
            raise ConfigError(f"{path}.deltas must have one value per parameter ({len(self.parameters)}: "
                              f"{', '.join(self.parameters)}) when mode = 'given', got {len(self.deltas)}")  # fmt: skip
        for p, d in zip(self.parameters, self.deltas, strict=True):
            if abs(d) > self.level * (1.0 + 1e-12):
                raise ConfigError(f"{path}.deltas: the deviation of {p} must be in [-level, level] = "
                                  f"[{-self.level:g}, {self.level:g}], got {d:g}")  # fmt: skip


@dataclass(frozen=True)
class InitialConfig:
    """Initial condition (``[initial]``), user-frame angles."""

    psi_deg: float = param(0.0, "deg", -180.0, 180.0, "initial elevation (within the output range)")
    phi_deg: float = param(0.0, "deg", -180.0, 180.0, "initial azimuth (within the output range)")
    trim: bool = param(True, doc="start in equilibrium (motors spinning, controller preloaded)")


@dataclass(frozen=True)
class ReferenceConfig:
    """References of both axes (``[reference.psi]``, ``[reference.phi]``)."""

    psi: AxisReference = param(AxisReference())
    phi: AxisReference = param(AxisReference())


@dataclass(frozen=True)
class Scenario:
    """A resolved, validated scenario."""

    name: str = param("custom", doc="scenario name")
    description: str = param("", doc="one-line description")
    duration: float = param(30.0, "s", 0.0, 1e5, "simulated time", open_lo=True)
    Ts: float = param(1e-3, "s", 1e-5, 0.1, "controller sample time (ZOH)")
    substeps: int = param(1, "", 1, 1000, "RK4 substeps per Ts")
    seed: int = param(0, "", 0, 2**63 - 1, "seed of noise and random uncertainty draws")
    log_every: int = param(1, "", 1, 100_000, "log every N-th period (metrics always use every period)")
    controller: str = param(DEFAULT_CONTROLLER, doc="default controller name (see `ricsmc scenarios`)")
    plant: Any = param(get_profile(DEFAULT_PROFILE).params_type(),
                       doc="nominal plant parameters of the profile named by plant.profile")  # fmt: skip
    wind: WindParams = param(WindParams())
    torque_steps: TorqueSteps = param(TorqueSteps())
    uncertainty: UncertaintyConfig = param(UncertaintyConfig())
    sensor: SensorConfig = param(SensorConfig())
    reference: ReferenceConfig = param(ReferenceConfig())
    ballast: BallastConfig = param(BallastConfig())
    initial: InitialConfig = param(InitialConfig())
    openloop: OpenLoopConfig = param(OpenLoopConfig())
    status: StatusConfig = param(StatusConfig())
    realtime: RealtimeConfig = param(RealtimeConfig())
    controllers: tuple[tuple[str, Any], ...] = dataclasses.field(default=(), compare=True)

    def check(self, path: str) -> None:
        prof = get_profile(self.plant.profile)
        for p in self.uncertainty.parameters:
            if p not in prof.perturbable:
                raise ConfigError(
                    f"uncertainty.parameters: unknown parameter {p!r} for profile {prof.name}; allowed: "
                    f"{', '.join(prof.perturbable)}"
                )
        (plo, phi_), (alo, ahi) = prof.output_limits_deg(self.plant)
        for key, v, lo, hi in (
            ("psi_deg", self.initial.psi_deg, plo, phi_),
            ("phi_deg", self.initial.phi_deg, alo, ahi),
        ):
            if not lo <= v <= hi:
                raise ConfigError(f"initial.{key} must be in [{lo:g}, {hi:g}] deg (the output range), got {v:g}")
        if self.duration / self.Ts < 1.0:
            raise ConfigError(
                f"duration must be at least one sample time (Ts = {self.Ts:g} s), got {self.duration:g} s"
            )
        if self.duration / self.Ts > 1e9:
            raise ConfigError(
                f"duration / Ts must be at most 1e9 periods, got {self.duration / self.Ts:.3g} "
                f"(duration {self.duration:g} s, Ts {self.Ts:g} s)"
            )

    @property
    def profile(self) -> Any:
        """The :class:`~ricsmc.plants.PlantProfile` of the plant."""
        return get_profile(self.plant.profile)

    @property
    def n_periods(self) -> int:
        """Number of control periods N = round(duration / Ts)."""
        return int(round(self.duration / self.Ts))

    def controller_config(self, name: str) -> Any:
        """The configuration of controller ``name`` (preset merged with scenario overrides)."""
        for n, c in self.controllers:
            if n == name:
                return c
        if name == "open-loop":
            return self.openloop
        names = ", ".join([n for n, _ in self.controllers] + ["open-loop"])
        raise ConfigError(f"unknown controller {short_repr(name)}; available: {names}")

    @property
    def controller_names(self) -> list[str]:
        return [n for n, _ in self.controllers]

    def to_dict(self) -> dict[str, Any]:
        d = to_dict(dataclasses.replace(self, controllers=()))
        d["controllers"] = {n: to_dict(c) for n, c in self.controllers}
        return d


# --------------------------------------------------------------------------------------------------
# reading files
# --------------------------------------------------------------------------------------------------
def _depth(v: Any, limit: int, where: str, level: int = 0) -> None:
    if level > limit:
        raise ConfigError(f"{where} nests tables or arrays deeper than {limit} levels")
    if isinstance(v, dict):
        for x in v.values():
            _depth(x, limit, where, level + 1)
    elif isinstance(v, list):
        for x in v:
            _depth(x, limit, where, level + 1)


def _parse_failure(exc: BaseException, text: str = "") -> str:
    """What a non-TOML parse failure of tomllib means, in words (with the line and key of a huge integer)."""
    if isinstance(exc, RecursionError):
        return f"tables or arrays nest too deeply (at most {MAX_NESTING} levels)"
    if isinstance(exc, ValueError) and "digits" in str(exc):
        where = ""
        m = re.search(r"[0-9_]{4000,}", text)
        if m:
            line_no = text.count("\n", 0, m.start()) + 1
            line = text[text.rfind("\n", 0, m.start()) + 1 : m.start()]
            key = line.partition("=")[0].strip()[:80]
            where = f"line {line_no}" + (f" ({key})" if key else "") + ": "
        return (
            f"{where}an integer has more digits than Python converts (4300); each number has to lie within its "
            "field's range (docs/configuration.md)"
        )
    return f"{type(exc).__name__}: {str(exc)[:200]}"


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file (UTF-8, optional BOM) into a dict; every failure is a :class:`ConfigError`."""
    where = f"scenario file {str(path)!r}"
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ConfigError(f"{where} is {size} bytes; scenario files must be at most {MAX_FILE_BYTES} bytes")
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{where} cannot be read: {exc.strerror or exc}") from None
    if b"\0" in raw:
        raise ConfigError(f"{where} is not a text file (it contains NUL bytes)")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{where} is not UTF-8 text (byte {exc.start}); save it as UTF-8") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where} is not valid TOML: {exc}") from None
    except (ValueError, RecursionError, MemoryError) as exc:  # integers beyond the conversion limit, deep arrays
        raise ConfigError(f"{where} cannot be parsed: {_parse_failure(exc, text)}") from None
    _depth(data, MAX_NESTING, where)
    return data


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


_PATH_KEYS = ("csv_path",)  # keys holding file paths: relative to the file that sets them


def _anchor_paths(data: Any, folder: Path) -> None:
    """Make relative ``csv_path`` values of a file's tables absolute, against the file's folder (in place)."""
    if isinstance(data, dict):
        for k, v in data.items():
            if k in _PATH_KEYS and isinstance(v, str) and v and "\0" not in v and not Path(v).is_absolute():
                data[k] = str(folder / v)
            else:
                _anchor_paths(v, folder)


def _read(ref: str | Path, origin: Path | None, chain: tuple[str, ...]) -> dict[str, Any]:
    """Read a scenario and its base chain. A name with no path separator and no ``.toml`` suffix is a shipped
    scenario; anything else is a file, relative to the including file's folder (or the working directory)."""
    src, shipped = resolve(ref, origin, "base" if chain else "scenario")
    if shipped:
        key = f"shipped:{ref}"
        data = tomllib.loads(src.read_text(encoding="utf-8"))
        here = None
    else:
        key = str(src)
        data = read_toml(src)
        here = src.parent
        _anchor_paths(data, here)
    if key in chain:
        raise ConfigError(f"base chain has a cycle: {' -> '.join((*chain, key))}")
    if len(chain) >= MAX_BASE_DEPTH:
        raise ConfigError(f"base chain is longer than {MAX_BASE_DEPTH} files: {' -> '.join(chain)}")
    base = data.pop("base", None)
    if base is not None:
        if not isinstance(base, str):
            raise ConfigError(f"base must be a string (a scenario name or a file path), got {short_repr(base)}")
        try:
            data = _merge(_read(base, here, (*chain, key)), data)
        except ConfigError as exc:  # named by the file whose base failed (once: the innermost one)
            msg = str(exc)
            named = msg.startswith("base chain") or ": base: " in msg
            raise ConfigError(msg if named else f"{key}: base: {msg}") from None
    return data


def _table(data: dict[str, Any], key: str) -> dict[str, Any]:
    v = data.get(key, {})
    if not isinstance(v, dict):
        raise ConfigError(f"{key} must be a table, got {short_repr(v)}")
    return v


def _build_controllers(data: dict[str, Any]) -> tuple[tuple[str, Any], ...]:
    presets = tomllib.loads((resources.files("ricsmc") / "scenarios" / "controllers.toml").read_text())
    over = _table(data, "controllers")
    merged = _merge(presets, over)
    out = []
    for name, table in merged.items():
        path = f"controllers.{name}"
        if not isinstance(table, dict):
            raise ConfigError(f"{path} must be a table with a kind, got {short_repr(table)}")
        if name == "open-loop":
            raise ConfigError(f"{path}: the name 'open-loop' is reserved for the [openloop] schedule")
        law = get_law(table.get("kind", "ric-ismc"), f"{path}.kind")
        out.append((name, build(law.config, table, path)))
    return tuple(out)


def _build_plant(data: dict[str, Any]) -> Any:
    table = _table(data, "plant")
    name = table.get("profile", DEFAULT_PROFILE)
    if not isinstance(name, str):
        raise ConfigError(f"plant.profile must be a string, got {short_repr(name)}")
    prof = get_profile(name)
    return build(prof.params_type, table, "plant")


def scenario_from_dict(data: dict[str, Any]) -> Scenario:
    """Validate a plain mapping into a :class:`Scenario` (controllers merged over the presets)."""
    if not isinstance(data, dict):
        raise ConfigError(f"a scenario must be a table, got {type(data).__name__}")
    data = dict(data)
    controllers = _build_controllers(data)
    plant = _build_plant(data)
    data.pop("controllers", None)
    data.pop("plant", None)
    unc = _table(data, "uncertainty")
    if "parameters" not in unc:  # the profile's default list
        data["uncertainty"] = {**unc, "parameters": list(get_profile(plant.profile).default_uncertain)}
    sc = build(Scenario, {**data, "plant": {}}, "", hooks={"plant": lambda _v, _p: plant})
    return dataclasses.replace(sc, controllers=controllers)


def load_scenario(name_or_path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """Load a shipped scenario by name or a TOML file, with optional nested ``overrides``."""
    data = _read(name_or_path, None, ())
    if overrides:
        if not isinstance(overrides, dict):
            raise ConfigError(f"overrides must be a table, got {short_repr(overrides)}")
        _depth(overrides, MAX_NESTING, "overrides")
        data = _merge(data, overrides)
    return scenario_from_dict(data)


def perturb(nominal: Any, unc: UncertaintyConfig, seed: int) -> tuple[Any, dict[str, float]]:
    """True plant parameters and the relative deviations delta used (true = nominal * (1 + delta))."""
    if unc.mode == "none" or unc.level == 0.0:
        return nominal, {}
    prof = get_profile(nominal.profile)
    if unc.mode == "worst":
        delta = {p: prof.worst_case_signs.get(p, 1) * unc.level for p in unc.parameters}
    elif unc.mode == "given":
        delta = {p: float(d) for p, d in zip(unc.parameters, unc.deltas, strict=True)}
    else:
        rng = np.random.default_rng([seed, 0x5EED])
        delta = {p: float(rng.uniform(-unc.level, unc.level)) for p in unc.parameters}
    values = {p: getattr(nominal, p) * (1.0 + d) for p, d in delta.items()}
    return build(type(nominal), {**to_dict(nominal), **values}, "plant (perturbed)"), delta
