"""Print the design facts of the model-based baselines (lqg, plq, mpc) as Markdown: gains, poles, loop margins,
and optionally closed-loop results. The numbers of docs/baselines_model_based.md come from this script.

Usage::

    python tools/baselines_design_report.py [--profile ce150|trms-33-220|both] [--runs]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import ricsmc
from ricsmc.analysis.loop import loop_analysis
from ricsmc.laws import DesignModel, lqg, plq
from ricsmc.sim.simulator import make_controller

SCENARIOS = {"ce150": ("nominal", "paper-sim", (-40.0, 0.0, 40.0)), "trms-33-220": ("trms-hover", "trms-paper-sim",
                                                                                      (-12.0, 0.0, 12.0))}  # fmt: skip


def _fmt(v: float) -> str:
    return f"{v:.4g}"


def _poles(p: np.ndarray, k: int = 6) -> str:
    p = np.asarray(p, dtype=complex)
    p = p[np.argsort(np.abs(p.real))][:k]
    out = []
    for z in p:
        out.append(f"{z.real:.3g}" if abs(z.imag) < 1e-9 else f"{z.real:.3g}{z.imag:+.3g}j")
    return ", ".join(out)


def _matrix(rows: np.ndarray, cols: list[str], names: list[str]) -> list[str]:
    out = ["| | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]
    for name, r in zip(names, rows, strict=True):
        out.append(f"| {name} | " + " | ".join(_fmt(v) for v in r) + " |")
    return out


def report(profile: str, runs: bool) -> list[str]:
    design_sc, run_sc, psis = SCENARIOS[profile]
    sc = ricsmc.load_scenario(design_sc)
    lines = [f"## {profile} (design scenario `{design_sc}`)", ""]
    # LQG
    ctrl = make_controller(sc, "lqg")
    cfg = ctrl.config
    model = DesignModel(sc.profile, sc.plant, sc.profile.nominal(sc.plant))
    pts = lqg.points(cfg, model, sc.Ts, "controllers.lqg")
    names = list(pts[0].model.names)
    lines += [f"### lqg: states {', '.join(names)} (+ integrals z_psi, z_phi)", ""]
    for p in pts:
        psi = math.degrees(p.model.psi)
        lines += [f"psi = {psi:g} deg: trim u0 = {np.round(p.model.u0, 4).tolist()}", ""]
        lines += _matrix(p.K, [*names, "z_psi", "z_phi"], ["u1", "u2"]) + [""]
        _, _, aa, ba = lqg._augmented(p.model, sc.Ts)
        s_lqr = np.log(np.linalg.eigvals(aa - ba @ p.K).astype(complex)) / sc.Ts
        ne = p.Ae.shape[0] if cfg.disturbance_model else p.model.n
        err = p.Ae[:ne, :ne] - p.L[:ne] @ p.Ce[:, :ne] @ p.Ae[:ne, :ne]
        s_kf = np.log(np.linalg.eigvals(err).astype(complex)) / sc.Ts
        lines += [f"- LQR poles (slowest 6, 1/s): {_poles(s_lqr)}",
                  f"- Kalman error poles (slowest 6 / fastest, 1/s): {_poles(s_kf)} / "
                  f"{_fmt(float(np.abs(s_kf).max()))}", ""]  # fmt: skip
    # PLQ
    ctrl = make_controller(sc, "plq")
    pts_p = plq.points(ctrl.config, model, sc.Ts, "controllers.plq")
    lines += ["### plq: F on (e_psi, e_phi, v_psi, v_phi, z_psi, z_phi)", ""]
    for p in pts_p:
        lines += [f"psi = {math.degrees(p.model.psi):g} deg: J = {p.cost:.4g}, Newton iterations {p.iterations}", ""]
        lines += _matrix(p.F, ["e_psi", "e_phi", "v_psi", "v_phi", "z_psi", "z_phi"], ["u1", "u2"]) + [""]
        lines += [f"- closed-loop poles (slowest 6, 1/s): {_poles(np.linalg.eigvals(p.A - p.B @ p.F @ p.Co))}", ""]
    # MPC
    ctrl = make_controller(sc, "mpc")
    P = ctrl.design.params
    info = ctrl.design.info
    size = f"QP {info['qp_variables']} variables and {info['qp_constraints']} constraints per design point"
    lines += ["### mpc", "", f"period {info['mpc_period_s'] * 1e3:g} ms, horizon {info['horizon_s']:g} s, {size}", ""]
    for p in P.points:
        s_lqr = np.log(np.linalg.eigvals(p.Ad - p.Bd @ p.K).astype(complex)) / (P.cfg.period_multiple * sc.Ts)
        lines += [f"- psi = {math.degrees(p.model.psi):g} deg: unconstrained (LQR at T) poles, slowest 6: "
                  f"{_poles(s_lqr)}"]  # fmt: skip
    lines += [""]
    # margins
    lines += ["### loop margins (ricsmc.analysis.loop_analysis, nominal twin)", "",
              "| law | psi [deg] | elevation PM [deg] @ wc [rad/s] | GM | azimuth PM [deg] @ wc [rad/s] | GM | "
              "closed-loop radius |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for name in ("lqg", "plq"):
        for psi in psis:
            la = loop_analysis(sc, name, math.radians(psi))
            m0, m1 = la.margins
            lines.append(f"| {name} | {psi:g} | {m0['phase_margin_deg']:.1f} @ {m0['crossover_rad_s']:.2f} | "
                         f"{m0['gain_margin']:.2f} | {m1['phase_margin_deg']:.1f} @ {m1['crossover_rad_s']:.2f} | "
                         f"{m1['gain_margin']:.2f} | {la.closed_loop_radius:.6f} |")  # fmt: skip
    lines += [""]
    if runs:
        rsc = ricsmc.load_scenario(run_sc)
        lines += [f"### results on `{run_sc}`", "", "| law | status | IAE psi | IAE phi | hf_rms u1 | hf_rms u2 | "
                  "ss_error psi [deg] | ss_error phi [deg] |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for name in ("lqg", "plq", "mpc", "ric-ismc-retuned", "ric-ismc-aware"):
            if name not in rsc.controller_names:
                continue
            r = ricsmc.simulate(rsc, name, raise_on_failure=False)
            m = {x["axis"]: x for x in r.metrics}
            ss = [math.degrees(m[a]["ss_error"]) for a in ("psi", "phi")]
            hf = [m[a]["hf_rms"] for a in ("psi", "phi")]
            lines.append(f"| {name} | {r.status} | {m['psi']['iae']:.2f} | {m['phi']['iae']:.2f} | "
                         f"{hf[0]:.4f} | {hf[1]:.4f} | {ss[0]:.2f} | {ss[1]:.2f} |")  # fmt: skip
        lines += [""]
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="both", choices=("ce150", "trms-33-220", "both"))
    ap.add_argument("--runs", action="store_true", help="also simulate the paper-sim scenarios")
    args = ap.parse_args()
    profiles = list(SCENARIOS) if args.profile == "both" else [args.profile]
    for prof in profiles:
        print("\n".join(report(prof, args.runs)))


if __name__ == "__main__":
    main()
