"""Compute time of the model-based baselines (lqg, plq, mpc) and their closed-loop throughput on ``paper-sim``.

Usage::

    python benchmarks/bench_baselines_model_based.py [--scenario paper-sim] [--duration 180] [--json out.json]

Figures (the machine has 2 cores and may be shared: the load average is recorded before and after):

* **step time** per controller period: the law's ``step`` replayed over the measurements, references and actuator
  feedback logged at every period of a closed-loop run of the scenario, each call timed with
  ``time.perf_counter_ns`` (median, p99, max). For the compiled laws the call goes through the numba dispatcher
  from Python, so the figure includes ~1 us of dispatch; ``in_loop_mean`` is the mean per call of the same replay
  inside one compiled loop (what the simulator's compiled loop pays).
* **MPC solve time**: every QP solve (update, warm start, OSQP, bookkeeping: ``solve_point``) of the closed-loop
  run, timed; median, p90, p99, max, the OSQP iterations, and whether p99 fits in half the MPC period.
* **throughput**: simulated seconds per wall second of ``simulate(scenario, controller)`` (best of ``--repeats``,
  after a warm-up run that compiles).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import time

import numpy as np
from numba import njit

import ricsmc
from ricsmc.laws import mpc
from ricsmc.laws._spec import ND
from ricsmc.sim.simulator import execute, make_controller, prepare

LAWS = ("lqg", "plq", "mpc")


def _stats_us(ns: np.ndarray) -> dict[str, float]:
    us = np.asarray(ns, dtype=np.float64) / 1e3
    return {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)), "max_us": float(us.max()),
            "mean_us": float(us.mean()), "n": int(us.size)}  # fmt: skip


def _recorded_inputs(sc: ricsmc.Scenario, name: str) -> tuple:
    """y, r, fb at every period of a closed-loop run (fb rebuilt from the logged inputs: voltage laws)."""
    res = ricsmc.simulate(sc, name, log_every=1)
    n = res.t.size
    fb = np.zeros((n, 2, 3))
    fb[1:, :, 2] = res.u[:-1, :2]
    ctrl = make_controller(sc, name)
    fb[0, :, 2] = prepare(sc, ctrl).fb0[:, 2]
    return res, np.ascontiguousarray(res.y), np.ascontiguousarray(res.ref), fb


@njit
def _loop(step, P, S, ts, Y, R, FB):
    cmd = np.zeros(3)
    diag = np.zeros((2, 4))
    acc = 0.0
    for k in range(Y.shape[0]):
        step(P, S, k * ts, Y[k], R[k], FB[k], cmd, diag)
        acc += cmd[0]
    return acc


def bench_step(sc: ricsmc.Scenario, name: str) -> dict:
    """Per-call step times over a replay of a logged run."""
    _, Y, R, FB = _recorded_inputs(sc, name)
    ctrl = make_controller(sc, name)
    law, P = ctrl.law, ctrl.design.params
    cmd, diag = np.zeros(3), np.zeros((2, ND))
    law.step(P, ctrl.init(), 0.0, Y[0], R[0], FB[0], cmd, diag)  # warm-up: compiles a numba step
    S = ctrl.init()
    times = np.empty(Y.shape[0], dtype=np.int64)
    for k in range(Y.shape[0]):
        t0 = time.perf_counter_ns()
        law.step(P, S, k * sc.Ts, Y[k], R[k], FB[k], cmd, diag)
        times[k] = time.perf_counter_ns() - t0
    out = {"per_call": _stats_us(times)}
    if law.compiled:
        _loop(law.step, P, ctrl.init(), sc.Ts, Y[:10], R[:10], FB[:10])  # compile
        t0 = time.perf_counter_ns()
        _loop(law.step, P, ctrl.init(), sc.Ts, Y, R, FB)
        out["in_loop_mean_us"] = (time.perf_counter_ns() - t0) / 1e3 / Y.shape[0]
    return out


def bench_mpc_solves(sc: ricsmc.Scenario) -> dict:
    """Solve-time distribution of the MPC over one closed-loop run."""
    ctrl = make_controller(sc, "mpc")
    times: list[int] = []
    iters: list[int] = []
    inner = mpc.solve_point

    def timed(P, j, S, r):
        t0 = time.perf_counter_ns()
        out = inner(P, j, S, r)
        times.append(time.perf_counter_ns() - t0)
        iters.append(int(out[1].info.iter))
        return out

    mpc.solve_point = timed
    try:
        res = execute(prepare(sc, ctrl))
    finally:
        mpc.solve_point = inner
    t = np.array(times, dtype=np.float64) / 1e6
    period_ms = ctrl.config.period_multiple * sc.Ts * 1e3
    it = np.array(iters)
    slowest = np.argsort(t)[-5:][::-1]
    return {
        "slowest_ms_iterations": [(float(t[k]), int(it[k])) for k in slowest],
        "solves": int(t.size), "mpc_period_ms": period_ms, "median_ms": float(np.median(t)),
        "p90_ms": float(np.percentile(t, 90)), "p99_ms": float(np.percentile(t, 99)), "max_ms": float(t.max()),
        "fraction_over_half_period": float(np.mean(t > 0.5 * period_ms)),
        "p99_fits_half_period": bool(np.percentile(t, 99) <= 0.5 * period_ms),
        "iterations_median": float(np.median(it)), "iterations_p99": float(np.percentile(it, 99)),
        "iterations_max": int(it.max()), "failed_solves": int(res.law_state[mpc.N_FAIL]),
        "status": res.status,
    }  # fmt: skip


def bench_throughput(sc: ricsmc.Scenario, name: str, repeats: int) -> dict:
    ricsmc.simulate(dataclasses.replace(sc, duration=1.0), name)  # warm-up: compilation, design cache
    walls = []
    res = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = ricsmc.simulate(sc, name, raise_on_failure=False)
        walls.append(time.perf_counter() - t0)
    m = {r["axis"]: r for r in res.metrics}
    return {
        "wall_s_best": min(walls), "rtf_best": sc.duration / min(walls),
        "rtf_median": sc.duration / float(np.median(walls)),
        "status": res.status, "iae": {a: m[a]["iae"] for a in m}, "hf_rms": {a: m[a]["hf_rms"] for a in m},
    }  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper-sim")
    ap.add_argument("--duration", type=float, default=180.0)
    ap.add_argument("--step-duration", type=float, default=60.0, help="simulated s replayed for the step times")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--laws", default=",".join(LAWS))
    ap.add_argument("--json", default="")
    args = ap.parse_args()
    laws = [x for x in args.laws.split(",") if x]
    sc = ricsmc.load_scenario(args.scenario, {"duration": args.duration})
    sc_step = ricsmc.load_scenario(args.scenario, {"duration": args.step_duration})
    out = {
        "scenario": args.scenario, "duration_s": args.duration, "machine": platform.processor() or platform.machine(),
        "nproc": os.cpu_count(), "python": platform.python_version(), "load_before": os.getloadavg(),
        "started": time.strftime("%Y-%m-%d %H:%M:%S"), "laws": {},
    }  # fmt: skip
    for name in laws:
        entry = {"step": bench_step(sc_step, name), "throughput": bench_throughput(sc, name, args.repeats)}
        if name == "mpc":
            entry["solves"] = bench_mpc_solves(sc)
        out["laws"][name] = entry
        print(name, json.dumps(entry, indent=1), flush=True)
    out["load_after"] = os.getloadavg()
    print("load average before", out["load_before"], "after", out["load_after"])
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
