"""The law contract: a law module owns its config record, its ``design`` and its ``step``.

Step contract (the same for the simulator, the real-time loop and replay; compiled or plain Python)::

    step(P, S, t, y, r, fb, cmd, diag) -> None

    P     law parameters from ``design`` (numba-typable: float64 arrays of any shape, or tuples of them)
    S     law state, float64 C-contiguous array of any shape, updated in place
    t     time of the period [s]
    y     (2,) measured angles, user frame [rad] (CE 150: Table I angles)
    r     (3, 3) reference: rows psi, phi = (q, dq, ddq) [rad, rad/s, rad/s^2]; r[2, 0] = u3 command [MU]
    fb    (2, 3) actuator feedback of the previous period per axis: (saturated side, applied torque [N*m],
          applied voltage [MU]) (:mod:`ricsmc.actuator`)
    cmd   (3,) output: torques [N*m] (``output = "torque"``) or voltages [MU] (``"voltage"``) of the two axes;
          cmd[2] arrives holding the scenario's u3 command and may be overwritten
    diag  (2, ND) output per axis: sigma [rad/s], d_hat [N*m], commanded torque [N*m], estimated rate
          [rad/s]; NaN where a law has no such quantity

``design(cfg, model, Ts) -> Design`` builds P and S from the nominal model only: the true plant is never
seen by a law.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ..actuator import ActuatorDesign
from ..plants._profile import NominalModel, PlantProfile

__all__ = ["Law", "Design", "DesignModel", "DesignFn", "StepFn", "Tunable", "D_SIGMA", "D_DHAT", "D_TAU", "D_RATE",
           "ND", "DIAG_NAMES"]  # fmt: skip

(
    D_SIGMA,  # sliding variable or the law's generalised error [rad/s]
    D_DHAT,  # disturbance estimate / compensation [N*m]
    D_TAU,  # commanded torque [N*m]
    D_RATE,  # estimated angular rate [rad/s]
    ND,
) = range(5)
DIAG_NAMES = ("sigma", "dhat", "tau_cmd", "rate_hat")


@dataclass(frozen=True)
class DesignModel:
    """What a law may know when it is designed: the nominal model, and the start of the run.

    ``y0`` are the initial angles (user frame, rad) and ``u0`` the inputs applied at the start (MU): the
    trim inputs when the run starts in equilibrium, else zeros. ``params`` is the nominal parameter record
    of the profile, for laws that linearise (:func:`ricsmc.linearize.linearize`).
    """

    profile: PlantProfile
    params: Any
    nominal: NominalModel
    y0: tuple[float, float] = (0.0, 0.0)
    u0: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Design:
    """A designed law: parameters, initial state, and what it asks of the actuator stage."""

    params: Any
    state0: np.ndarray
    actuator: ActuatorDesign = field(default_factory=ActuatorDesign)
    info: dict[str, Any] = field(default_factory=dict)  # design facts for reports (gains, poles, margins)


@dataclass(frozen=True)
class Tunable:
    """A gain ``ricsmc tune`` may search: config key, element of a pair (or None), bounds, log scale."""

    key: str
    index: int | None
    lo: float
    hi: float
    log: bool = True

    @property
    def label(self) -> str:
        return self.key if self.index is None else f"{self.key}[{self.index}]"


class DesignFn(Protocol):
    """``design(cfg, model, ts, path) -> Design``: the law's parameters and initial state on the nominal model;
    ``path`` names the config table in errors (ConfigError)."""

    def __call__(self, cfg: Any, model: DesignModel, ts: float, path: str = ..., /) -> Design: ...


#: ``step(P, S, t, y, r, fb, cmd, diag) -> None``: one period, writing ``S``, ``cmd`` (3,) and ``diag`` (2, ND)
#: in place (shapes in the module docstring); ``P`` is the design's params (an array, or any object for a Python
#: step such as the MPC's); a numba dispatcher when ``Law.compiled``
StepFn = Callable[[Any, np.ndarray, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray], None]


@dataclass(frozen=True)
class Law:
    """Registry entry of a control law."""

    kind: str
    summary: str
    config: type  # frozen config record of [controllers.NAME]
    design: DesignFn  # design(cfg, model, Ts, path) -> Design
    step: StepFn  # step(P, S, t, y, r, fb, cmd, diag), in place
    compiled: bool  # True: a numba dispatcher the compiled loop can bind; False: a Python step
    module: str  # import path of the module holding ``step`` (bound by the kernel generator)
    reference: str = ""  # literature reference of the law
    tunable: tuple[Tunable, ...] = ()  # the gains ``ricsmc tune`` searches, with their bounds
    feedback: bool = True  # False: an input schedule, not judged on tracking (ricsmc.status)
