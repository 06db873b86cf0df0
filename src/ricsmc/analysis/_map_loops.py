"""The paper map's linear side: the loops of law (50) on the CE 150 twin per axis, their margins and phase
budget, the ideal-relay prediction, the small-signal maps over (T, λ2) and (T, Λ) and the PM thresholds
(:mod:`ricsmc.analysis.paper_map`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from ..plants import DEFAULT_PROFILE, get_profile
from ..scenario import load_scenario
from ..synthesis.design import loop_margins
from .harmonic import AxisLoop
from .relay import law50_relay_loop, relay_cycles, sigma_to_error

AXES = ("elevation", "azimuth")
PRESET = "ric-ismc"
HALF_PI = 0.5 * math.pi
#: parameter record of the paper's rig (the default profile, the CE 150; its fields are the paper's symbols)
RIG_PARAMS = get_profile(DEFAULT_PROFILE).params_type
S1_T = {"elevation": RIG_PARAMS().T1, "azimuth": RIG_PARAMS().T2}  # s, S1 motor constants (0.3, 0.25)
#: s: the *other* motor while an axis is swept, a tenth of its S1 value (T2 = 0.025 s for the elevation maps)
OTHER_T = {"elevation": S1_T["azimuth"] / 10.0, "azimuth": S1_T["elevation"] / 10.0}
TRACK_DEG = 1.0  # deg: "tracks" = every segment's ss_error and the residual oscillation within this
PSI_HOLD_DEG = 20.0  # deg: the elevation step target, the operating point of the elevation maps
PHI_STEP_DEG = 60.0  # deg: the azimuth step
STEP_TIME = 1.0  # s
STOP_TOL = 1e-6  # rad: an angle this close to its limit is on the stop
_IDX = {"elevation": 0, "azimuth": 1}
_T_KEY = {"elevation": "T1", "azimuth": "T2"}


def _preset(cfg: Any = None) -> Any:
    return cfg if cfg is not None else load_scenario("nominal").controller_config(PRESET)


def axis_loop(axis: str, plant: Any = None, cfg: Any = None, psi_deg: float = PSI_HOLD_DEG,
              **changes: Any) -> AxisLoop:  # fmt: skip
    """One axis of law (50) on the CE 150 at Table I elevation ``psi_deg`` (the azimuth's trim follows it).

    Parameters
    ----------
    axis : str
        "elevation" or "azimuth".
    plant : the paper rig's parameter record (:data:`RIG_PARAMS`, the CE 150's), optional
        The plant (default S1); the law's nominal model equals it (no uncertainty).
    cfg : RicIsmcConfig, optional
        The law's gains (default: the ``ric-ismc`` preset, the paper's).
    psi_deg : float, optional
        Operating point. Elevation: gravity stiffness ``g = τ_g cos ψ`` (ψ from the vertical, < 0 above the
        horizontal) and trim ``τ0 = τ_g cos ψ_table``; azimuth: ``τ0 = K u1`` (the reaction torque at trim).
    **changes
        Fields of :class:`~ricsmc.analysis.harmonic.AxisLoop` to override (e.g. ``T_motor=0.1``).
    """
    p = plant if plant is not None else RIG_PARAMS()
    c = _preset(cfg)
    q = math.radians(psi_deg)
    i = _IDX[axis]
    common = {"Lambda": c.Lambda[i], "lambda1": c.lambda1[i], "lambda2": c.lambda2[i],
              "wf": c.velocity_cutoff[i], "zf": c.velocity_damping, "v_coulomb": p.v_coulomb}  # fmt: skip
    if axis == "elevation":
        loop = AxisLoop(axis, p.a_psi, p.B_psi, p.C_psi, grav_stiffness=p.tau_g * math.cos(q + HALF_PI),
                        T_motor=p.T1, tau0=p.tau_g * math.cos(q), prop_a=p.a1, prop_b=p.b1, signed=False,
                        u_min=p.u1_min, u_max=p.u1_max, **common)  # fmt: skip
    elif axis == "azimuth":
        a_phi = p.a_psi if p.inertia_model == "sin" else p.a_phi
        loop = AxisLoop(axis, a_phi, p.B_phi, p.C_phi, grav_stiffness=0.0, T_motor=p.T2,
                        tau0=p.K * p.hover_u1(q), prop_a=p.a2, prop_b=p.b2, signed=True,
                        u_min=p.u2_min, u_max=p.u2_max, **common)  # fmt: skip
    else:
        raise ValueError(f"axis must be one of {', '.join(AXES)}, got {axis!r}")
    return loop.with_(**changes) if changes else loop


def margins(loop: AxisLoop) -> dict[str, float]:
    """:func:`ricsmc.synthesis.design.loop_margins` of the linear part of ``loop`` (λ2 = 0)."""
    return loop_margins(loop.a, loop.B, loop.grav_stiffness, loop.T_motor, loop.Lambda, loop.lambda1,
                        wf=loop.wf, zf=loop.zf)  # fmt: skip


def lag_phase_deg(T: float, w: float) -> float:
    """Phase of the motor double lag ``1/(T jω + 1)²``: ``−2 atan(ω T)`` [deg]."""
    return -2.0 * math.degrees(math.atan(w * T))


def phase_budget(loop: AxisLoop) -> dict[str, float]:
    """Where the phase margin goes: the crossover with and without the motor lag and the lag's phase there.

    ``PM = 180° + ∠(C F P)(jωc) + ∠lag(jωc)``: returns ``crossover`` ωc and ``phase_margin`` of the full loop,
    ``lag_phase`` ``−2 atan(ωc T)``, ``rest_phase`` (the law and the body at ωc), and ``crossover_no_lag``,
    ``phase_margin_no_lag`` of the same loop with ``T = 0`` with ``lag_phase_at_no_lag_crossover``.
    """
    full = margins(loop)
    bare = margins(loop.with_(T_motor=0.0))
    wc = full["crossover_rad_s"]
    lag = lag_phase_deg(loop.T_motor, wc)
    return {
        "crossover": wc,
        "phase_margin": full["phase_margin_deg"],
        "lag_phase": lag,
        "rest_phase": full["phase_margin_deg"] - 180.0 - lag,
        "crossover_no_lag": bare["crossover_rad_s"],
        "phase_margin_no_lag": bare["phase_margin_deg"],
        "lag_phase_at_no_lag_crossover": lag_phase_deg(loop.T_motor, bare["crossover_rad_s"]),
    }


@dataclass(frozen=True)
class RelayPrediction:
    """Ideal-relay describing function of one loop (NaN fields when no cycle is predicted).

    ``stuck`` is true when no switching cycle exists and the relay cannot carry the trim (``η2 < |τ0|``): σ
    sits at ``σ̄ = (η2 sgn τ0 − τ0)/η1`` and the switching term is a constant.
    """

    omega: float  # rad/s
    sigma_amplitude: float  # rad/s
    error_amplitude: float  # rad
    stuck: bool
    harmonic_ratio: float


def relay_prediction(loop: AxisLoop) -> RelayPrediction:
    """The stable cycle of :func:`ricsmc.analysis.relay.relay_cycles` for ``loop`` (load ``τ0``, no limits)."""
    nan = math.nan
    if loop.lambda2 <= 0.0:
        return RelayPrediction(nan, nan, nan, False, nan)
    num, den = law50_relay_loop(loop.a, loop.B, loop.grav_stiffness, loop.T_motor, loop.Lambda, loop.lambda1,
                                loop.wf, loop.zf)  # fmt: skip
    cycles = [c for c in relay_cycles(num, den, loop.eta2, loop.tau0) if c.stable]
    if not cycles:
        return RelayPrediction(nan, nan, nan, loop.eta2 < abs(loop.tau0), nan)
    c = max(cycles, key=lambda x: x.amplitude)
    e = c.amplitude * sigma_to_error(loop.Lambda, loop.wf, loop.zf, c.omega)
    return RelayPrediction(c.omega, c.amplitude, e, False, c.harmonic_ratio)


@dataclass
class SmallSignalMap:
    """Small-signal quantities of one axis on a (T, y) grid; arrays are (len(y), len(T)).

    ``y_name`` is "lambda2" (PM, GM, pole do not depend on it; the relay prediction does) or "Lambda".
    """

    axis: str
    y_name: str
    T: np.ndarray
    y: np.ndarray
    pm: np.ndarray  # deg
    gm: np.ndarray  # absolute ratio (control.margin)
    pole: np.ndarray  # largest real part of the linear closed loop [1/s]
    wc: np.ndarray  # gain crossover [rad/s]
    df_omega: np.ndarray  # ideal-relay cycle frequency [rad/s]
    df_error_deg: np.ndarray  # ideal-relay cycle, angle amplitude [deg]
    stuck: np.ndarray  # bool: the relay cannot carry the trim
    switch_lambda2: float = 0.0  # |τ0| / a: below it the relay cannot carry the trim torque [rad/s²]

    def rows(self) -> list[dict[str, Any]]:
        """Flat rows for the CSV."""
        out = []
        for j, yv in enumerate(self.y):
            for k, tv in enumerate(self.T):
                out.append({"axis": self.axis, "map": self.y_name, "T": tv, "y": yv, "pm_deg": self.pm[j, k],
                            "gm": self.gm[j, k], "max_pole": self.pole[j, k], "crossover": self.wc[j, k],
                            "df_omega": self.df_omega[j, k], "df_error_deg": self.df_error_deg[j, k],
                            "relay_stuck": bool(self.stuck[j, k])})  # fmt: skip
        return out


def small_signal_map(loop: AxisLoop, y_name: str, T: Sequence[float], y: Sequence[float]) -> SmallSignalMap:
    """Margins (and, for ``y_name = "lambda2"``, the ideal-relay prediction) of ``loop`` over (T, y)."""
    if y_name not in ("lambda2", "Lambda"):
        raise ValueError(f"y_name must be 'lambda2' or 'Lambda', got {y_name!r}")
    Ta = np.asarray(T, dtype=float)
    ya = np.asarray(y, dtype=float)
    shape = (ya.size, Ta.size)
    pm, gm, pole, wc = (np.full(shape, np.nan) for _ in range(4))
    dfw, dfe = np.full(shape, np.nan), np.full(shape, np.nan)
    stuck = np.zeros(shape, dtype=bool)
    for k, tv in enumerate(Ta):
        for j, yv in enumerate(ya):
            lp = loop.with_(T_motor=float(tv), **{y_name: float(yv)})
            if y_name == "Lambda" or j == 0:
                m = margins(lp)
            pm[j, k], gm[j, k] = m["phase_margin_deg"], m["gain_margin"]
            pole[j, k], wc[j, k] = m["max_real_closed_loop_pole"], m["crossover_rad_s"]
            if y_name == "lambda2":
                r = relay_prediction(lp)
                dfw[j, k], dfe[j, k], stuck[j, k] = r.omega, math.degrees(r.error_amplitude), r.stuck
    return SmallSignalMap(loop.axis, y_name, Ta, ya, pm, gm, pole, wc, dfw, dfe, stuck, abs(loop.tau0) / loop.a)


def threshold_T(loop: AxisLoop, pm_deg: float, T_lo: float = 1e-3, T_hi: float = 1.0) -> float:
    """The motor time constant at which the phase margin of ``loop`` equals ``pm_deg`` (NaN if not bracketed).

    The phase margin falls as T grows (the lag's phase ``−2 atan(ωT)``); Brent's method on ``PM(T) − pm_deg``.
    """

    def f(t: float) -> float:
        return margins(loop.with_(T_motor=t))["phase_margin_deg"] - pm_deg

    try:
        return float(brentq(f, T_lo, T_hi, xtol=1e-5))
    except ValueError:
        return math.nan
