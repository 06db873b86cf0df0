"""Compute time of the baseline laws' steps, and the closed-loop throughput of ``paper-sim`` with each.

Usage::

    python benchmarks/bench_baselines.py [--controllers pid,dob,fuzzy,ric-ismc-retuned] [--batches 3000]
                                         [--batch 100] [--repeats 3] [--json out.json]

Figures (the machine has 2 cores and is shared: the load average is recorded before and after):

* **law step** [ns]: the law's compiled ``step`` alone (no plant, no actuator stage), called from a compiled
  loop over the inputs of a recorded ``paper-sim`` run (measured angles, references, the applied voltage and
  the commanded torque as the actuator feedback). A compiled loop cannot read a clock per call, so the loop runs
  in batches of ``--batch`` calls timed from Python with ``perf_counter_ns``; the per-step time of a batch is
  its time / batch size. Reported: the median and the 99th percentile over ``--batches`` batches, i.e. of
  100-call means (a single slow call is diluted 100 times; the p99 shows preemption and cache effects).
* **paper-sim throughput**: ``simulate(paper-sim, name)`` (180 s simulated, Ts = 1 ms, worst-case plant,
  quantised encoder, wind) after one warm-up call; simulated seconds per wall second of the compiled loop
  (``result.wall_time``) and of the whole ``simulate()`` call; best and median of ``--repeats``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time

import numpy as np
from numba import njit

import ricsmc
from ricsmc.actuator import FB_TAU, FB_U
from ricsmc.laws._spec import D_TAU, ND
from ricsmc.sim.simulator import make_controller, simulate

DEFAULT = ("pid", "dob", "fuzzy", "ric-ismc-retuned")


@njit
def _batch(step, P, S, k0, m, Y, R, FB, cmd, diag):  # pragma: no cover - timed, not tested
    for k in range(k0, k0 + m):
        cmd[2] = R[k, 2, 0]
        step(P, S, k * 1e-3, Y[k], R[k], FB[k], cmd, diag)
    return cmd[0]


def _inputs(sc: ricsmc.Scenario, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Measured angles, references and actuator feedback of a recorded run of ``name`` (every period)."""
    res = simulate(sc, name, raise_on_failure=False)
    n = res.t.size
    fb = np.zeros((n, 2, 3))
    fb[:, :, FB_U] = res.u[:, :2]
    fb[:, :, FB_TAU] = res.diag[:, :, D_TAU]
    return np.ascontiguousarray(res.y), np.ascontiguousarray(res.ref), fb


def bench_step(sc: ricsmc.Scenario, name: str, batches: int, batch: int) -> dict[str, float]:
    ctrl = make_controller(sc, name)
    Y, R, FB = _inputs(sc, name)
    n = Y.shape[0] - 1
    P, S0 = ctrl.design.params, ctrl.init()
    cmd, diag = np.zeros(3), np.zeros((2, ND))
    step = ctrl.law.step
    _batch(step, P, S0.copy(), 0, batch, Y, R, FB, cmd, diag)  # compile
    per = []
    S = S0.copy()
    k0 = 0
    for _ in range(batches):
        if k0 + batch > n:
            k0, S = 0, S0.copy()
        t0 = time.perf_counter_ns()
        _batch(step, P, S, k0, batch, Y, R, FB, cmd, diag)
        per.append((time.perf_counter_ns() - t0) / batch)
        k0 += batch
    return {"median_ns": statistics.median(per), "p99_ns": float(np.percentile(per, 99)), "min_ns": min(per)}


def bench_throughput(sc: ricsmc.Scenario, name: str, repeats: int) -> dict[str, float]:
    simulate(sc, name, raise_on_failure=False)  # warm-up (compilation or cache load)
    loop, total = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = simulate(sc, name, raise_on_failure=False)
        total.append(time.perf_counter() - t0)
        loop.append(r.wall_time)
    d = sc.duration
    return {
        "rtf_loop_best": d / min(loop), "rtf_loop_median": d / statistics.median(loop),
        "rtf_total_best": d / min(total), "rtf_total_median": d / statistics.median(total),
        "loop_ns_per_period_median": statistics.median(loop) / sc.n_periods * 1e9, "status": r.status,
    }  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default=",".join(DEFAULT))
    ap.add_argument("--batches", type=int, default=3000)
    ap.add_argument("--batch", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", default="")
    args = ap.parse_args()
    names = [c for c in args.controllers.split(",") if c]
    sc = ricsmc.load_scenario("paper-sim")
    out: dict[str, object] = {
        "load_before": os.getloadavg(), "nproc": os.cpu_count(), "python": platform.python_version(),
        "numba": __import__("numba").__version__, "date": time.strftime("%Y-%m-%d %H:%M"),
    }  # fmt: skip
    rows = {}
    for name in names:
        rows[name] = {**bench_step(sc, name, args.batches, args.batch), **bench_throughput(sc, name, args.repeats)}
        print(f"{name:18s} step median {rows[name]['median_ns']:7.1f} ns  p99 {rows[name]['p99_ns']:7.1f} ns   "
              f"paper-sim RTF loop {rows[name]['rtf_loop_best']:6.0f}x (median {rows[name]['rtf_loop_median']:6.0f}x)"
              f"  total {rows[name]['rtf_total_best']:6.0f}x  [{rows[name]['status']}]", flush=True)  # fmt: skip
    out["controllers"] = rows
    out["load_after"] = os.getloadavg()
    print(f"load average before {out['load_before']}, after {out['load_after']}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
