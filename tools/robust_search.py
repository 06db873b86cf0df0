"""Worst-case gain search of issue 14: CMA-ES on the tuning half of the ±30 % vertices, judged on the rest.

Usage::

    python tools/robust_search.py ric-ismc-aware --start START.json --budget 200 [--out out/robust-ric.json]
    python tools/robust_search.py dob-smc-tuned --budget 200 [--out out/robust-dob.json]

The procedure that produced the presets ``ric-ismc-tuned`` and ``dob-smc-tuned`` (docs/tuning.md, "The
vertex-tuned presets"). It is the same for both laws: the same tuning set, noise seed, objective and budget.

* **Scenario.** Issue 14's setup: ``paper-sim`` with the reference smoothed at w = 1/1.5 rad/s, its wind and
  quantisation, 0.05 deg encoder noise, 180 s at 1 ms.
* **Tuning set.** 64 of the 128 vertices over (a_psi, B_psi, a_phi, B_phi, T1, T2, K): the first half of
  ``numpy.random.default_rng(14).permutation(128)`` (``TUNE_ROWS``), noise seed 11. The other 64 vertices,
  noise seed 1 (the judged setup), and the random draws of the validation (noise seeds 21..25) are never seen.
* **Objective.** Per vertex the ratios to the targets, IAE_i / IAE_max_i, hf_i / hf_max_i,
  (1 - slide_i) / (1 - 0.98) and, with stop contact, 1.5 + stop time [s] (10 for a run that did not finish);
  J = max over vertices of the largest ratio + 0.2 * mean over vertices of the largest ratio. J < 1 means
  every tuning vertex meets every target.
* **Search.** CMA-ES (``cma``) in the unit cube of the law's gains (log scale between the bounds below),
  population 8, step 0.15, seed 3. For the RIC-ISMC the switching term is parametrised by its linear gain
  x = lambda2 / Phi inside the layer, and the layer is projected onto the sizing rule (docs/control_law.md):
  Phi >= 1.02 D / (a_n (lambda1 + x)) with the a-priori bounds D / a_n = (0.62, 0.97) rad/s^2 of
  ``ricsmc.analysis.sizing`` on this setup; lambda1 stays the paper's (0.4, 0.7).

The best configuration and its per-target ratios are printed on every improvement and written to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np

import ricsmc.sim.designs as designs
import ricsmc.sim.ensemble as ensemble
from ricsmc import load_scenario

TUNE_ROWS = np.sort(np.random.default_rng(14).permutation(128)[:64])
TUNE_SEED = 11
LIMITS = {"iae": (3.0, 3.6), "hf_rms": (0.0023, 0.0004), "slide": 0.98}
DN = (0.62, 0.97)  # a-priori lumped bound / a_n on issue 14's setup [rad/s^2]
#: (key, axis or None, low, high) of the searched gains, log scale
SPACES = {
    "ric-ismc-aware": [
        ("Lambda", 0, 0.4, 2.5), ("Lambda", 1, 0.4, 2.5), ("x_lin", 0, 0.05, 3.0), ("x_lin", 1, 0.05, 3.0),
        ("boundary_layer", 0, 0.3, 3.0), ("boundary_layer", 1, 0.3, 3.0), ("observer_bandwidth", 0, 1.5, 10.0),
        ("observer_bandwidth", 1, 1.5, 10.0), ("motor_tc", 0, 0.03, 0.3), ("motor_tc", 1, 0.05, 0.3),
        ("reaction_filter_tc", None, 0.05, 2.0), ("command_filter_tc", 0, 0.002, 0.1),
        ("command_filter_tc", 1, 0.002, 0.1), ("disturbance_gain", 0, 0.2, 1.0), ("disturbance_gain", 1, 0.2, 1.0),
        ("friction_smoothing", 0, 0.01, 2.0), ("friction_smoothing", 1, 0.01, 2.0),
        ("friction_feedback", 0, 0.05, 3.0), ("friction_feedback", 1, 0.05, 3.0),
    ],
    "dob-smc": [
        ("Lambda", 0, 0.4, 8.0), ("Lambda", 1, 0.4, 8.0), ("lambda2", 0, 0.05, 3.0), ("lambda2", 1, 0.05, 3.0),
        ("boundary_layer", 0, 0.03, 2.0), ("boundary_layer", 1, 0.03, 2.0), ("velocity_cutoff", 0, 3.0, 60.0),
        ("velocity_cutoff", 1, 3.0, 60.0), ("q_bandwidth", 0, 1.0, 20.0), ("q_bandwidth", 1, 1.0, 20.0),
        ("lead_tc", 0, 0.02, 0.3), ("lead_tc", 1, 0.02, 0.3),
    ],
}  # fmt: skip
#: the structure the RIC-ISMC search keeps fixed (docs/control_law.md, "The robust extensions")
RIC_FIXED = {"motor_inversion": "model", "integrator": "conditional", "friction_rate": "reference",
             "lambda1": [0.4, 0.7]}  # fmt: skip


def _tuning_deltas(design, params, level, n=None, seed=None):
    d = _ORIG(design, params, level) if design == "vertices" else _ORIG(design, params, level, n, seed)
    return d[TUNE_ROWS] if design == "vertices" else d


_ORIG = designs.design_deltas


def _unit(v: float, lo: float, hi: float) -> float:
    return (math.log(v) - math.log(lo)) / (math.log(hi) - math.log(lo))


def _value(z: float, lo: float, hi: float) -> float:
    return round(math.exp(math.log(lo) + min(1.0, max(0.0, z)) * (math.log(hi) - math.log(lo))), 4)


class Search:
    """The candidate <-> unit-cube map and the objective of one law."""

    def __init__(self, start: dict, kind: str):
        self.kind = kind
        self.space = SPACES[kind]
        self.start = dict(start)
        if kind == "ric-ismc-aware":
            self.start.update(RIC_FIXED)

    def config(self, z) -> dict:
        c = json.loads(json.dumps(self.start))
        if self.kind == "ric-ismc-aware":
            c["x_lin"] = [c["lambda2"][i] / c["boundary_layer"][i] for i in range(2)]
        for (key, i, lo, hi), zi in zip(self.space, z, strict=True):
            v = _value(float(zi), lo, hi)
            if i is None:
                c[key] = v
            else:
                c[key] = list(c[key])
                c[key][i] = v
        if self.kind == "ric-ismc-aware":
            x = c.pop("x_lin")
            bl = [round(max(c["boundary_layer"][i], 1.02 * DN[i] / (c["lambda1"][i] + x[i])), 4) for i in range(2)]
            c["boundary_layer"], c["lambda2"] = bl, [round(x[i] * bl[i], 4) for i in range(2)]
        return c

    def z0(self) -> list[float]:
        c = json.loads(json.dumps(self.start))
        if self.kind == "ric-ismc-aware":
            c["x_lin"] = [c["lambda2"][i] / c["boundary_layer"][i] for i in range(2)]
        return [_unit(c[k] if i is None else c[k][i], lo, hi) for k, i, lo, hi in self.space]


def evaluate(cfg: dict, workers: int = 2) -> tuple[float, list[float]]:
    """(J, the worst ratio of each target over the tuning vertices) of one configuration."""
    o = {"duration": 180.0, "seed": TUNE_SEED, "sensor": {"noise_std_deg": 0.05},
         "reference": {"psi": {"smoothing": 1 / 1.5, "max_rate_deg_s": 0.0},
                       "phi": {"smoothing": 1 / 1.5, "max_rate_deg_s": 0.0}},
         "controllers": {"cand": cfg}, "uncertainty": {"level": 0.3}}  # fmt: skip
    sc = load_scenario("paper-sim", o)
    designs.design_deltas = _tuning_deltas  # simulate_many imports it from the module at call time
    try:
        er = ensemble.simulate_many(sc, "cand", seeds=[TUNE_SEED], workers=workers, design="vertices",
                                    uncertainty="scenario")  # fmt: skip
    finally:
        designs.design_deltas = _ORIG
    df = er.columns
    P = df["axis"] == "psi"
    fin = np.array([s in ("ok", "degraded") for s in df["status"][P]])
    ratios = []
    for j, m in enumerate((P, ~P)):
        ratios.append(df["iae"][m] / LIMITS["iae"][j])
        ratios.append(df["hf_rms"][m] / LIMITS["hf_rms"][j])
        ratios.append((1 - df["sliding_fraction"][m]) / (1 - LIMITS["slide"]))
    st = df["stop_time"][P]
    ratios.append(np.where(st > 0, 1.5 + st, 0.0))
    R = np.nan_to_num(np.vstack(ratios), nan=10.0, posinf=10.0)
    R[:, ~fin] = 10.0
    worst = R.max(axis=0)
    return float(worst.max() + 0.2 * np.mean(worst)), R.max(axis=1).round(3).tolist()


def main() -> None:
    import cma

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("preset", help="controller preset of controllers.toml to start from")
    ap.add_argument("--start", type=Path, help="JSON of keys overriding the preset at the start")
    ap.add_argument("--budget", type=int, default=200)
    ap.add_argument("--sigma", type=float, default=0.15, help="initial CMA-ES step in the unit cube")
    ap.add_argument("--max-seconds", type=float, default=math.inf, help="stop after the generation that passes it")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    presets = tomllib.loads((resources.files("ricsmc") / "scenarios/controllers.toml").read_text())
    start = dict(presets[args.preset])
    if args.start:
        start.update(json.loads(args.start.read_text()))
    s = Search(start, "dob-smc" if start["kind"] == "dob-smc" else "ric-ismc-aware")
    c0 = s.config(s.z0())
    best = (*evaluate(c0), c0)
    print(f"start J {best[0]:.3f} {best[1]}", flush=True)
    es = cma.CMAEvolutionStrategy(s.z0(), args.sigma, {"popsize": 8, "bounds": [0, 1], "seed": 3, "verbose": -9})
    n, t0 = 0, time.time()
    while n < args.budget and time.time() - t0 < args.max_seconds:
        zs = es.ask()
        js = []
        for z in zs:
            c = s.config(z)
            j, r = evaluate(c)
            js.append(j)
            n += 1
            if j < best[0]:
                best = (j, r, c)
                print(f"{n} {time.time() - t0:.0f}s J {j:.3f} {r}\n{json.dumps(c)}", flush=True)
        es.tell(zs, js)
    print(f"BEST J {best[0]:.3f} {best[1]} after {n} candidates\n{json.dumps(best[2])}")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"J": best[0], "ratios": best[1], "config": best[2], "evaluations": n}))


if __name__ == "__main__":
    main()
