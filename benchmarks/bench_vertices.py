"""One full vertex sweep: the 2^7 = 128 vertices of the ±30 % box of issue 14, on the local pool and in a plain loop.

Usage::

    python benchmarks/bench_vertices.py [--controller ric-ismc-tuned] [--duration 180] [--repeats 3]
                                        [--workers 2] [--plain-rows 16] [--json out.json]

The setup of issue 14: ``paper-sim`` with the reference smoothed at w = 1/1.5 rad/s, the scenario's wind,
4096-count quantisation, 0.05 deg encoder noise, noise seed 1, Ts = 1 ms, the profile's seven vertex parameters.

* sweep: ``simulate_many(design="vertices")`` of all 128 vertices on ``--workers`` processes, wall time of the
  whole call (worker start-up and the parent's kernel probe included), min and median over ``--repeats``;
* plain loop: the first ``--plain-rows`` vertices run one after the other in this process as
  ``execute(prepare(scenario_of_vertex))`` (the simulation itself, no runner), scaled to 128 vertices; the
  ratio of the two is the runner's parallel speed-up on this machine.

The machine has 2 cores and may be shared: the load average is recorded before and after.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import statistics
import time

import ricsmc
from ricsmc import load_scenario
from ricsmc.sim.designs import design_deltas, design_parameters, design_uncertainties
from ricsmc.sim.ensemble import simulate_many
from ricsmc.sim.simulator import execute, prepare


def issue14_scenario(duration: float) -> ricsmc.Scenario:
    """paper-sim with the setup of issue 14 (the scenario's own uncertainty table is replaced per vertex)."""
    w = 1.0 / 1.5
    return load_scenario("paper-sim", {"duration": duration, "seed": 1, "sensor": {"noise_std_deg": 0.05},
                                       "reference": {"psi": {"smoothing": w, "max_rate_deg_s": 0.0},
                                                     "phi": {"smoothing": w, "max_rate_deg_s": 0.0}},
                                       "uncertainty": {"level": 0.3}})  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controller", default="ric-ismc-tuned")
    ap.add_argument("--duration", type=float, default=180.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--plain-rows", type=int, default=16)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    sc = issue14_scenario(args.duration)
    load0 = os.getloadavg()
    # warm-up: compile the kernel once (the cache is then warm for every worker)
    simulate_many(dataclasses.replace(sc, duration=1.0), args.controller, seeds=[1], workers=1, design="vertices",
                  design_parameters=("a_psi",), uncertainty="scenario")  # fmt: skip
    sweeps, passed = [], []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        res = simulate_many(sc, args.controller, seeds=[1], workers=args.workers, design="vertices",
                            uncertainty="scenario")  # fmt: skip
        sweeps.append(time.perf_counter() - t0)
        passed.append(int(sum(s == "ok" for s in res.columns["status"][::2])))
    params = design_parameters(sc, "vertices")
    deltas = design_deltas("vertices", params, sc.uncertainty.level)
    uncs = design_uncertainties(sc, deltas, params)
    n_plain = min(args.plain_rows, len(uncs))
    t0 = time.perf_counter()
    for unc in uncs[:n_plain]:
        execute(prepare(dataclasses.replace(sc, uncertainty=unc), args.controller, 1, log_every=sc.n_periods))
    plain = (time.perf_counter() - t0) * len(uncs) / n_plain
    load1 = os.getloadavg()
    out = {
        "controller": args.controller, "duration_s": args.duration, "vertices": len(uncs),
        "workers": args.workers, "repeats": args.repeats,
        "sweep_wall_s": {"min": min(sweeps), "median": statistics.median(sweeps), "all": sweeps},
        "plain_loop_wall_s_scaled": plain, "plain_rows_timed": n_plain,
        "speedup_vs_plain": plain / min(sweeps),
        "simulated_s_per_wall_s": len(uncs) * args.duration / min(sweeps),
        "vertices_ok": passed[-1],
        "load_before": load0, "load_after": load1,
        "machine": {"cpus": os.cpu_count(), "processor": platform.processor() or platform.machine(),
                    "python": platform.python_version(), "ricsmc": ricsmc.__version__},
    }  # fmt: skip
    print(json.dumps(out, indent=1))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
