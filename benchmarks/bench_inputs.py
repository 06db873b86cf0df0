"""Seed-free inputs shared between the runs of an ensemble (issue 15): the runs of one scenario with the sharing
on and off, side by side in one process.

Usage::

    python benchmarks/bench_inputs.py [--scenario paper-sim] [--duration 60] [--runs 8] [--repeats 5]
                                      [--json results_inputs.json]

Each repeat runs ``--runs`` seeds as a plain loop of ``execute(prepare(sc, None, seed, log_every=n))`` (what an
ensemble worker does per run) once with ``INPUT_CACHE_BYTES = 0`` (every run builds its references and stage
torques) and once with the default (the first run builds them, the others read them), alternated; CPU time
per run and ns per period, min and median over the repeats, the load average before and after. The first
run of the shared loop pays for building, as in an ensemble's first chunk, so it is included.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import ricsmc
from ricsmc.scenario import load_scenario
from ricsmc.sim import simulator as S


def loop(sc, seeds: list[int], share: bool) -> float:
    """CPU seconds of the runs of ``seeds``, inputs shared or not."""
    S._INPUTS.clear()
    S.INPUT_CACHE_BYTES = (256 << 20) if share else 0
    t0 = time.process_time()
    for seed in seeds:
        S.execute(S.prepare(sc, None, seed, log_every=sc.n_periods))
    return time.process_time() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="paper-sim")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", default="")
    a = ap.parse_args()
    sc = load_scenario(a.scenario, {"duration": a.duration})
    seeds = list(range(1, a.runs + 1))
    loop(sc, seeds[:1], True)  # compile and warm
    load0 = os.getloadavg()
    own, shared = [], []
    for _ in range(a.repeats):
        own.append(loop(sc, seeds, False))
        shared.append(loop(sc, seeds, True))
    load1 = os.getloadavg()
    n = sc.n_periods * a.runs
    rows = {}
    for name, xs in (("own inputs (INPUT_CACHE_BYTES = 0)", own), ("shared inputs", shared)):
        rows[name] = {
            "cpu_s_min": min(xs),
            "cpu_s_median": statistics.median(xs),
            "ns_per_period_min": min(xs) / n * 1e9,
            "ns_per_period_median": statistics.median(xs) / n * 1e9,
        }
        print(
            f"{name:36s} min {min(xs):7.3f} s  median {statistics.median(xs):7.3f} s  "
            f"{min(xs) / n * 1e9:6.0f} / {statistics.median(xs) / n * 1e9:6.0f} ns per period"
        )
    gain = 1.0 - min(shared) / min(own)
    print(f"saved by sharing: {100 * gain:.1f} % of the CPU time (min vs min); load {load0} -> {load1}")
    if a.json:
        doc = {
            "scenario": a.scenario,
            "duration_s": a.duration,
            "runs": a.runs,
            "repeats": a.repeats,
            "periods_per_run": sc.n_periods,
            "rows": rows,
            "saved_fraction_min": gain,
            "load_before": load0,
            "load_after": load1,
            "ricsmc": ricsmc.__version__,
        }
        with open(a.json, "w", encoding="utf-8") as f:
            json.dump(doc, f, indent=2)


if __name__ == "__main__":
    main()
