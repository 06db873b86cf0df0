"""Identification plans as data: the records a plant profile's plan is written in (:mod:`ricsmc.ident` runs them).

A profile names the module of its plan (``PlantProfile.ident_plan_module``, a module exporting ``PLAN``). The
records live here, below the identification code, so that a profile owns its plan without importing it.
"""

from __future__ import annotations

from dataclasses import dataclass

from .._config import ConfigError

__all__ = ["ExperimentSpec", "StageSpec", "Plan", "STAGE_ORDER"]

STAGE_ORDER = ("motors", "body", "coupling", "joint")


@dataclass(frozen=True)
class ExperimentSpec:
    """A standard experiment: its scenario name, the stages that fit it, channel weights, its role."""

    name: str
    stages: tuple[str, ...]  # stages fitting it ("joint" implied for every fitted experiment)
    weights: tuple[float, float] = (1.0, 1.0)  # (elevation, azimuth) weights of its NRMSE terms
    static: bool = False  # fitted by its settled windows (static characteristic), not by its trajectory
    holdout: bool = False  # validation only
    purpose: str = ""


@dataclass(frozen=True)
class StageSpec:
    """A stage: the parameters it frees and a one-line summary."""

    name: str
    free: tuple[str, ...]
    summary: str


@dataclass(frozen=True)
class Plan:
    """The identification plan of one plant profile."""

    profile: str
    experiments: tuple[ExperimentSpec, ...]
    stages: tuple[StageSpec, ...]
    anchors: tuple[str, ...]  # fixed at the prior's values: the scale of each axis (module docstring)

    def experiment(self, name: str) -> ExperimentSpec | None:
        """The spec of the standard experiment ``name`` (None for a user's own experiment)."""
        for e in self.experiments:
            if e.name == name:
                return e
        return None

    def stage(self, name: str) -> StageSpec:
        """The stage ``name`` (ConfigError listing the stages otherwise)."""
        for s in self.stages:
            if s.name == name:
                return s
        if name == "joint":
            return StageSpec("joint", self.all_free, "every free parameter on every fitted experiment")
        raise ConfigError(f"stage must be one of {', '.join([*(s.name for s in self.stages), 'joint'])}, got {name!r}")

    @property
    def all_free(self) -> tuple[str, ...]:
        out: list[str] = []
        for s in self.stages:
            out += [p for p in s.free if p not in out]
        return tuple(out)
