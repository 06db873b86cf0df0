"""Exact oracles for the run metrics, the statistical intervals and the identification cost (issue 16).

Each test names its oracle in its docstring. The oracles are written here from the definitions, not from the
code under test:

* **Metrics** (:mod:`ricsmc.metrics` module table, :mod:`ricsmc.blocks.metrics_kernel`): a plain numpy
  evaluation of each definition on constructed signals, against the compiled accumulator driven period by
  period and finalised by :class:`~ricsmc.metrics.MetricPlan` (run rows, evaluation windows, per-step rows),
  relative 1e-9. The signals are built so that the edges occur: a step at t = 0 and steps off the sample
  grid, a response that enters its band at the very last sample of the run, one outside its band at the last
  sample of its segment (never settles), one that leaves its band again after entering it, one that never
  leaves it, σ exactly on the band edge, inputs exactly on, beyond and 1e-9 MU off a limit, σ-band
  exclusion windows that overlap and one that ends in the middle of a step segment, evaluation windows that
  cut through exclusions and stop contacts. The HF RMS oracle is scipy's Butterworth design
  (``scipy.signal.butter``), not the hand-written sections. The same oracle checks the numpy path
  (:func:`~ricsmc.metrics.axis_metrics`) and a closed-loop run of the simulator logged at full rate.
* **Intervals** (:mod:`ricsmc.report.verdicts`, :mod:`ricsmc.ident._confidence`): the Wilson interval is
  scipy's ``binomtest(...).proportion_ci(method="wilson")`` at 95 %; the bootstrap intervals are a direct
  percentile bootstrap written here with the documented seed convention, plus a seed-free check of the
  level (the share of an independent bootstrap distribution the interval covers); the identification's
  half-width uses the normal quantile of scipy.stats.
* **Identification cost** (:mod:`ricsmc.ident._objective` docstring): J = sqrt(sum w NRMSE^2 / W) evaluated
  by hand on two experiments of unequal length and weight.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.signal
import scipy.stats

from ricsmc.blocks.metrics_kernel import metrics_stop, metrics_update
from ricsmc.laws._spec import D_SIGMA, ND
from ricsmc.metrics import METRIC_KEYS, WINDOW_KEYS, MetricPlan, axis_metrics
from ricsmc.report.verdicts import compare_paired, fraction_true, median_interval
from ricsmc.scenario import load_scenario

REL = 1e-9

# --------------------------------------------------------------------------------------------------------------
# the constructed run
# --------------------------------------------------------------------------------------------------------------
TS = 0.01  # s (100 Hz: the 5 Hz high-pass is defined)
N = 1200  # periods (12 s)
T = np.arange(N) * TS
STEPS = (((0.0, 3.0037, 7.5), (10.0, -30.0, -25.0)), ((1.2345, 2.5, 9.0), (20.0, 60.0, 30.0)))  # (times, deg)
BAND = (0.01, 0.02)  # sigma band per axis
LIMITS = ((0.0, 0.6), (-0.3, 0.3))  # MU
WINDOWS = [("mid", 4.0, 10.0), ("late", 9.2345, 12.0)]
SETTLE_REL, SETTLE_MIN_DEG, GRACE = 0.02, 0.5, 2.0  # the module table's settling band and sigma exclusion


def _scenario():
    ref = {ax: {"kind": "steps", "times": list(STEPS[i][0]), "values_deg": list(STEPS[i][1])}
           for i, ax in enumerate(("psi", "phi"))}  # fmt: skip
    return load_scenario("nominal", {"Ts": TS, "duration": N * TS, "reference": ref})


def _effect(t: np.ndarray, s: float) -> int:
    """The period at which an instant s takes effect: the first sample t_k >= s (the number of samples before s)."""
    return int(np.count_nonzero(t < s))


def _signals() -> dict[str, np.ndarray]:
    """Angles, references, inputs, sigma and stop contacts of a constructed 12 s run, edges placed on purpose."""
    rng = np.random.default_rng(16)
    q = np.zeros((N, 2))
    ref = np.zeros((N, 2))
    for i, (times, deg) in enumerate(STEPS):
        q[:, i] = 0.01 * np.sin(2 * np.pi * 0.3 * T + i)  # before the first step: a small wander
        ref[:, i] = 0.02 * np.cos(2 * np.pi * 0.2 * T + i)  # ... and a shaped reference that is not 0
        ks = [_effect(T, s) for s in times]
        for j, a in enumerate(ks):
            b = ks[j + 1] if j + 1 < len(ks) else N
            new = math.radians(deg[j])
            kk = np.arange(b - a)
            q0 = q[a - 1, i] if a > 0 else 0.0
            r0 = ref[a - 1, i] if a > 0 else 0.0
            q[a:b, i] = new + (q0 - new) * np.exp(-kk / 40.0) * np.cos(0.08 * kk) + 1e-4 * rng.standard_normal(b - a)
            ref[a:b, i] = new + (r0 - new) * np.exp(-kk / 25.0)
    d = math.radians
    # psi, step 1 (-40 deg, band 0.8 deg): back out of the band for 5 periods long after entering it
    new = d(-30.0)
    q[600:605, 0] = new + d(2.4)
    # psi, step 2 (+5 deg, band 0.5 deg): outside at the second-to-last sample, inside at the very last
    new = d(-25.0)
    q[1198, 0], q[1199, 0] = new + d(1.0), new + d(0.25)
    # phi, step 0: outside its band at the last sample of its segment (never settles)
    q[249, 1] = d(20.0) - d(1.0)
    # phi, step 2: the angle is within its band from the first period of the step on (settling 0)
    a = _effect(T, 9.0)
    q[a:, 1] = d(30.0) + d(0.3) * np.sin(np.arange(N - a) * 0.05)
    u = np.empty((N, 2))
    u[:, 0] = 0.3 + 0.25 * np.sin(2 * np.pi * 0.4 * T) + 0.02 * np.sin(2 * np.pi * 17 * T)  # 17 Hz: above 5 Hz
    u[:, 0] += 0.005 * rng.standard_normal(N)
    u[:, 1] = 0.2 * np.sin(2 * np.pi * 0.7 * T + 1.0) + 0.03 * np.sign(np.sin(2 * np.pi * 8 * T))
    for i, (lo, hi) in enumerate(LIMITS):
        u[100:110, i], u[110:115, i], u[300:305, i], u[305, i] = hi, hi + 0.15, lo, lo - 0.1
        u[115, i], u[116, i] = hi - 5e-10, hi - 1e-7  # within 1e-9 MU of the limit (counted), and not
        u[117, i], u[118, i] = lo + 5e-10, lo + 1e-7
    sig = np.array(BAND) * 1.3 * rng.standard_normal((N, 2))
    for k, sgn in ((200, 1.0), (520, -1.0), (521, 1.0), (1100, -1.0)):  # exactly on the band edge
        sig[k] = sgn * np.array(BAND)
    stops = np.zeros(N, dtype=bool)
    stops[500:520] = stops[995:1003] = stops[1199] = True
    return {"q": q, "ref": ref, "u": u, "sig": sig, "stops": stops}


def _run_compiled(s: dict[str, np.ndarray]) -> tuple[MetricPlan, tuple[np.ndarray, ...]]:
    """Feed the signals period by period into the compiled accumulator, as the simulator's loop does."""
    plan = MetricPlan(_scenario(), N, LIMITS, BAND, WINDOWS)
    M = plan.arrays()
    q, R, u, diag = np.zeros(2), np.zeros((3, 3)), np.zeros(3), np.zeros((2, ND))
    for k in range(N):
        q[:] = s["q"][k]
        R[0, 0], R[1, 0] = s["ref"][k]
        u[:2] = s["u"][k]
        diag[:, D_SIGMA] = s["sig"][k]
        metrics_update(M, k, k * TS, q, R, u, diag)
        metrics_stop(M, k, int(s["stops"][k]))
    return plan, M


# --------------------------------------------------------------------------------------------------------------
# the numpy oracle, from the module table of ricsmc.metrics
# --------------------------------------------------------------------------------------------------------------
def _hf(u: np.ndarray, ts: float) -> np.ndarray:
    """u - u[0] through scipy's 4th-order Butterworth high-pass at 5 Hz (bilinear, zero initial state)."""
    sos = scipy.signal.butter(4, 5.0, btype="highpass", fs=1.0 / ts, output="sos")
    return scipy.signal.sosfilt(sos, u - u[0])


def _step_oracle(t, ts, q, ref, e, times, deg) -> list[dict[str, float]]:
    """Per step: size, overshoot [%], settling time [s] and the steady-state error of its segment [rad].

    A step's segment runs from the period it takes effect to the period the next one does (or the end).
    Size = new level - previous level (the previous step's level; for the first step the reference just before
    it, or the angle when it takes effect at t = 0). Settling: the time from the period the step takes effect
    to the first sample from which the angle stays within max(2 % |size|, 0.5 deg) of the new level up to the
    end of its segment; inf when the last sample of the segment is outside.
    """
    n = t.size
    ks = [_effect(t, s) for s in times]
    out = []
    for j, a in enumerate(ks):
        b = ks[j + 1] if j + 1 < len(ks) else n
        new = math.radians(deg[j])
        prev = math.radians(deg[j - 1]) if j > 0 else (ref[a - 1] if a > 0 else q[a])
        size = new - prev
        seg = q[a:b]
        over = settle = math.nan  # a step of (near) zero size has no step figures
        if abs(size) >= 1e-9:
            over = max(0.0, float(np.max((seg - new) * np.sign(size)))) / abs(size) * 100.0
            inside = np.abs(seg - new) <= max(SETTLE_REL * abs(size), math.radians(SETTLE_MIN_DEG))
            stays = np.logical_and.accumulate(inside[::-1])[::-1]  # inside from this sample to the segment's end
            settle = math.inf if not inside[-1] else int(np.argmax(stays)) * ts
        m = max(1, math.floor(0.1 * (b - a) + 0.5))  # last 10 % of the segment (no ties in these segments)
        out.append({"t_step": a * ts, "level": new, "size": size, "overshoot": over, "settling_time": settle,
                    "ss_error": float(np.mean(np.abs(e[b - m : b])))})  # fmt: skip
    return out


def _ss_error(t, e, times) -> float:
    """Worst over the segments (between steps, and from t = 0 to the first) of the mean |e| over its last 10 %."""
    edges = sorted({0, t.size, *(_effect(t, s) for s in times)})
    vals = []
    for a, b in zip(edges[:-1], edges[1:], strict=False):
        if b > a:
            m = max(1, math.floor(0.1 * (b - a) + 0.5))
            vals.append(float(np.mean(np.abs(e[b - m : b]))))
    return max(vals)


def _excluded(t, times) -> np.ndarray:
    """Periods within 2 s after a reference step: s <= t_k < s + 2 for some step instant s."""
    out = np.zeros(t.size, dtype=bool)
    for s in times:
        out |= (t >= s) & (t < s + GRACE)
    return out


def _sums(ts, e, u, h, sig, stops, lo, hi, band, keep, excl) -> dict[str, float]:
    """The integral, input and sliding metrics over the periods ``keep`` (a boolean mask of one interval)."""
    e, u, h, sig, stops, excl = e[keep], u[keep], h[keep], sig[keep], stops[keep], excl[keep]
    n = e.size
    return {
        "iae": ts * float(np.sum(np.abs(e))),
        "ise": ts * float(np.sum(e**2)),
        "rms_error": math.sqrt(float(np.mean(e**2))),
        "max_abs_error": float(np.max(np.abs(e))),
        "control_tv": float(np.sum(np.abs(np.diff(u)))) / ((n - 1) * ts),  # n - 1 intervals of ts each
        "control_energy": ts * float(np.sum(u**2)),
        "sat_fraction": float(np.mean((u <= lo + 1e-9) | (u >= hi - 1e-9))),
        "hf_rms": math.sqrt(float(np.mean(h**2))),
        "stop_time": ts * float(np.count_nonzero(stops)),
        "sliding_fraction": float(np.mean(np.abs(sig[~excl]) <= band)),
    }


def _oracle(t, ts, s, windows) -> tuple[list[dict[str, float]], list[dict[str, float]], list[list[dict]]]:
    """Run rows (per axis), window rows (per window and axis) and per-step rows (per axis) of the signals."""
    runs, wins, steps = [], [], []
    for i in range(2):
        q, ref, u, sig = s["q"][:, i], s["ref"][:, i], s["u"][:, i], s["sig"][:, i]
        e = q - ref
        times, deg = s["steps"][i]
        h = _hf(u, ts)
        excl = _excluded(t, times)
        lo, hi = s["limits"][i]
        m = _sums(ts, e, u, h, sig, s["stops"], lo, hi, s["band"][i], np.ones(t.size, dtype=bool), excl)
        m["itae"] = ts * float(np.sum(t * np.abs(e)))
        st = _step_oracle(t, ts, q, ref, e, times, deg)
        sized = [r for r in st if abs(r["size"]) >= 1e-9]
        m["overshoot"] = max(r["overshoot"] for r in sized)
        m["settling_time"] = float(np.mean([r["settling_time"] for r in sized]))
        m["ss_error"] = _ss_error(t, e, times)
        runs.append(m)
        steps.append(st)
        wins.append([_sums(ts, e, u, h, sig, s["stops"], lo, hi, s["band"][i], (t >= a) & (t < b), excl)
                     for _, a, b in windows])  # fmt: skip
    return runs, [w for j in range(len(windows)) for w in (wins[0][j], wins[1][j])], steps


def _same(got: float, want: float, what: object) -> None:
    if math.isnan(want):
        assert math.isnan(got), (what, got, want)
    elif math.isfinite(want):
        assert math.isclose(got, want, rel_tol=REL, abs_tol=1e-300), (what, got, want)
    else:
        assert got == want, (what, got, want)


@pytest.fixture(scope="module")
def constructed():
    s = _signals()
    s.update(steps=STEPS, limits=LIMITS, band=BAND)
    plan, M = _run_compiled(s)
    return s, plan, M, _oracle(T, TS, s, WINDOWS)


def test_constructed_signals_hit_the_edges(constructed):
    """Oracle: the construction itself (a guard for the tests below). The step responses include a settling at
    the very last sample of the run, one step that never settles within its segment, one that re-leaves its
    band, one with settling 0; the sigma exclusions overlap on phi and end in the middle of a segment; inputs
    saturate on both sides; the windows hold stops and exclusions. Without these the exact comparisons would
    not test the edges."""
    s, _, _, (runs, wins, steps) = constructed
    psi, phi = steps
    assert psi[2]["settling_time"] == pytest.approx((N - 1 - _effect(T, 7.5)) * TS)  # enters at the last sample
    assert psi[1]["settling_time"] == pytest.approx((605 - _effect(T, 3.0037)) * TS)  # the last exit counts
    assert phi[0]["settling_time"] == math.inf and phi[2]["settling_time"] == 0.0
    assert 0.0 < psi[0]["overshoot"] and 0.0 < phi[1]["overshoot"]
    excl = _excluded(T, STEPS[1][0])
    assert excl[_effect(T, 1.2345) : _effect(T, 4.5)].all() and not excl[_effect(T, 4.5)]  # merged [1.23, 4.5)
    assert not _excluded(T, STEPS[0][0])[_effect(T, 9.5)] and _effect(T, 9.5) < N  # ends mid-segment
    for r in runs:
        assert 0.01 < r["sat_fraction"] < 0.2 and 0.3 < r["sliding_fraction"] < 0.9 and r["stop_time"] > 0.0
    assert all(w["stop_time"] > 0.0 and 0.0 < w["sliding_fraction"] < 1.0 for w in wins)


def test_compiled_run_metrics_equal_the_numpy_definitions(constructed):
    """Oracle: the module table of ricsmc.metrics evaluated with numpy on the constructed signals: every run metric
    of both axes (iae, ise, itae, rms, max |e|, overshoot, settling time (mean over steps, inf when one step
    never settles), ss_error, total variation over the n - 1 intervals divided by their (n - 1) Ts, energy,
    saturation fraction within 1e-9 MU, HF RMS through scipy's Butterworth, stop time, sliding fraction with
    2 s after each step left out), relative 1e-9."""
    s, plan, M, (runs, _, _) = constructed
    rows = plan.finalize(M, "constructed", "none", "ok")
    assert [r["axis"] for r in rows] == ["psi", "phi"]
    for row, want in zip(rows, runs, strict=True):
        assert set(want) == set(METRIC_KEYS)
        for key in METRIC_KEYS:
            _same(row[key], want[key], (row["axis"], key))
    assert math.isfinite(runs[0]["settling_time"]) and runs[1]["settling_time"] == math.inf


def test_compiled_window_metrics_equal_the_numpy_definitions(constructed):
    """Oracle: the same definitions restricted to the periods t_start <= t_k < t_end of each evaluation window
    (the total variation over the window's own n_w - 1 intervals; the HF part is that of the whole run's
    filtered input; the sliding fraction over the window's periods outside the 2 s exclusions), relative
    1e-9."""
    s, plan, M, (_, wins, _) = constructed
    rows = plan.finalize_windows(M, "constructed", "none")
    assert [(r["window"], r["axis"]) for r in rows] == [(w, ax) for w, _, _ in WINDOWS for ax in ("psi", "phi")]
    for row, want in zip(rows, wins, strict=True):
        for key in WINDOW_KEYS:
            _same(row[key], want[key], (row["window"], row["axis"], key))


def test_compiled_step_metrics_equal_the_numpy_definitions(constructed):
    """Oracle: the per-step definitions (size, overshoot, settling time from the period the step takes effect,
    the steady-state error of its segment), including settling at the very last sample of the run, a step that
    is outside its band at the last sample of its segment (inf), and a response re-leaving its band, relative
    1e-9."""
    s, plan, M, (_, _, steps) = constructed
    rows = plan.finalize_steps(M, "constructed", "none")
    for i, ax in enumerate(("psi", "phi")):
        got = [r for r in rows if r["axis"] == ax]
        assert len(got) == len(steps[i])
        for r, want in zip(got, steps[i], strict=True):
            for key in ("t_step", "level", "size", "overshoot", "settling_time", "ss_error"):
                _same(r[key], want[key], (ax, r["step"], key))


def test_numpy_path_axis_metrics_equals_the_same_definitions(constructed):
    """Oracle: the same numpy definitions against :func:`ricsmc.metrics.axis_metrics` (the path for results
    without compiled metrics), given the raw step times and levels; relative 1e-9 (its settling times are
    differences of sample times, equal to index differences times Ts to rounding)."""
    s, _, _, (runs, _, _) = constructed
    for i in range(2):
        times, deg = STEPS[i]
        m = axis_metrics(T, s["q"][:, i] - s["ref"][:, i], s["u"][:, i], *LIMITS[i], ref=s["ref"][:, i],
                         step_times=times, step_levels=[math.radians(v) for v in deg])  # fmt: skip
        for key in METRIC_KEYS[:12]:
            _same(m[key], runs[i][key], (i, key))


def test_metrics_of_a_simulated_run_equal_the_definitions_on_its_full_rate_log():
    """Oracle: the numpy definitions on the full-rate log of a closed-loop run (the paper's dob-smc on the nominal
    twin, 7 s at 1 ms, steps off the sample grid that drive both inputs into saturation and the elevation onto a
    stop, a ballast move that opens an evaluation window): the error of the true angle to the (shaped)
    reference, the applied inputs, the law's sigma against its band. Checks that the loop feeds the accumulator
    what the definitions name; relative 1e-9."""
    from ricsmc.sim.simulator import make_controller, simulate

    steps = (((0.0, 1.00037, 3.5), (0.0, 15.0, -5.0)), ((0.0, 0.7503, 4.1), (0.0, 40.0, 10.0)))
    ref = {ax: {"kind": "steps", "times": list(steps[i][0]), "values_deg": list(steps[i][1]), "smoothing": 1.0}
           for i, ax in enumerate(("psi", "phi"))}  # fmt: skip
    sc = load_scenario("nominal", {"duration": 7.0, "reference": ref,
                                   "ballast": {"initial": 0.0, "move_time": 2.2, "target": -0.5}})  # fmt: skip
    res = simulate(sc, "dob-smc")
    assert res.log_every == 1 and res.t.size == sc.n_periods  # every period logged
    band = make_controller(sc, "dob-smc").design.info["sigma_band"]
    lim = sc.profile.input_limits(res.true_plant)[:2]
    s = {"q": res.angles, "ref": np.stack([res.psi_ref, res.phi_ref], axis=1), "u": res.u[:, :2],
         "sig": res.sigma, "stops": res.stops.astype(bool), "steps": steps, "limits": lim, "band": band}  # fmt: skip
    windows = [(w["window"], w["t_start"], w["t_end"]) for w in res.window_metrics[::2]]
    assert windows == [("after_ballast", 2.2, 7.0)]
    runs, wins, step_rows = _oracle(res.t, sc.Ts, s, windows)
    assert all(0.0 < r["sliding_fraction"] < 1.0 and r["sat_fraction"] > 0.0 and r["stop_time"] > 0 for r in runs)
    for row, want in zip(res.metrics, runs, strict=True):
        for key in METRIC_KEYS:
            _same(row[key], want[key], (row["axis"], key))
    for row, want in zip(res.window_metrics, wins, strict=True):
        for key in WINDOW_KEYS:
            _same(row[key], want[key], (row["window"], row["axis"], key))
    got = [[r for r in res.step_metrics if r["axis"] == ax] for ax in ("psi", "phi")]
    for i in range(2):
        # the first step (0 deg at t = 0 from rest at 0: size 0) has no overshoot and settling time (NaN)
        assert step_rows[i][0]["size"] == 0.0 and math.isnan(got[i][0]["overshoot"])
        for r, want in zip(got[i], step_rows[i], strict=True):
            for key in ("t_step", "size", "overshoot", "settling_time", "ss_error"):
                _same(r[key], want[key], (i, r["step"], key))


# --------------------------------------------------------------------------------------------------------------
# intervals
# --------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [1, 7, 40, 128])
def test_wilson_interval_is_scipys_at_95_percent(n):
    """Oracle: scipy.stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson") for every k in
    0..n, relative 1e-9 (absolute 1e-12 at the ends 0 and 1). A 90 % interval labelled 95 % fails."""
    for k in range(n + 1):
        flags = np.zeros(n, dtype=bool)
        flags[:k] = True
        p, lo, hi = fraction_true(flags)
        ci = scipy.stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        assert p == k / n
        assert lo == pytest.approx(ci.low, rel=REL, abs=1e-12) and hi == pytest.approx(ci.high, rel=REL, abs=1e-12)


def _percentile_bootstrap(d: np.ndarray, level: float, n_boot: int, seed: int, method: str = "linear"):
    """The documented percentile bootstrap of the median: n_boot resamples of size n drawn with replacement by
    numpy's default_rng(seed).integers (the verdicts' seed convention), the (1 - level)/2 and (1 + level)/2
    quantiles of their medians."""
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, d.size, size=(n_boot, d.size))
    meds = np.median(d[idx], axis=1)
    return tuple(float(v) for v in np.quantile(meds, [(1.0 - level) / 2.0, (1.0 + level) / 2.0], method=method))


def test_bootstrap_intervals_are_the_direct_percentile_bootstrap_at_their_level():
    """Oracle: a direct percentile bootstrap of the median written here (same seed convention) at the stated
    level: compare_paired (defaults: 95 %, 4000 resamples, seed 0, and at 90 % and 99 %), median_interval, and
    the non-finite 'worst' path (inverted-CDF quantiles of the differences with a failed run as +inf), relative
    1e-9. The Comparison reports the level it was computed at."""
    rng = np.random.default_rng(5)
    b = 1.0 + 0.2 * rng.standard_normal(60)
    a = b - 0.05 + 0.1 * rng.standard_normal(60)
    c = compare_paired(a, b)
    assert c.level == 0.95
    lo, hi = _percentile_bootstrap(a - b, 0.95, 4000, 0)
    assert (c.lo, c.hi) == (pytest.approx(lo, rel=REL), pytest.approx(hi, rel=REL))
    assert c.diff == pytest.approx(float(np.median(a - b)), rel=REL)
    for level in (0.90, 0.99):
        c = compare_paired(a, b, level=level, n_boot=1500, seed=3)
        lo, hi = _percentile_bootstrap(a - b, level, 1500, 3)
        assert c.level == level and (c.lo, c.hi) == (pytest.approx(lo, rel=REL), pytest.approx(hi, rel=REL))
    med, lo, hi = median_interval(b)
    assert med == float(np.median(b))
    assert (lo, hi) == pytest.approx(_percentile_bootstrap(b, 0.95, 4000, 0), rel=REL)
    a2 = a.copy()
    a2[[4, 9]] = math.inf  # two failed runs of A count as worse than any value
    c = compare_paired(a2, b, nonfinite="worst")
    d = np.where(np.isfinite(a2), a2, 1e300) - b
    lo, hi = _percentile_bootstrap(d, 0.95, 4000, 0, method="inverted_cdf")
    assert c.level == 0.95 and (c.lo, c.hi) == (pytest.approx(lo, rel=REL), pytest.approx(hi, rel=REL))


def test_bootstrap_interval_covers_its_level_of_an_independent_bootstrap_distribution():
    """Oracle: the definition of a percentile interval at level L, free of the seed convention: it holds the
    central L of the bootstrap distribution of the median. 200 000 resamples drawn here with another generator
    give that distribution; the share of it inside compare_paired's default interval and median_interval's is
    0.95 within 0.01 (a 90 % interval labelled 95 % covers 0.90)."""
    rng = np.random.default_rng(11)
    b = 1.0 + 0.2 * rng.standard_normal(200)
    a = b - 0.05 + 0.1 * rng.standard_normal(200)
    gen = np.random.Generator(np.random.PCG64DXSM(99))
    for x, (lo, hi) in ((a - b, (lambda c: (c.lo, c.hi))(compare_paired(a, b))), (b, median_interval(b)[1:])):
        meds = np.concatenate([np.median(x[gen.integers(0, x.size, size=(20_000, x.size))], axis=1)
                               for _ in range(10)])  # fmt: skip
        share = float(np.mean((meds >= lo) & (meds <= hi)))
        assert abs(share - 0.95) < 0.01, share


def test_identification_half_width_is_the_normal_95_percent_quantile():
    """Oracle: the documented classical covariance on a linear problem solved here: for residuals r with
    non-positive lag-1 correlation (kappa = 1) and a full-rank Jacobian G on a linear parameter scale, the 95 %
    half-width is scipy.stats.norm.ppf(0.975) sqrt(s^2 [(G'G)^-1]_ii) |dtheta/dz|, s^2 = r'r / (m - n),
    relative 1e-9."""
    from ricsmc.ident._confidence import confidence
    from ricsmc.ident._space import ParameterSpace

    rng = np.random.default_rng(2)
    m, n = 50, 3
    G = rng.standard_normal((m, n))
    r = np.array([(-1.0) ** k * (1.0 + 0.1 * rng.random()) for k in range(m)])  # alternating: rho < 0 -> 0
    space = ParameterSpace(("a", "b", "c"), np.array([-1.0, 0.0, 2.0]), np.array([1.0, 5.0, 3.0]),
                           np.zeros(3, dtype=bool), np.full(3, -10.0), np.full(3, 10.0), np.zeros(3))  # fmt: skip
    z = np.array([0.3, 0.5, 0.9])
    conf = confidence(space, z, r, G)
    assert conf.kappa == 1.0
    s2 = float(r @ r) / (m - n)
    sd_z = np.sqrt(s2 * np.diag(np.linalg.inv(G.T @ G)))
    want = scipy.stats.norm.ppf(0.975) * sd_z * (space.box_hi - space.box_lo)
    np.testing.assert_allclose(conf.half95, want, rtol=REL)


# --------------------------------------------------------------------------------------------------------------
# the identification cost
# --------------------------------------------------------------------------------------------------------------
def _experiment(name: str, n: int, dt: float, u_level: tuple[float, float], rec) -> object:
    """An open-loop experiment log from rest at 0 deg: inputs held at ``u_level`` with a slow sine on top."""
    from ricsmc.ident._data import Experiment
    from ricsmc.plants import get_profile

    prof = get_profile("ce150")
    t = np.arange(n) * dt
    u = np.zeros((n, 3))
    u[:, 0] = u_level[0] + 0.05 * np.sin(2 * np.pi * 0.3 * t)
    u[:, 1] = u_level[1] + 0.04 * np.sin(2 * np.pi * 0.2 * t)
    x0 = prof.rest(rec, 0.0, 0.0, 0.0)
    y = np.zeros((n, 2))  # replaced by the caller
    return Experiment(name, f"{name}.csv", "ce150", t, u, y, np.full((n, 2), np.nan), x0, dt)


def test_identification_cost_weights_each_experiment_by_its_weight_not_its_length():
    """Oracle: the cost of the ricsmc.ident._objective docstring evaluated by hand. Two experiments of 60 and 600
    fit steps with weights (1, 0.5) and (0.2, 3): NRMSE_ec = sqrt(mean_k (yhat_k - y_k)^2) / max(std_k y_k,
    2 deg) per experiment and channel, J = sqrt(sum_ec w_ec NRMSE_ec^2 / W), W the sum of the weights; yhat the
    model's simulation at the candidate (the function under test's own model, so only the weighting and the
    normalisation are checked) and y = yhat + a known deviation. The cost, and the per-experiment sums of
    squared residuals (w_ec NRMSE_ec^2 / W each: a ten times longer experiment does not weigh ten times more),
    relative 1e-9."""
    from ricsmc.ident._objective import Objective, Term, cost, prepare_block, residuals, simulate_block
    from ricsmc.ident._space import build_space
    from ricsmc.plants.ce150 import CE150Params

    rec0 = CE150Params()
    space = build_space(CE150Params, ("a1", "T1"), rec0)
    z = np.array([0.4, 0.6])
    rec = dataclasses.replace(rec0, **dict(zip(space.names, space.to_theta(z), strict=True)))
    dt = 0.02
    specs = (("short", 60, (0.35, 0.05), (1.0, 0.5), (0.004, 0.02)),
             ("long", 600, (0.3, -0.05), (0.2, 3.0), (0.01, 0.003)))  # fmt: skip
    blocks, terms, want_terms = {}, [], []
    for name, n, ulev, w, dev in specs:
        exp = _experiment(name, n, dt, ulev, rec)
        yhat = simulate_block(prepare_block(exp, fit_dt=dt), rec)  # the model at the candidate (y unused)
        k = np.arange(n)
        delta = np.stack([dev[0] * np.sin(0.37 * k + 0.3), dev[1] * np.cos(0.11 * k)], axis=1)
        y = yhat + delta
        blk = prepare_block(dataclasses.replace(exp, y=y), fit_dt=dt)
        assert blk.Y.shape == (n, 2) and np.array_equal(blk.Y, y)
        blocks[name] = blk
        terms.append(Term(name, w))
        scale = np.maximum(y.std(axis=0), math.radians(2.0))
        nrmse = np.sqrt(np.mean(delta**2, axis=0)) / scale
        want_terms.append(np.asarray(w) * nrmse**2)
    W = sum(sum(w) for *_, w, _ in specs)
    obj = Objective("ce150", rec0, space, tuple(terms))
    assert obj.total_weight == pytest.approx(W, rel=1e-15)
    want = math.sqrt(float(sum(t.sum() for t in want_terms)) / W)
    assert cost(blocks, obj, z) == pytest.approx(want, rel=REL)
    r = residuals(blocks, obj, z)
    n0 = 2 * blocks["short"].Y.shape[0]
    for part, wt in ((r[:n0], want_terms[0]), (r[n0:], want_terms[1])):
        assert float(part @ part) == pytest.approx(float(wt.sum()) / W, rel=REL)
    # the per-channel NRMSE differ per experiment, so a wrong weighting would show
    assert not np.allclose(want_terms[0] / np.asarray(specs[0][3]), want_terms[1] / np.asarray(specs[1][3]))


# ------------------------------------------------------------------------------- survivors of the mutation score
@pytest.mark.parametrize("fs", [10.0, 10.5, 12.0, 14.9, 100.0])
def test_hf_filter_exists_exactly_above_twice_the_cutoff_and_is_scipys(fs):
    """Oracle: scipy.signal.butter (4th order, 5 Hz high-pass, bilinear) and the Nyquist rule of ``hf_sos``: a
    filter whenever the cut-off is below fs/2 (fs > 10 Hz), None at fs = 10 Hz. Just above 10 Hz the filter
    must exist (a mutant moving the limit to 15 Hz survived the suite, issue 16)."""
    from ricsmc.metrics import hf_sos

    sos = hf_sos(1.0 / fs)
    if fs <= 10.0:
        assert sos is None
        return
    assert sos is not None
    x = np.random.default_rng(3).standard_normal(400)
    want = scipy.signal.sosfilt(scipy.signal.butter(4, 5.0, btype="highpass", fs=fs, output="sos"), x)
    assert np.allclose(scipy.signal.sosfilt(sos, x), want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


def test_steady_state_window_is_the_last_tenth_of_a_short_segment():
    """Oracle: the module table, ss_error = mean |e| over the last 10 % of each step segment (at least one
    sample). Two segments of 10 samples: the window is the last sample alone, so the error of the sample before
    it does not count (a mutant with a 2-sample floor survived the suite, issue 16)."""
    t = np.arange(20) * 0.01
    e = np.zeros(20)
    e[9], e[8], e[18] = 0.02, 0.5, 0.3
    u = np.full(20, 0.1)
    m = axis_metrics(t, e, u, -1.0, 1.0, ref=np.zeros(20), step_times=[0.0, 0.1], step_levels=[0.0, 0.0])
    assert m["ss_error"] == pytest.approx(0.02, rel=1e-12)
