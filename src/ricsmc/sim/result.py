"""The simulation result: every recorded signal plus the resolved configuration it came from."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..control._layout import D_DHAT, D_SIGMA, D_TAU
from ..plant.ce150 import PHI, PSI, STATE_NAMES
from ..plant.params import CE150Params

__all__ = ["SimResult", "TORQUE_NAMES", "SimulationError"]

TORQUE_NAMES = ("tau1", "tau2", "tau_r", "tau_cf", "tau_G", "tau_ballast", "tau_wind_psi", "tau_wind_phi",
                "a_phi", "da_phi")  # fmt: skip


class SimulationError(RuntimeError):
    """The simulation stopped early (non-finite values or divergence). ``result`` holds what ran."""

    def __init__(self, message: str, result: SimResult):
        super().__init__(message)
        self.result = result


@dataclass
class SimResult:
    """Signals of one closed-loop run, N samples at t = k Ts (values at the start of each period).

    Angles are in rad in the Table I convention (psi = 0 horizontal); ``x`` is the raw plant state
    (psi from the vertical, see :mod:`ricsmc.plant.ce150`).
    """

    t: np.ndarray  # (N,) s
    ref: np.ndarray  # (N, 3, 3): [psi, phi, ballast] x [q, dq, ddq]
    y: np.ndarray  # (N, 2) measured angles (encoder)
    x: np.ndarray  # (N, NX) plant state
    u: np.ndarray  # (N, 3) commanded inputs [MU]
    diag: np.ndarray  # (N, 2, ND) sigma, tau_dis_hat, tau_cmd per axis
    torques: np.ndarray  # (N, 10) see TORQUE_NAMES
    stops: np.ndarray  # (N,) 1 where a stop was touched during the period
    scenario: Any
    controller: str
    seed: int
    true_plant: CE150Params
    delta: dict[str, float]
    status: str = "ok"
    message: str = ""
    events: list[tuple[float, str]] = field(default_factory=list)
    wall_time: float = 0.0

    @property
    def Ts(self) -> float:
        return float(self.scenario.Ts)

    @property
    def psi(self) -> np.ndarray:
        """True elevation, Table I angle [rad]."""
        return self.x[:, PSI] - np.pi / 2

    @property
    def phi(self) -> np.ndarray:
        """True azimuth [rad]."""
        return self.x[:, PHI]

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

    def error(self) -> np.ndarray:
        """(N, 2) tracking error e = q - q_ref of the true angles [rad]."""
        return np.stack([self.psi - self.psi_ref, self.phi - self.phi_ref], axis=1)

    def columns(self) -> dict[str, np.ndarray]:
        """Flat named columns for logs (the order of the Parquet file)."""
        cols: dict[str, np.ndarray] = {
            "t": self.t, "psi_ref": self.psi_ref, "psi": self.psi, "phi_ref": self.phi_ref, "phi": self.phi,
            "u1": self.u[:, 0], "u2": self.u[:, 1], "u3": self.u[:, 2],
            "psi_meas": self.y[:, 0], "phi_meas": self.y[:, 1],
            "dpsi_ref": self.ref[:, 0, 1], "ddpsi_ref": self.ref[:, 0, 2],
            "dphi_ref": self.ref[:, 1, 1], "ddphi_ref": self.ref[:, 1, 2], "u3_ref": self.ref[:, 2, 0],
            "sigma_psi": self.sigma[:, 0], "sigma_phi": self.sigma[:, 1],
            "dhat_psi": self.d_hat[:, 0], "dhat_phi": self.d_hat[:, 1],
            "tau_cmd_psi": self.tau_cmd[:, 0], "tau_cmd_phi": self.tau_cmd[:, 1],
        }  # fmt: skip
        for i, name in enumerate(STATE_NAMES):
            cols[f"x_{name}"] = self.x[:, i]
        for i, name in enumerate(TORQUE_NAMES):
            cols[name] = self.torques[:, i]
        cols["stop"] = self.stops.astype(np.int8)
        return cols
