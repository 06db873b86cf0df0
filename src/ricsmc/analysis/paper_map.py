"""Why the paper's gains fail on the CE 150 twin, as a map over the motor time constants.

Law (50) with the paper's gains (preset ``ric-ismc``: Λ = diag(3.5, 5.5), λ1 = diag(0.4, 0.7), λ2 = diag(4, 4),
k = 0, sgn) on the twin with the S1 motors (T1 = 0.3 s, T2 = 0.25 s) limit-cycles. Three views of the same
question, per axis (elevation: T1; azimuth: T2), each on the plant the scenario builds:

1. **Small signal** (:func:`small_signal_map`): phase margin, gain margin and the largest closed-loop pole of
   the linear part (λ2 = 0) from :func:`ricsmc.synthesis.design.loop_margins`, over (T, λ2) and (T, Λ); λ2
   does not enter it.
2. **The relay** (:mod:`ricsmc.analysis.relay`, ideal-relay describing function, with the trim load ``τ0``
   as a bias): ``A = 4 η2 |G(jω0)|/π`` at the −180° crossing of ``G = σ/τ_v``. On the elevation the trim
   torque ``τ0 = τ_g cos ψ`` exceeds ``η2 = a_n λ2`` whenever ``λ2 < τ0/a_n`` (8.2 rad/s² at 20°): σ then sits at
   ``σ̄ = (η2 − τ0)/η1`` (≈ −10.6 rad/s at 20° for the paper's gains), the relay never switches and (50) is a
   linear PD + RIC law with a constant offset. The twin's relay cycle is bounded by the actuator's authority:
   :mod:`ricsmc.analysis.harmonic` balances the harmonic through the whole nonlinear chain (saturation, rotor
   curve, friction).
3. **Nonlinear runs** (:func:`run_point`): the ``nominal`` scenario shortened (steps 0 → 20° elevation and
   0 → 60° azimuth at t = 1 s, no noise, no uncertainty) with the ``ric-ismc`` preset, only ``plant.T1`` /
   ``plant.T2`` (and the swept gain of the swept axis) overridden; each run is classified (:func:`classify`).

While one axis is swept, the other motor is held at a tenth of its S1 value (``OTHER_T``) so that the other
axis tracks and its coupling torques stay small; the *diagonal* runs scale both motors together with the
paper's gains unchanged. :func:`paper_map` writes the figures (:mod:`ricsmc.analysis.figures`), the CSVs and
a summary (``ricsmc map``); :func:`map_section` is the hook for the study report.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import brentq

from ..plants import DEFAULT_PROFILE, get_profile
from ..scenario import Scenario, load_scenario
from ..sim.simulator import simulate
from ..synthesis.design import loop_margins
from .harmonic import AxisLoop, TwinCycle, twin_cycles
from .relay import law50_relay_loop, relay_cycles, sigma_to_error

__all__ = [
    "AXES", "PRESET", "OTHER_T", "TRACK_DEG", "S1_T", "PSI_HOLD_DEG", "PHI_STEP_DEG",
    "axis_loop", "lag_phase_deg", "phase_budget", "margins", "relay_prediction", "RelayPrediction",
    "SmallSignalMap", "small_signal_map", "map_scenario", "measure_oscillation", "classify", "RunPoint",
    "run_point", "MapGrids", "MapResult", "paper_map", "map_section", "threshold_T", "answer",
]  # fmt: skip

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


# --------------------------------------------------------------------------------------------------
# the loops of law (50) on the twin
# --------------------------------------------------------------------------------------------------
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


# --------------------------------------------------------------------------------------------------
# small-signal maps
# --------------------------------------------------------------------------------------------------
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


# --------------------------------------------------------------------------------------------------
# nonlinear runs
# --------------------------------------------------------------------------------------------------
def map_scenario(axis: str, T: float, other_T: float | None = None, lambda2: float | None = None,
                 Lambda: float | None = None, duration: float = 16.0,
                 plant: dict[str, float] | None = None) -> Scenario:  # fmt: skip
    """The ``nominal`` scenario shortened: steps at ``STEP_TIME`` to 20° (elevation) and 60° (azimuth).

    Only the plant's motor constants (``T`` on ``axis``, ``other_T`` on the other, default ``OTHER_T``) and,
    when given, the swept axis's ``lambda2`` or ``Lambda`` of the ``ric-ismc`` preset are overridden; no noise,
    no uncertainty (the ``nominal`` scenario's). ``plant`` adds plant overrides (e.g. to check the describing
    function where its hypotheses hold: a linear rotor, wide limits, no friction).
    """
    i = _IDX[axis]
    other = "azimuth" if axis == "elevation" else "elevation"
    over_plant = {_T_KEY[axis]: float(T), _T_KEY[other]: float(OTHER_T[axis] if other_T is None else other_T)}
    over_plant.update(plant or {})
    base = load_scenario("nominal").controller_config(PRESET)
    ctrl: dict[str, Any] = {}
    for key, val in (("lambda2", lambda2), ("Lambda", Lambda)):
        if val is not None:
            pair = list(getattr(base, key))
            pair[i] = float(val)
            ctrl[key] = pair
    over: dict[str, Any] = {
        "duration": float(duration),
        "plant": over_plant,
        "reference": {
            "psi": {"kind": "steps", "times": [0.0, STEP_TIME], "values_deg": [0.0, PSI_HOLD_DEG]},
            "phi": {"kind": "steps", "times": [0.0, STEP_TIME], "values_deg": [0.0, PHI_STEP_DEG]},
        },
    }
    if ctrl:
        over["controllers"] = {PRESET: ctrl}
    return load_scenario("nominal", over)


def measure_oscillation(t: np.ndarray, x: np.ndarray, hysteresis: float = 0.2) -> tuple[float, float, float]:
    """Frequency, half peak-to-peak and fundamental amplitude of the oscillation of ``x`` about its mean.

    Upward crossings of the mean with a hysteresis of ``hysteresis · std(x)`` (chattering does not count);
    ω = 2π / mean period between them (NaN with fewer than two crossings: not one period measured). The
    fundamental is the projection of ``x − x̄`` on ``e^{−jωt}`` over the whole periods between the first and
    last crossing.

    Returns
    -------
    (omega [rad/s], half_ptp, fundamental) in the units of x.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    ok = np.isfinite(x)
    t, x = t[ok], x[ok]
    if x.size < 4:
        return math.nan, math.nan, math.nan
    d = x - x.mean()
    half = float(np.ptp(d) / 2.0)
    thr = hysteresis * float(np.std(d))
    if thr <= 0.0:
        return math.nan, half, 0.0
    up = []
    state = 0
    for k in range(d.size):
        if d[k] > thr:
            if state < 0:
                up.append(k)
            state = 1
        elif d[k] < -thr:
            state = -1
    if len(up) < 2:
        return math.nan, half, math.nan
    ti = t[up]
    w = 2.0 * math.pi / float(np.mean(np.diff(ti)))
    a, b = up[0], up[-1]
    seg, ts = d[a:b], t[a:b]
    fund = float(2.0 * abs(np.mean(seg * np.exp(-1j * w * ts))))
    return w, half, fund


def classify(result: Any, axis: str, t_from: float | None = None) -> dict[str, Any]:
    """Classify one axis of a run: "stops", "tracks", "limit cycle" or "not settled", with its oscillation.

    * **stops**: the axis touched a mechanical stop after the step (its angle within ``STOP_TOL`` of a
      Table I limit) or the run diverged;
    * **tracks**: no stop, every segment's ``ss_error`` (``result.metrics``: mean |e| over the last 10 % of the
      segment) ≤ ``TRACK_DEG`` and the residual oscillation (half peak-to-peak of e over ``t ≥ t_from``) ≤
      ``TRACK_DEG``;
    * **limit cycle**: otherwise, with an oscillation measured (:func:`measure_oscillation`: at least one
      whole period after ``t_from``);
    * **not settled**: otherwise (off the stops, outside the band, no oscillation: a slow transient or drift).

    ``t_from`` defaults to half the duration. Returns the class and ``ss_error_deg``, ``amplitude_deg`` (half
    peak-to-peak of e), ``fundamental_deg``, ``omega`` (NaN if no oscillation), ``sigma_amplitude``
    (fundamental of σ) and ``stop_time`` (the run's, both axes).
    """
    i = _IDX[axis]
    sc = result.scenario
    t_from = 0.5 * sc.duration if t_from is None else t_from
    row = result.metrics[i] if result.metrics else {}
    ss = math.degrees(float(row.get("ss_error", math.nan)))
    q = result.angles[:, i]
    lo, hi = (sc.plant.psi_min_deg, sc.plant.psi_max_deg) if i == 0 else (sc.plant.phi_min_deg, sc.plant.phi_max_deg)
    after = result.t >= STEP_TIME
    on_stop = bool(np.any((q[after] <= math.radians(lo) + STOP_TOL) | (q[after] >= math.radians(hi) - STOP_TOL)))
    k = result.t >= t_from
    e = result.error()[k, i]
    w, half, fund = measure_oscillation(result.t[k], e)
    _, _, sfund = measure_oscillation(result.t[k], result.sigma[k, i])
    if result.status == "diverged" or on_stop:
        cls = "stops"
    elif ss <= TRACK_DEG and math.degrees(half) <= TRACK_DEG:
        cls = "tracks"
    elif math.isfinite(w):
        cls = "limit cycle"
    else:
        cls = "not settled"
    return {"class": cls, "ss_error_deg": ss, "amplitude_deg": math.degrees(half),
            "fundamental_deg": math.degrees(fund), "omega": w, "sigma_amplitude": sfund,
            "stop_time": float(row.get("stop_time", math.nan))}  # fmt: skip


@dataclass(frozen=True)
class RunPoint:
    """One classified nonlinear run with the predictions at its parameters."""

    axis: str
    T: float
    lambda2: float
    Lambda: float
    other_T: float
    cls: str
    ss_error_deg: float
    amplitude_deg: float
    fundamental_deg: float
    omega: float
    sigma_amplitude: float
    stop_time: float
    pm_deg: float
    df_omega: float = math.nan  # ideal relay
    df_error_deg: float = math.nan
    hb_omega: float = math.nan  # twin harmonic balance (stable solution), if computed
    hb_error_deg: float = math.nan
    hb_sigma_amplitude: float = math.nan


def run_point(axis: str, T: float, lambda2: float | None = None, Lambda: float | None = None,
              other_T: float | None = None, duration: float = 16.0, harmonic: bool = False) -> RunPoint:  # fmt: skip
    """Simulate and classify one point of the map, with the small-signal and relay predictions there.

    ``harmonic`` also solves the twin's harmonic balance (:func:`ricsmc.analysis.harmonic.twin_cycles`,
    about a second) and keeps its stable solution of largest amplitude.
    """
    sc = map_scenario(axis, T, other_T, lambda2, Lambda, duration)
    res = simulate(sc, PRESET, raise_on_failure=False)
    c = classify(res, axis)
    cfg = sc.controller_config(PRESET)
    i = _IDX[axis]
    loop = axis_loop(axis, sc.plant, cfg)
    m = margins(loop)
    r = relay_prediction(loop)
    hb: TwinCycle | None = None
    if harmonic:
        stable = [x for x in twin_cycles(loop) if x.stable]
        hb = max(stable, key=lambda x: x.error_amplitude) if stable else None
    other = getattr(sc.plant, _T_KEY["azimuth" if axis == "elevation" else "elevation"])
    return RunPoint(
        axis, float(T), float(cfg.lambda2[i]), float(cfg.Lambda[i]), float(other), c["class"], c["ss_error_deg"],
        c["amplitude_deg"], c["fundamental_deg"], c["omega"], c["sigma_amplitude"], c["stop_time"],
        m["phase_margin_deg"], r.omega, math.degrees(r.error_amplitude),
        hb.omega if hb else math.nan, math.degrees(hb.error_amplitude) if hb else math.nan,
        hb.sigma_amplitude if hb else math.nan,
    )  # fmt: skip


# --------------------------------------------------------------------------------------------------
# the whole map
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MapGrids:
    """Grids of one map run (``quick`` is the CI-scale one)."""

    T: tuple[float, ...]  # s, small-signal grid
    lambda2: tuple[float, ...]  # rad/s^2
    Lambda: tuple[float, ...]  # 1/s
    run_T: tuple[float, ...]  # s, nonlinear runs
    run_lambda2: tuple[float, ...]
    run_Lambda: tuple[float, ...]
    diagonal: tuple[float, ...]  # factors k on both S1 motors
    duration: float  # s per run
    harmonic: bool  # twin harmonic balance at the paper-gain runs

    @classmethod
    def default(cls) -> MapGrids:
        return cls(
            T=tuple(np.geomspace(0.02, 0.5, 22)), lambda2=tuple(np.linspace(0.0, 12.0, 25)),
            Lambda=tuple(np.geomspace(0.5, 8.0, 17)), run_T=(0.02, 0.03, 0.05, 0.08, 0.12, 0.2, 0.3, 0.5),
            run_lambda2=(0.0, 2.0, 4.0, 10.0), run_Lambda=(1.0, 2.0, 3.5, 5.5),
            diagonal=(1.0, 0.5, 0.3, 0.2, 0.1), duration=16.0, harmonic=True,
        )  # fmt: skip

    @classmethod
    def quick(cls) -> MapGrids:
        return cls(
            T=tuple(np.geomspace(0.02, 0.5, 7)), lambda2=(0.0, 4.0, 8.0, 12.0), Lambda=(0.5, 2.0, 3.5, 8.0),
            run_T=(0.03, 0.3), run_lambda2=(4.0,), run_Lambda=(), diagonal=(1.0, 0.1), duration=16.0,
            harmonic=False,
        )  # fmt: skip


@dataclass
class MapResult:
    """Everything :func:`paper_map` computed and wrote."""

    maps: dict[tuple[str, str], SmallSignalMap]
    runs: list[RunPoint]
    diagonal: list[dict[str, Any]]
    answer: dict[str, Any]
    paragraph: str
    files: dict[str, Path] = field(default_factory=dict)


def _paper_value(axis: str, key: str) -> float:
    return float(getattr(_preset(), key)[_IDX[axis]])


def answer(runs: Sequence[RunPoint], psi_points: Sequence[float] = (-45.0, 0.0, PSI_HOLD_DEG, 45.0)) -> dict[str, Any]:
    """The map's answer per axis: motor time constants for PM = 30° and PM = 0 and what the runs measured.

    Elevation thresholds are taken over the operating points ``psi_points`` (the smallest T is the binding
    one). From the runs at the paper's gains: the largest T that tracks, and (interpolated, log-log) the T at
    which the measured residual oscillation reaches ``TRACK_DEG``.
    """
    out: dict[str, Any] = {}
    for axis in AXES:
        pts = psi_points if axis == "elevation" else (PSI_HOLD_DEG,)
        t30 = {p: threshold_T(axis_loop(axis, psi_deg=p), 30.0) for p in pts}
        t0 = {p: threshold_T(axis_loop(axis, psi_deg=p), 0.0) for p in pts}
        paper = sorted(
            (r for r in runs if r.axis == axis and r.lambda2 == _paper_value(axis, "lambda2")
             and r.Lambda == _paper_value(axis, "Lambda")), key=lambda r: r.T)  # fmt: skip
        tracks = [r.T for r in paper if r.cls == "tracks"]
        fails = [r.T for r in paper if r.cls != "tracks"]
        largest = max((t for t in tracks if not fails or t < min(fails)), default=math.nan)
        amp_T = math.nan
        for a, b in zip(paper[:-1], paper[1:], strict=True):
            if a.cls != "stops" and b.cls != "stops" and a.amplitude_deg <= TRACK_DEG < b.amplitude_deg:
                la, lb = math.log(max(a.amplitude_deg, 1e-6)), math.log(b.amplitude_deg)
                f = (math.log(TRACK_DEG) - la) / (lb - la)
                amp_T = math.exp(math.log(a.T) + f * (math.log(b.T) - math.log(a.T)))
                break
        lp = axis_loop(axis)
        out[axis] = {
            "T_pm30": t30, "T_pm0": t0, "T_pm30_min": min(t30.values()), "T_pm0_min": min(t0.values()),
            "S1_T": S1_T[axis], "S1_pm": margins(lp)["phase_margin_deg"], "budget": phase_budget(lp),
            "largest_tracking_T": largest, "T_amplitude_1deg": amp_T,
            "relay_switch_lambda2": abs(lp.tau0) / lp.a,
            "paper_runs": [asdict(r) for r in paper],
        }  # fmt: skip
    return out


def _fmt(v: float, nd: int = 3) -> str:
    return "n/a" if not (isinstance(v, float | int) and math.isfinite(v)) else f"{v:.{nd}g}"


def _paragraph(ans: dict[str, Any], diagonal: Sequence[dict[str, Any]]) -> str:
    el, az = ans["elevation"], ans["azimuth"]
    b = el["budget"]
    diag = "; ".join(
        f"k = {d['k']:g} (T1 = {d['T1']:.3g} s, T2 = {d['T2']:.3g} s): elevation {d['elevation']}, azimuth "
        f"{d['azimuth']} ({d['azimuth_amplitude_deg']:.2g}°)"
        for d in diagonal
    )
    return (
        f"With the paper's gains the linear part of law (50) crosses over at {b['crossover']:.2f} rad/s on the "
        f"elevation at {PSI_HOLD_DEG:g}°, where the S1 double lag 1/({el['S1_T']:g} s + 1)² costs "
        f"{-b['lag_phase']:.0f}° while the law and body leave {180 + b['rest_phase']:.0f}°: PM = "
        f"{b['phase_margin']:.0f}°. Elevation: PM ≥ 30° needs T1 ≤ {_fmt(el['T_pm30_min'])} s, PM > 0 needs "
        f"T1 ≤ {_fmt(el['T_pm0_min'])} s (worst of ψ = −45°…45°); its relay never switches (a_n λ2 is below the "
        f"trim torque for λ2 < {el['relay_switch_lambda2']:.1f} rad/s²), so no chattering cycle, and the runs "
        f"track up to T1 = {_fmt(el['largest_tracking_T'])} s. Azimuth: PM ≥ 30° needs T2 ≤ "
        f"{_fmt(az['T_pm30_min'])} s, PM > 0 T2 ≤ {_fmt(az['T_pm0_min'])} s; its relay cycle, bounded by the tail's "
        f"authority, stays within {TRACK_DEG:g}° for T2 ≤ {_fmt(az['T_amplitude_1deg'])} s (measured). Both motors "
        f"scaled by k: {diag}."
    )


def _diagonal_runs(ks: Sequence[float], duration: float) -> list[dict[str, Any]]:
    out = []
    for k in ks:
        T1, T2 = S1_T["elevation"] * k, S1_T["azimuth"] * k
        sc = map_scenario("elevation", T1, T2, duration=duration)
        res = simulate(sc, PRESET, raise_on_failure=False)
        row: dict[str, Any] = {"k": k, "T1": T1, "T2": T2}
        for axis in AXES:
            c = classify(res, axis)
            row[axis] = c["class"]
            row[f"{axis}_amplitude_deg"] = c["amplitude_deg"]
            row[f"{axis}_ss_error_deg"] = c["ss_error_deg"]
            row[f"{axis}_omega"] = c["omega"]
        out.append(row)
    return out


def _write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as fh:
        if rows:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            for r in rows:
                w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return path


def _json_safe(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _json_safe(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_json_safe(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, np.floating | np.integer | np.bool_):
        return v.item()
    return v


MAP_TITLE = "Why the paper's gains fail: the map over the motor time constants"
MAP_CSV = ("paper_map_grid.csv", "paper_map_runs.csv", "paper_map_diagonal.csv")


def paper_map(out_dir: str | Path, quick: bool = False, progress: Callable[[str], None] | None = None,
              grids: MapGrids | None = None) -> MapResult:  # fmt: skip
    """Compute the map and write ``paper_map.png``, ``paper_map_cycles.png``, ``paper_map_grid.csv``,
    ``paper_map_runs.csv``, ``paper_map_diagonal.csv``, ``paper_map.md`` and ``paper_map.json`` into ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Output folder (created).
    quick : bool, optional
        CI-scale grids (:meth:`MapGrids.quick`) instead of :meth:`MapGrids.default`.
    progress : callable, optional
        Called with a short message after each stage.
    grids : MapGrids, optional
        Explicit grids (override ``quick``).
    """
    from .figures import fig_cycles, fig_paper_map

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    g = grids or (MapGrids.quick() if quick else MapGrids.default())
    note = progress or (lambda _m: None)
    maps: dict[tuple[str, str], SmallSignalMap] = {}
    for axis in AXES:
        base = axis_loop(axis)
        maps[(axis, "lambda2")] = small_signal_map(base, "lambda2", g.T, g.lambda2)
        maps[(axis, "Lambda")] = small_signal_map(base, "Lambda", g.T, g.Lambda)
        note(f"small-signal maps {axis}")
    runs: list[RunPoint] = []
    for axis in AXES:
        l2p, lap = _paper_value(axis, "lambda2"), _paper_value(axis, "Lambda")
        todo = {(T, l2, lap) for T in g.run_T for l2 in g.run_lambda2} | {
            (T, l2p, la) for T in g.run_T for la in g.run_Lambda
        }
        todo |= {(T, l2p, lap) for T in g.run_T}
        for T, l2, la in sorted(todo):
            paper = l2 == l2p and la == lap
            runs.append(run_point(axis, T, l2, la, duration=g.duration, harmonic=g.harmonic and paper))
        note(f"nonlinear runs {axis} ({len(todo)})")
    diagonal = _diagonal_runs(g.diagonal, g.duration)
    note(f"diagonal runs ({len(diagonal)})")
    ans = answer(runs)
    paragraph = _paragraph(ans, diagonal)
    files = {
        "figure": fig_paper_map(maps, runs, out / "paper_map.png"),
        "cycles": fig_cycles(runs, out / "paper_map_cycles.png"),
        "grid_csv": _write_csv(out / "paper_map_grid.csv", [r for m in maps.values() for r in m.rows()]),
        "runs_csv": _write_csv(out / "paper_map_runs.csv", [asdict(r) for r in runs]),
        "diagonal_csv": _write_csv(out / "paper_map_diagonal.csv", diagonal),
    }
    md = out / "paper_map.md"
    md.write_text(_markdown(paragraph, ans, diagonal), encoding="utf-8")
    files["summary"] = md
    summary = {"title": MAP_TITLE, "paragraph": paragraph, "answer": ans, "diagonal": diagonal, "quick": quick,
               "figures": [files["figure"].name, files["cycles"].name], "csv": list(MAP_CSV)}  # fmt: skip
    js = out / "paper_map.json"
    js.write_text(json.dumps(_json_safe(summary), indent=1, ensure_ascii=False), encoding="utf-8")
    files["json"] = js
    note("written")
    return MapResult(maps, runs, diagonal, ans, paragraph, files)


def _markdown(paragraph: str, ans: dict[str, Any], diagonal: Sequence[dict[str, Any]]) -> str:
    lines = ["# Why the paper's gains fail on the twin: the map", "", paragraph, "",
             "| axis | T for PM = 30° [s] | T for PM = 0 [s] | S1 T [s] | S1 PM [deg] | largest T that tracks [s] |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for axis in AXES:
        a = ans[axis]
        lines.append(f"| {axis} | {_fmt(a['T_pm30_min'])} | {_fmt(a['T_pm0_min'])} | {a['S1_T']:g} | "
                     f"{a['S1_pm']:.1f} | {_fmt(a['largest_tracking_T'])} |")  # fmt: skip
    lines += ["", "Runs at the paper's gains (class; measured oscillation vs the describing functions):", "",
              "| axis | T [s] | PM [deg] | class | ss_error [deg] | residual e, half p-p [deg] | fundamental [deg] | "
              "ω [rad/s] | ideal relay ω / fundamental | twin harmonic balance ω / fundamental |",
              "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for axis in AXES:
        for r in ans[axis]["paper_runs"]:
            lines.append(
                f"| {axis} | {r['T']:g} | {r['pm_deg']:.1f} | {r['cls']} | {_fmt(r['ss_error_deg'])} | "
                f"{_fmt(r['amplitude_deg'])} | {_fmt(r['fundamental_deg'])} | {_fmt(r['omega'])} | "
                f"{_fmt(r['df_omega'])} / {_fmt(r['df_error_deg'])}° | {_fmt(r['hb_omega'])} / "
                f"{_fmt(r['hb_error_deg'])}° |"
            )
    lines += ["", "Both motors scaled by k (paper's gains):", "", "| k | T1 [s] | T2 [s] | elevation | azimuth |",
              "|---|---|---|---|---|"]  # fmt: skip
    for d in diagonal:
        lines.append(
            f"| {d['k']:g} | {d['T1']:.3g} | {d['T2']:.3g} | {d['elevation']} ({d['elevation_amplitude_deg']:.2g}°) "
            f"| {d['azimuth']} ({d['azimuth_amplitude_deg']:.2g}°) |"
        )
    return "\n".join(lines) + "\n"


def map_section(out_dir: str | Path, quick: bool = False) -> dict[str, Any]:
    """Run phase of the study's map: :func:`paper_map` into ``out_dir`` unless a finished map is there, then its
    summary ``paper_map.json`` (``title``, ``paragraph``, ``figures`` and ``csv`` file names, ``answer``,
    ``diagonal``), which the report reads (:func:`ricsmc.report.inputs.read_map`)."""
    out = Path(out_dir)
    js = out / "paper_map.json"
    if not js.is_file():
        paper_map(out, quick=quick)
    return dict(json.loads(js.read_text(encoding="utf-8")))
