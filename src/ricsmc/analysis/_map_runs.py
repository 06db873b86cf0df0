"""The paper map's nonlinear runs: the shortened ``nominal`` scenario of a map point, the oscillation measured
and the run classified, one classified point with its predictions, the diagonal runs
(:mod:`ricsmc.analysis.paper_map`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..scenario import Scenario, load_scenario
from ..sim.simulator import simulate
from ._map_loops import (
    _IDX,
    _T_KEY,
    AXES,
    OTHER_T,
    PHI_STEP_DEG,
    PRESET,
    PSI_HOLD_DEG,
    S1_T,
    STEP_TIME,
    STOP_TOL,
    TRACK_DEG,
    axis_loop,
    margins,
    relay_prediction,
)
from .harmonic import TwinCycle, twin_cycles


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
