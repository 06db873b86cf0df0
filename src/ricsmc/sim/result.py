"""The simulation result: every recorded signal plus the resolved configuration it came from."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..laws._spec import D_DHAT, D_RATE, D_SIGMA, D_TAU
from ..plants import DEFAULT_PROFILE, get_profile

__all__ = ["SimResult", "TORQUE_NAMES", "SimulationError", "STATUSES", "FINISHED", "read_result"]

#: torque names of the default profile (a result built without ``torque_names``)
TORQUE_NAMES: tuple[str, ...] = get_profile(DEFAULT_PROFILE).torque_names
#: run statuses: ok; degraded (finished, but see ``status_reasons``; :mod:`ricsmc.status`); diverged; interrupted
STATUSES = ("ok", "degraded", "diverged", "interrupted")
#: statuses of runs that ran to their end (a degraded run finished; its reasons say what to look at)
FINISHED = ("ok", "degraded")


class SimulationError(RuntimeError):
    """The simulation stopped early (non-finite values or divergence). ``result`` holds what ran."""

    def __init__(self, message: str, result: SimResult):
        super().__init__(message)
        self.result = result


@dataclass
class SimResult:
    """Signals of one closed-loop run: rows at t = k Ts for every ``log_every``-th period k.

    Values are those at the start of each period; ``u`` is the input applied during it. Angles are in rad in
    the profile's user frame (CE 150: Table I, psi = 0 horizontal); ``x`` is the raw plant state (CE 150: psi
    from the vertical, see :mod:`ricsmc.plants.ce150`). After a failure the last row holds the state that
    tripped the check, with y, u and diag NaN.
    """

    t: np.ndarray  # (N,) s
    ref: np.ndarray  # (N, 3, 3): [psi, phi, aux] x [q, dq, ddq]; ref[:, 2, 0] = u3 command
    y: np.ndarray  # (N, 2) measured angles (encoder)
    x: np.ndarray  # (N, NX) plant state
    u: np.ndarray  # (N, 3) applied inputs [MU]
    diag: np.ndarray  # (N, 2, ND) sigma, d_hat, tau_cmd, rate_hat per axis
    torques: np.ndarray  # (N, len(torque_names)) named torques of the profile
    stops: np.ndarray  # (N,) 1 where a stop was touched during the row's periods
    scenario: Any
    controller: str
    seed: int
    true_plant: Any
    delta: dict[str, float]
    status: str = "ok"
    message: str = ""
    events: list[tuple[float, str]] = field(default_factory=list)
    wall_time: float = 0.0
    log_every: int = 1
    law: str = ""
    metrics: list[dict[str, Any]] = field(default_factory=list)  # full-rate metrics rows (ricsmc.metrics)
    window_metrics: list[dict[str, Any]] = field(default_factory=list)  # per evaluation window and axis
    step_metrics: list[dict[str, Any]] = field(default_factory=list)  # per reference step and axis
    status_reasons: list[str] = field(default_factory=list)
    torque_names: tuple[str, ...] = TORQUE_NAMES
    law_state: np.ndarray | None = field(default=None, repr=False)  # controller state at the end of the run
    #: what a report needs to know of the law, from its design (``Design.info``: gains, ``sigma_band`` per axis
    #: for the sliding-mode laws, poles, margins); logged as metadata ``ricsmc.law_info``
    law_info: dict[str, Any] = field(default_factory=dict)

    @property
    def Ts(self) -> float:
        return float(self.scenario.Ts)

    @property
    def profile(self) -> Any:
        return get_profile(self.true_plant.profile)

    @property
    def angles(self) -> np.ndarray:
        """(N, 2) true angles in the user frame [rad]."""
        return self.profile.user_angles(self.x)

    @property
    def psi(self) -> np.ndarray:
        """True elevation, user frame (CE 150: Table I angle) [rad]."""
        return self.angles[:, 0]

    @property
    def phi(self) -> np.ndarray:
        """True azimuth [rad]."""
        return self.angles[:, 1]

    @property
    def psi_ref(self) -> np.ndarray:
        return self.ref[:, 0, 0]

    @property
    def phi_ref(self) -> np.ndarray:
        return self.ref[:, 1, 0]

    @property
    def sigma(self) -> np.ndarray:
        return self.diag[:, :, D_SIGMA]

    @property
    def d_hat(self) -> np.ndarray:
        return self.diag[:, :, D_DHAT]

    @property
    def tau_cmd(self) -> np.ndarray:
        return self.diag[:, :, D_TAU]

    @property
    def rate_hat(self) -> np.ndarray:
        return self.diag[:, :, D_RATE]

    def error(self) -> np.ndarray:
        """(N, 2) tracking error e = q - q_ref of the true angles [rad]."""
        a = self.angles
        return np.stack([a[:, 0] - self.psi_ref, a[:, 1] - self.phi_ref], axis=1)

    def columns(self) -> dict[str, np.ndarray]:
        """Flat named columns for logs (the order of the Parquet file)."""
        a = self.angles
        cols: dict[str, np.ndarray] = {
            "t": self.t, "psi_ref": self.psi_ref, "psi": a[:, 0], "phi_ref": self.phi_ref, "phi": a[:, 1],
            "u1": self.u[:, 0], "u2": self.u[:, 1], "u3": self.u[:, 2],
            "psi_meas": self.y[:, 0], "phi_meas": self.y[:, 1],
            "dpsi_ref": self.ref[:, 0, 1], "ddpsi_ref": self.ref[:, 0, 2],
            "dphi_ref": self.ref[:, 1, 1], "ddphi_ref": self.ref[:, 1, 2], "u3_ref": self.ref[:, 2, 0],
            "sigma_psi": self.sigma[:, 0], "sigma_phi": self.sigma[:, 1],
            "dhat_psi": self.d_hat[:, 0], "dhat_phi": self.d_hat[:, 1],
            "tau_cmd_psi": self.tau_cmd[:, 0], "tau_cmd_phi": self.tau_cmd[:, 1],
            "rate_hat_psi": self.rate_hat[:, 0], "rate_hat_phi": self.rate_hat[:, 1],
        }  # fmt: skip
        for i, name in enumerate(self.profile.state_names):
            cols[f"x_{name}"] = self.x[:, i]
        for i, name in enumerate(self.torque_names):
            cols[name] = self.torques[:, i]
        cols["stop"] = self.stops.astype(np.int8)
        return cols


def read_result(path: str | Path) -> SimResult:
    """Rebuild a :class:`~ricsmc.sim.result.SimResult` from a log (no re-simulation).

    The result has the logged rows (decimated as written), the resolved scenario, the true plant and the
    full-rate metrics stored at the time of the run, so figures, metrics and reports work on it unchanged.
    """
    from ..io.logs import LogReadError, read_log

    cols, meta = read_log(path)
    for key in ("scenario", "true_plant", "controller", "status"):
        if key not in meta:
            raise LogReadError(f"{path}: not a ricsmc log: metadata key {key!r} missing")
    from .._config import ConfigError

    try:
        return _result(cols, meta)
    except ConfigError as exc:  # an embedded scenario or plant that no longer validates (edited, corrupted)
        raise LogReadError(f"{path}: its embedded configuration is not valid: {exc}") from None
    except (KeyError, TypeError, AttributeError, IndexError, ValueError) as exc:  # metadata of the wrong shape
        raise LogReadError(f"{path}: its metadata does not describe a run ({type(exc).__name__}: "
                           f"{str(exc)[:200]})") from None  # fmt: skip


def _result(cols: dict[str, np.ndarray], meta: dict[str, Any]) -> SimResult:
    from .._config import build
    from ..io.logs import _unjson
    from ..laws._spec import ND
    from ..scenario import scenario_from_dict

    sc = scenario_from_dict(meta["scenario"])
    prof = get_profile(meta["true_plant"].get("profile", DEFAULT_PROFILE))
    true_p = build(prof.params_type, meta["true_plant"], "true_plant")
    n = cols["t"].shape[0]

    def col(name: str) -> np.ndarray:
        return np.asarray(cols[name], dtype=np.float64) if name in cols else np.full(n, np.nan)

    ref = np.zeros((n, 3, 3))
    ref[:, 0, 0], ref[:, 0, 1], ref[:, 0, 2] = col("psi_ref"), col("dpsi_ref"), col("ddpsi_ref")
    ref[:, 1, 0], ref[:, 1, 1], ref[:, 1, 2] = col("phi_ref"), col("dphi_ref"), col("ddphi_ref")
    ref[:, 2, 0] = col("u3_ref")
    diag = np.full((n, 2, ND), np.nan)
    for j, name in enumerate(("sigma", "dhat", "tau_cmd", "rate_hat")):
        diag[:, 0, j], diag[:, 1, j] = col(f"{name}_psi"), col(f"{name}_phi")
    x = np.column_stack([col(f"x_{s}") for s in prof.state_names])
    metrics = [{k: _unjson(v) for k, v in r.items()} for r in meta.get("metrics", [])]
    windows = [{k: _unjson(v) for k, v in r.items()} for r in meta.get("window_metrics", [])]
    steps = [{k: _unjson(v) for k, v in r.items()} for r in meta.get("step_metrics", [])]
    return SimResult(
        t=col("t"), ref=ref, y=np.column_stack([col("psi_meas"), col("phi_meas")]), x=x,
        u=np.column_stack([col("u1"), col("u2"), col("u3")]), diag=diag,
        torques=np.column_stack([col(s) for s in prof.torque_names]),
        stops=np.asarray(cols["stop"] if "stop" in cols else np.zeros(n), dtype=np.int64), scenario=sc,
        controller=str(meta["controller"]), seed=int(meta.get("seed", sc.seed)), true_plant=true_p,
        delta=dict(meta.get("delta", {})), status=str(meta["status"]), message=str(meta.get("message", "")),
        events=[(float(t), str(m)) for t, m in meta.get("events", [])], log_every=int(meta.get("every", 1)),
        law=str(meta.get("law", "")), metrics=metrics, status_reasons=list(meta.get("status_reasons", [])),
        window_metrics=windows, step_metrics=steps,
        torque_names=prof.torque_names, law_info=dict(meta.get("law_info", {})),
    )  # fmt: skip
