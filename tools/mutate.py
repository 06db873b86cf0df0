"""Mutation testing by hand-picked mutants: does the test suite catch a flipped sign or a dropped term?

Each mutation is one exact text replacement in one source file of ``src/ricsmc`` (the original text must
occur exactly once, so a mutation that no longer applies fails loudly instead of silently testing nothing).
For every mutation the tool

1. copies ``src/``, ``tests/``, ``tools/``, ``docs/`` and ``pyproject.toml`` of a snapshot of the checkout
   (taken once, at the start) to a temporary folder and applies the mutation to the copy; the checkout
   itself is never modified, and edits made to it during a run do not leak into later mutants;
2. checks that a Python started with ``PYTHONPATH=<copy>/src`` imports ``ricsmc`` from the copy;
3. runs pytest on the copy's tests in a subprocess (``-x``: it stops at the first failure), with
   ``PYTHONPATH`` at the copy's ``src`` and ``RICSMC_CACHE_DIR`` in the temporary folder, the oracle test
   files first (cheap, and written against these faults), then the rest of the suite;
4. reports the mutant *caught* (a test failed: the first one is named), *survived* (the suite passed) or
   *error* (pytest could not run, e.g. the mutant does not import).

An unmutated baseline copy runs first and must pass: otherwise every mutant would look caught.

Usage::

    .venv/bin/python tools/mutate.py                     # all mutations, whole suite
    .venv/bin/python tools/mutate.py --list              # the mutations
    .venv/bin/python tools/mutate.py --only gyro-sign wind-sign --tests tests/test_oracles_plant.py
    .venv/bin/python tools/mutate.py --markdown out.md   # also write the results table

Results of a full run are recorded in docs/testing.md.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COPIED = ("src", "tests", "tools", "docs", "pyproject.toml")
FIRST = ("tests/test_oracles_laws.py", "tests/test_oracles_plant.py")  # run first (fast, targeted)
LAST = ("tests/test_jit_cache.py",)  # run last (compiles three kernels in subprocesses)


@dataclass(frozen=True)
class Mutation:
    """Replace ``old`` (exactly one occurrence) by ``new`` in ``src/ricsmc/<path>``."""

    name: str
    path: str
    old: str
    new: str
    what: str


MUTATIONS = (
    # --- the faults that survived the suite before the oracle tests (docs/testing.md) ----------------
    Mutation("stop-bounce-sign", "plants/_stops.py", "if x[i + 1] < 0.0:\n            x[i + 1] = -e * x[i + 1]",
             "if x[i + 1] < 0.0:\n            x[i + 1] = e * x[i + 1]", "lower stops (both rigs): velocity kept into the stop"),
    Mutation("stop-upper-dropped", "plants/_stops.py", "    if x[i] > hi:", "    if x[i] > 1e9 * hi:",
             "upper stops never reached (both rigs)"),
    Mutation("gyro-sign", "plants/ce150.py", "- tau_m - tau_G + tau_b", "- tau_m + tau_G + tau_b",
             "gyroscopic term of (39) with the wrong sign"),
    Mutation("aw-inverted", "laws/ric_ismc.py", "((side > 0.5 and e < 0.0) or (side < -0.5 and e > 0.0))",
             "((side > 0.5 and e > 0.0) or (side < -0.5 and e < 0.0))", "anti-windup freezes on the wrong side"),
    Mutation("aw-disabled", "laws/ric_ismc.py", "frozen = P[i, AW] > 0.5 and (", "frozen = False and (",
             "anti-windup never freezes the integral"),
    Mutation("reaction-zero-dropped", "plants/ce150.py", "tau_r = p.K * (ratio * u1 + (1.0 - ratio) * x[ZR])",
             "tau_r = p.K * x[ZR]", "zero Tz of (49) dropped in the kernel: K/(Tp s + 1)"),
    Mutation("dob-derivative-sign-estimate", "laws/dob_smc.py",
             "d_hat = a_n * (wq * wq * (y - S[i, F1]) - 2.0 * wq * S[i, F2])",
             "d_hat = a_n * (wq * wq * (y - S[i, F1]) + 2.0 * wq * S[i, F2])", "DOB: sign of -2 wq s G q in d_hat"),
    Mutation("dob-derivative-sign-filter", "laws/dob_smc.py",
             "S[i, F2] += ts * (wq * wq * (y - S[i, F1]) - 2.0 * wq * S[i, F2])",
             "S[i, F2] += ts * (wq * wq * (y - S[i, F1]) + 2.0 * wq * S[i, F2])", "DOB: sign of the damping of the G q filter"),
    Mutation("k-dropped-30", "laws/ric_ismc.py", "tau_dhat = -P[i, ETA1] / (1.0 - k) * sigma",
             "tau_dhat = -P[i, ETA1] * sigma", "1/(1-k) dropped from the RIC term (30)"),
    Mutation("k-dropped-31", "laws/ric_ismc.py", "tau_v = -P[i, ETA2] / (1.0 - k) * switching",
             "tau_v = -P[i, ETA2] * switching", "1/(1-k) dropped from the switching term (31)"),
    Mutation("wind-sign", "disturbances.py", "drag = np.where(t >= self.t_on, v * np.abs(v), 0.0)",
             "drag = np.where(t >= self.t_on, -v * np.abs(v), 0.0)", "wind torque with the wrong sign"),
    Mutation("vf-damping-halved", "synthesis/estimator.py", "- 2.0 * zf * wf * x2", "- zf * wf * x2",
             "velocity filter damping halved"),
    Mutation("ff-dropped", "laws/ric_ismc.py", "tau_eq = a_n * (ddq_ref - 2.0 * lam * de - lam * lam * e)",
             "tau_eq = a_n * (-2.0 * lam * de - lam * lam * e)", "feed-forward a_n q_ref'' dropped from (9)"),
    # --- further mutants ----------------------------------------------------------------------------------
    Mutation("centrifugal-dropped", "plants/ce150.py", "tau_cf = p.m_l * dphi * dphi * s * c  # (40)",
             "tau_cf = 0.0  # (40)", "centrifugal term (40) dropped"),
    Mutation("gravity-sign", "plants/ce150.py", "tau_m = p.tau_g * s  # (42)", "tau_m = -p.tau_g * s  # (42)",
             "gravity torque (42) with the wrong sign"),
    Mutation("coulomb-dropped-psi", "plants/ce150.py",
             "tau_f1 = p.C_psi * math.tanh(dpsi * p.inv_v_coulomb) + p.B_psi * dpsi", "tau_f1 = p.B_psi * dpsi",
             "elevation Coulomb friction (41) dropped"),
    Mutation("coulomb-dropped-phi", "plants/ce150.py",
             "tau_f2 = p.C_phi * math.tanh(dphi * p.inv_v_coulomb) + p.B_phi * dphi", "tau_f2 = p.B_phi * dphi",
             "azimuth Coulomb friction (45) dropped"),
    Mutation("inertia-rate-dropped", "plants/ce150.py", "- tau_r - da_phi * dpsi * dphi + dtq[1]",
             "- tau_r + dtq[1]", "azimuth inertia-rate term a_phi'(psi) psi' phi' dropped"),
    Mutation("ballast-sign", "plants/ce150.py", "tau_b = p.K_b * x[XB] * s", "tau_b = -p.K_b * x[XB] * s",
             "ballast torque with the opposite sign to its documented model"),
    Mutation("reaction-zero-dropped-log", "plants/ce150.py", "kp.K * (ratio * u1 + (1.0 - ratio) * X[:, ZR])",
             "kp.K * X[:, ZR]", "zero Tz dropped in the logged tau_r column (torques())"),
    Mutation("actuator-side-swapped", "actuator.py",
             "fb[i, FB_SIDE] = 1.0 if w > hi else (-1.0 if w < lo else 0.0)",
             "fb[i, FB_SIDE] = -1.0 if w > hi else (1.0 if w < lo else 0.0)",
             "actuator reports the opposite saturated side"),
    Mutation("sigma-integral-dropped", "synthesis/surface.py", "return de + 2.0 * lam * e + lam * lam * ie",
             "return de + 2.0 * lam * e", "integral term Lambda^2 int e dropped from sigma (5)"),
    # --- the literature baselines (tests/test_baselines.py, tests/test_compare.py) ---------------------------
    Mutation("pid-damping-ignored", "laws/pid.py", "return a * c1 - k, a * c0, a * c2 - b",
             "return a * c1 - k, a * c0, a * c2", "PID pole placement ignores the axis damping b"),
    Mutation("pid-derivative-sign", "laws/pid.py", "- (kp * e + ki * S[i, IE] + kd * de)",
             "- (kp * e + ki * S[i, IE] - kd * de)", "PID derivative term with the wrong sign"),
    Mutation("pid-back-calculation-sign", "laws/pid.py", "S[i, IE] += ts * (e + P[i, INV_TT] * excess / ki)",
             "S[i, IE] += ts * (e - P[i, INV_TT] * excess / ki)", "PID back-calculation winds the integral up"),
    Mutation("stiffness-sign", "laws/_baseline.py", "float(-a * A[r, j])", "float(a * A[r, j])",
             "linearised axis stiffness k with the wrong sign"),
    Mutation("gravity-ff-dropped", "laws/_baseline.py", "return P[0, po + F_ON] * P[0, po + F_TAU_G] * math.sin(",
             "return 0.0 * P[0, po + F_TAU_G] * math.sin(", "nominal gravity torque dropped from the feed-forward"),
    Mutation("reaction-ff-sign", "laws/_baseline.py", "return P[1, po + F_ON] * P[1, po + F_REAC_K] * (",
             "return -P[1, po + F_ON] * P[1, po + F_REAC_K] * (", "reaction torque feed-forward with the wrong sign"),
    Mutation("dob-torque-dropped", "laws/dob.py", "_chain(P, S, i, XU, fb[i, FB_TAU] - S[i, TM_PREV])",
             "_chain(P, S, i, XU, -S[i, TM_PREV])", "DOB: the applied torque left out of Q(a_n s^2 q - tau)"),
    Mutation("dob-s2q-sign", "laws/dob.py", "d_hat = a_n * s2q - S[i, XU]", "d_hat = -a_n * s2q - S[i, XU]",
             "DOB: a_n s^2 Q q with the wrong sign"),
    Mutation("dob-q3-coefficient", "laws/dob.py", "[-(wq**3), -3.0 * wq * wq, -3.0 * wq]",
             "[-(wq**3), -2.0 * wq * wq, -3.0 * wq]", "DOB: Q of order 3 not binomial"),
    Mutation("fuzzy-singleton-asymmetric", "laws/fuzzy.py", "SINGLETONS = (-1.0, -0.8, -0.5, 0.0, 0.5, 0.8, 1.0)",
             "SINGLETONS = (-1.0, -0.8, -0.5, 0.0, 0.4, 0.8, 1.0)", "fuzzy output singleton PS off its odd value"),
    Mutation("fuzzy-corners-swapped", "laws/fuzzy.py", "f01 = P[i, c + 1]\n    f10 = P[i, c + N_MF]",
             "f01 = P[i, c + N_MF]\n    f10 = P[i, c + 1]", "fuzzy interpolation reads the cell's corners transposed"),
    Mutation("fuzzy-integral-sign", "laws/fuzzy.py", "- P[i, U] * f - ki * S[i, IE]", "- P[i, U] * f + ki * S[i, IE]",
             "fuzzy law's integral with the wrong sign"),
    Mutation("fuzzy-back-calculation-dropped", "laws/fuzzy.py", "S[i, IE] += ts * (e + P[i, INV_TT] * excess / ki)",
             "S[i, IE] += ts * e", "fuzzy law's back-calculation dropped"),
    Mutation("compare-ranking-reversed", "report/ranking.py", "ranked = sorted(names, key=lambda n:",
             "ranked = sorted(names, reverse=True, key=lambda n:", "compare ranks the worst controller first"),
    # --- the model-based baselines (tests/test_baselines_model_based.py) ----------------------------------------
    Mutation("lqg-input-weight", "laws/lqg.py", "r = np.diag([1.0 / v**2 for v in cfg.input_max])",
             "r = np.diag([2.0 / v**2 for v in cfg.input_max])", "LQG input weight R doubled (not Bryson's rule)"),
    Mutation("lqg-innovation-sign", "laws/lqg.py", "xp[i] += (b * LK", "xp[i] -= (b * LK",
             "Kalman correction applied with the wrong sign"),
    Mutation("plq-gradient-sign", "laws/plq.py", "grad = 2.0 * (r @ F @ co @ s @ co.T - b.T @ p @ s @ co.T)",
             "grad = 2.0 * (r @ F @ co @ s @ co.T + b.T @ p @ s @ co.T)", "PLQ cost gradient term sign flipped"),
    Mutation("mpc-input-bound-loosened", "laws/mpc.py", "np.tile(v_hi, N), np.full(2 * N, inf)",
             "np.tile(v_hi + 0.2, N), np.full(2 * N, inf)", "MPC upper input bound 0.2 above Table I"),
    # --- the robust extensions of ric-ismc-aware and the shaper (issue 14; tests/test_robust_law.py) -----------
    Mutation("aware-motor-model-dropped", "laws/ric_ismc_aware.py",
             "cmd[i] = _invert_motor(P, S, i, tau) if P[i, MINV] > 0.5 else tau",
             "cmd[i] = tau / P[i, MGAIN] if P[i, MINV] > 0.5 else tau",
             "motor inversion without the motor model (a static map)"),
    Mutation("aware-cint-never", "laws/ric_ismc_aware.py", "if P[i, CINT] > 0.5 and abs(sigma) > P[i, PHI_BL]:",
             "if P[i, CINT] > 0.5 and abs(sigma) > 1e9:", "the conditional integrator never freezes"),
    Mutation("aware-dist-sign", "laws/ric_ismc_aware.py", "comp -= P[i, C_DIST] * S[i, DH]",
             "comp += P[i, C_DIST] * S[i, DH]", "disturbance feed-forward with the wrong sign"),
    Mutation("aware-fref-sign", "laws/ric_ismc_aware.py",
             "fric = -(P[i, COUL] * math.tanh(vr * P[i, INV_VS]) + P[i, VISC] * vr)",
             "fric = (P[i, COUL] * math.tanh(vr * P[i, INV_VS]) + P[i, VISC] * vr)",
             "friction at the reference rate compensated with the wrong sign"),
    Mutation("aware-ffb-sign", "laws/ric_ismc_aware.py", "vr = r[i, 1] - P[i, FFB] * (q - r[i, 0])",
             "vr = r[i, 1] + P[i, FFB] * (q - r[i, 0])", "friction compensated at a demanded rate of the wrong sign"),
    Mutation("aware-ffb-dropped", "laws/ric_ismc_aware.py", "p[FFB] = cfg.friction_feedback[i]", "p[FFB] = 0.0",
             "the friction feedback gain never reaches the step"),
    Mutation("aware-reaction-filter-dropped", "laws/ric_ismc_aware.py",
             "S[1, RU] = P[1, REAC_F] * S[1, RU] + (1.0 - P[1, REAC_F]) * u_prev0", "S[1, RU] = u_prev0",
             "the reaction model driven by the unfiltered u1"),
    Mutation("aware-inversion-one-stage", "laws/ric_ismc_aware.py", "wa_d = wm + g * (w_d - wm)", "wa_d = w_d",
             "the motor inversion closes only the first lag stage"),
    Mutation("shaper-off", "synthesis/reference.py", "if self.slew_step > 0.0:", "if self.slew_step > 1e9:",
             "the command shaper is never applied"),
    # --- the paper report's literature baselines (tests/test_literature_baselines.py) --------------------------
    Mutation("baselines-worst-case", "studies/literature.py", 'uncertainty="random")', 'uncertainty="worst")',
             "the study's baselines draw the worst case, not random uncertainty as ricsmc compare"),
    Mutation("baselines-rows-reversed", "report/literature.py", "write_csv(out / name, s.rows)",
             "write_csv(out / name, s.rows[::-1])", "the report's baselines table in reverse order"),
)  # fmt: skip
# ruff: noqa: E501 -- a mutant's old and new text are verbatim source lines
# --- issue 16's kill list (docs/testing.md, "Exact oracles"): caught by tests/test_oracles_metrics.py and
# tests/test_oracles_baselines.py ---------------------------------------------------------------------------
ISSUE16_METRICS = [
    Mutation("settling-one-period", "metrics.py", "                        settle.append((last + 1) * ts)",
      "                        settle.append(last * ts)", "run settling time one period short"),
    Mutation("excl-one-period-longer", "blocks/metrics_kernel.py",
      "while c < ne and excl[i, c, 1] >= 0.0 and k >= excl[i, c, 1]:",
      "while c < ne and excl[i, c, 1] >= 0.0 and k > excl[i, c, 1]:", "sigma exclusion window one period longer"),
    Mutation("excl-grace-1.5s", "metrics.py", "SIGMA_GRACE = 2.0", "SIGMA_GRACE = 1.5", "sigma exclusion 1.5 s, not 2 s"),
    Mutation("tv-normaliser-n", "metrics.py", "                duration = (n - 1) * ts", "                duration = n * ts",
      "total variation divided by n Ts, not (n - 1) Ts"),
    Mutation("window-tv-n-intervals", "blocks/metrics_kernel.py",
      "                if wacc[j, i, W_N] > 0.0:\n                    wacc[j, i, W_TV] += dtv",
      "                if wacc[j, i, W_N] >= 0.0:\n                    wacc[j, i, W_TV] += dtv",
      "window total variation counts the jump into the window"),
    Mutation("hf-no-offset", "blocks/metrics_kernel.py", "h = _hf(acc, i, sos, ui - acc[i, U0])", "h = _hf(acc, i, sos, ui)",
      "HF filter fed u, not u - u[0]"),
    Mutation("settle-band-floor", "blocks/metrics_kernel.py", "SETTLE_MIN = math.radians(0.5)", "SETTLE_MIN = math.radians(0.4)",
      "settling band floor 0.4 deg in the kernel"),
    Mutation("ss-window-20pc", "metrics.py", "ssw.append([(b - max(1, int(round(0.1 * (b - a)))), b)",
      "ssw.append([(b - max(1, int(round(0.2 * (b - a)))), b)", "steady-state window 20 %"),
    Mutation("first-step-prev-angle", "blocks/metrics_kernel.py", "prev = acc[i, REF_PREV] if a > 0.0 else qi", "prev = qi",
      "first step's size from the angle, not the reference before it"),
    Mutation("numpy-settling-one-period", "metrics.py", "settles.append(float(t[k0 + outside[-1] + 1] - t[k0]))",
      "settles.append(float(t[k0 + outside[-1]] - t[k0]))", "numpy path settling one period short"),
    Mutation("bootstrap-90-as-95", "report/verdicts.py",
      "    alpha = (1.0 - level) / 2.0\n    lo, hi = np.quantile(boot, [alpha, 1.0 - alpha], method=method)",
      "    alpha = (1.0 - level)\n    lo, hi = np.quantile(boot, [alpha, 1.0 - alpha], method=method)",
      "paired bootstrap interval at 90 % reported as 95 %"),
    Mutation("median-interval-90-as-95", "report/verdicts.py",
      "    alpha = (1.0 - level) / 2.0\n    lo, hi = (float(v) for v in np.quantile(boot, [alpha, 1.0 - alpha]))",
      "    alpha = (1.0 - level)\n    lo, hi = (float(v) for v in np.quantile(boot, [alpha, 1.0 - alpha]))",
      "median interval at 90 % reported as 95 %"),
    Mutation("wilson-90-as-95", "report/verdicts.py", "z = 1.959963984540054", "z = 1.6448536269514722",
      "Wilson interval at 90 % reported as 95 %"),
    Mutation("ident-half-width-90", "ident/_confidence.py", "Z95 = 1.959963984540054", "Z95 = 1.6448536269514722",
      "identification half-width at 90 % reported as 95 %"),
    Mutation("ident-cost-length-unnormalised", "ident/_objective.py",
      "parts.append((e * np.sqrt(w / (W * b.Y.shape[0]))).reshape(-1))", "parts.append((e * np.sqrt(w / W)).reshape(-1))",
      "trajectory residuals not divided by the experiment's length"),
    Mutation("ident-cost-channel-unweighted", "ident/_objective.py",
      "parts.append((e * np.sqrt(w / (W * b.Y.shape[0]))).reshape(-1))",
      "parts.append((e * np.sqrt(w.mean() / (W * b.Y.shape[0]))).reshape(-1))", "channel weights averaged"),
]  # fmt: skip
ISSUE16_BASELINES = [
    Mutation("mpc-margin-wrong-side", "laws/mpc.py", "    y_lo = np.array(nominal.y_min) + m - pt_model.y0",
      "    y_lo = np.array(nominal.y_min) - m - pt_model.y0", "soft lower output limit outside Table I by the margin"),
    Mutation("mpc-margin-axes-swapped", "laws/mpc.py", "    m = np.radians(cfg.output_margin_deg)",
      "    m = np.radians(cfg.output_margin_deg[::-1])", "output margins of the two axes swapped"),
    Mutation("mpc-input-bound-loosened-qp", "laws/mpc.py", "    v_hi = np.array(nominal.u_max[:2]) - u0\n    m = np.radians",
      "    v_hi = np.array(nominal.u_max[:2]) - u0 + 0.05\n    m = np.radians", "QP upper input bound 0.05 above Table I"),
    Mutation("mpc-solve-loosens-first-input", "laws/mpc.py", "    lo, hi = pt.l_qp.copy(), pt.u_qp.copy()\n",
      "    lo, hi = pt.l_qp.copy(), pt.u_qp.copy()\n    hi[N * n] += 0.1\n", "the solve's update loosens v_0's upper bound"),
    Mutation("mpc-terminal-cost-q", "laws/mpc.py", "    blocks = [q] * (N - 1) + [pf]", "    blocks = [q] * N",
      "terminal cost Q instead of the DARE's Pf"),
    Mutation("u3-unclipped", "actuator.py", "    u[2] = min(max(cmd[2], ap[2, U_MIN]), ap[2, U_MAX])", "    u[2] = cmd[2]",
      "actuator passes u3 unclipped"),
    Mutation("u3-limits-of-u2", "actuator.py", "    ap[2, U_MIN], ap[2, U_MAX] = model.u_min[2], model.u_max[2]",
      "    ap[2, U_MIN], ap[2, U_MAX] = model.u_min[1], model.u_max[1]", "u3 clipped to u2's limits"),
    Mutation("pid-tt-is-ti", "laws/pid.py", "tt = cfg.tracking_time[i] if cfg.tracking_time[i] > 0.0 else math.sqrt(kd / ki)",
      "tt = cfg.tracking_time[i] if cfg.tracking_time[i] > 0.0 else kp / ki", "PID Tt = Ti, not sqrt(Ti Td)"),
    Mutation("fuzzy-tt-kp", "laws/fuzzy.py", "(math.sqrt(kd_eq / ki) if ki > 0.0 else 0.0)",
      "(math.sqrt(kp_eq / ki) if ki > 0.0 else 0.0)", "fuzzy Tt = sqrt(Kp/Ki)"),
    Mutation("pid-gravity-stiffness-sin", "laws/pid.py", "k -= nom.tau_g * math.cos(psi_d + nom.gravity_offset)",
      "k -= nom.tau_g * math.sin(psi_d + nom.gravity_offset)", "PID compensation stiffness with sin"),
    Mutation("pid-kp-plus-k", "laws/pid.py", "return a * c1 - k, a * c0, a * c2 - b", "return a * c1 + k, a * c0, a * c2 - b",
      "PID Kp = a c1 + k"),
    Mutation("dob-smc-eta-no-inertia", "laws/dob_smc.py", "p[ETA2] = a_n * cfg.lambda2[i]", "p[ETA2] = cfg.lambda2[i]",
      "DOB-SMC K = lambda2, not a_n lambda2"),
    Mutation("sliding-band-factor-2", "laws/_common.py", "5.0 * l2[i] * ts", "2.0 * l2[i] * ts", "sliding band 2 lambda2 Ts"),
    Mutation("fuzzy-s0", "laws/fuzzy.py", "S0 = 3.0 * SINGLETONS[4]", "S0 = 2.0 * SINGLETONS[4]", "fuzzy slope s0 = 1"),
    Mutation("dob-kd-no-zeta", "laws/dob.py", "p[KP], p[KD] = cfg.omega[i] ** 2, 2.0 * cfg.zeta[i] * cfg.omega[i]",
      "p[KP], p[KD] = cfg.omega[i] ** 2, 2.0 * cfg.omega[i]", "DOB Kd = 2 w"),
    Mutation("lqg-noise-order", "laws/lqg.py", "(*cfg.torque_noise, *cfg.disturbance_drift, *cfg.input_noise)",
      "(*cfg.disturbance_drift, *cfg.torque_noise, *cfg.input_noise)", "LQG torque noise and drift swapped"),
    Mutation("lqg-input-noise-dropped", "laws/lqg.py", "g[:n, :2], g[n:, 2:4], g[:n, 4:] = pm.E, np.eye(2), pm.B",
      "g[:n, :2], g[n:, 2:4], g[:n, 4:] = pm.E, np.eye(2), 0.0 * pm.B", "LQG input noise not entering through B"),
    Mutation("plq-x0-filter-still", "laws/plq.py", "for cols, size in (((pm.index(ang), n + F1 + i), cfg.angle_max_deg[i]),",
      "for cols, size in (((pm.index(ang),), cfg.angle_max_deg[i]),", "PLQ X0: the angle filter does not move with the angle"),
    Mutation("plq-aw-limits", "laws/plq.py",
      "misc[M_UMIN : M_UMIN + 2], misc[M_UMAX : M_UMAX + 2] = model.nominal.u_min[:2], model.nominal.u_max[:2]",
      "misc[M_UMIN : M_UMIN + 2], misc[M_UMAX : M_UMAX + 2] = model.nominal.u_min[:2], model.nominal.u_max[1:3]",
      "PLQ anti-windup upper limits shifted"),
]  # fmt: skip
MUTATIONS = MUTATIONS + tuple(ISSUE16_METRICS) + tuple(ISSUE16_BASELINES)


@dataclass
class Outcome:
    mutation: Mutation
    status: str  # caught | survived | error
    first_failure: str
    seconds: float


def _copy_tree(dest: Path, origin: Path = ROOT) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache", "*.egg-info")
    for name in COPIED:
        src = origin / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=ignore)
        else:
            shutil.copy2(src, dest / name)


def _apply(copy: Path, m: Mutation) -> None:
    f = copy / "src" / "ricsmc" / m.path
    text = f.read_text()
    n = text.count(m.old)
    if n != 1:
        raise SystemExit(f"mutation {m.name}: {m.old!r} occurs {n} times in src/ricsmc/{m.path} (expected once)")
    f.write_text(text.replace(m.old, m.new))


def _env(copy: Path, cache: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_") and k != "RICSMC_JIT_CACHE"}
    env["PYTHONPATH"] = str(copy / "src")
    env["RICSMC_CACHE_DIR"] = str(cache)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def _check_import(copy: Path, env: dict[str, str]) -> None:
    out = subprocess.run([sys.executable, "-c", "import ricsmc; print(ricsmc.__file__)"], env=env, cwd=copy,
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    where = Path(out.stdout.strip() or "?").resolve()
    if out.returncode != 0 or (copy / "src").resolve() not in where.parents:
        raise SystemExit(f"the copy's package is not the one imported ({where}): {out.stderr}")


def _test_files(selected: list[str] | None) -> list[str]:
    if selected:
        return selected
    rest = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "tests").glob("test_*.py"))
    first = [f for f in FIRST if f in rest]
    last = [f for f in LAST if f in rest]
    return first + [f for f in rest if f not in first and f not in last] + last


def _run_suite(copy: Path, cache: Path, files: list[str], timeout: float) -> tuple[int, str]:
    env = _env(copy, cache)
    _check_import(copy, env)
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-rfE", "--no-header", *files]
    # own session: on a timeout or an interrupt the whole pytest process group is ended, nothing else
    proc = subprocess.Popen(cmd, env=env, cwd=copy, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)  # fmt: skip
    try:
        out, _ = proc.communicate(timeout=timeout)
    except BaseException as exc:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.communicate()
        if isinstance(exc, subprocess.TimeoutExpired):
            return -1, "timeout"
        raise
    return proc.returncode, out


def _first_failure(output: str) -> str:
    m = re.search(r"^(?:FAILED|ERROR) (\S+)", output, re.M)
    return m.group(1) if m else ""


def run(mutations: list[Mutation], files: list[str], timeout: float, keep: bool) -> list[Outcome]:
    work = Path(tempfile.mkdtemp(prefix="ricsmc-mutate-"))
    cache = work / "cache"
    pristine = work / "pristine"
    try:
        _copy_tree(pristine)
        base = work / "baseline"
        _copy_tree(base, pristine)
        t0 = time.perf_counter()
        rc, out = _run_suite(base, cache, files, timeout)
        if rc != 0:
            print(out[-4000:])
            raise SystemExit(f"the unmutated copy does not pass the selected tests (pytest exit {rc})")
        print(f"baseline passes ({time.perf_counter() - t0:.0f} s); {len(mutations)} mutations", flush=True)
        shutil.rmtree(base)
        outcomes = []
        for m in mutations:
            copy = work / m.name
            _copy_tree(copy, pristine)
            _apply(copy, m)
            t0 = time.perf_counter()
            rc, out = _run_suite(copy, cache, files, timeout)
            status = {0: "survived", 1: "caught"}.get(rc, "error")
            first = _first_failure(out) if rc == 1 else ("" if rc == 0 else out.strip().splitlines()[-1][:200])
            outcomes.append(Outcome(m, status, first, time.perf_counter() - t0))
            print(f"{m.name:32s} {status:9s} {first}", flush=True)
            if not keep:
                shutil.rmtree(copy)
        return outcomes
    finally:
        if not keep:
            shutil.rmtree(work, ignore_errors=True)
        else:
            print(f"kept {work}")


def markdown(outcomes: list[Outcome]) -> str:
    rows = ["| mutation | file | fault | result | first failing test |", "|---|---|---|---|---|"]
    for o in outcomes:
        m = o.mutation
        rows.append(f"| `{m.name}` | `{m.path}` | {m.what} | {o.status} | `{o.first_failure or '-'}` |")
    return "\n".join(rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--list", action="store_true", help="list the mutations and exit")
    ap.add_argument("--only", nargs="+", metavar="NAME", help="run only these mutations")
    ap.add_argument("--tests", nargs="+", metavar="PATH", help="test files or node ids (default: the whole suite)")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per pytest run")
    ap.add_argument("--keep", action="store_true", help="keep the temporary copies")
    ap.add_argument("--markdown", type=Path, help="write the results table to this file")
    args = ap.parse_args(argv)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # run the clean-up of ``run`` on a plain kill
    if args.list:
        for m in MUTATIONS:
            print(f"{m.name:32s} src/ricsmc/{m.path}: {m.what}")
        return 0
    chosen = list(MUTATIONS)
    if args.only:
        names = {m.name for m in MUTATIONS}
        unknown = [n for n in args.only if n not in names]
        if unknown:
            raise SystemExit(f"unknown mutations: {unknown}; see --list")
        chosen = [m for m in MUTATIONS if m.name in args.only]
    outcomes = run(chosen, _test_files(args.tests), args.timeout, args.keep)
    table = markdown(outcomes)
    print()
    print(table)
    if args.markdown:
        args.markdown.write_text(table)
    return 0 if all(o.status == "caught" for o in outcomes) else 1


if __name__ == "__main__":
    sys.exit(main())
