"""Real-time loop timing: wake latency, compute and I/O per period, overruns; MF624 register access cost.

Usage::

    python benchmarks/bench_realtime.py [--duration 60] [--law-duration 10] [--skip-udp] [--json out.json]

Runs, at Ts = 1 ms (scenario ``nominal``, controller ``ric-ismc-retuned``, watchdog at 1000 periods so that a
stall is measured rather than stopped):

* ``twin`` and ``udp`` (a ``ricsmc twin-server`` process, no faults), each with the real-time scheduling the
  process can get (``realtime.scheduling = auto``: SCHED_FIFO, mlockall, pinning) and without (``off``);
* every shipped controller preset on ``twin`` with scheduling, for its compute time per period;
* the emulated MF624's register access: a 32-bit counter read and a 16-bit DAC write through the ctypes
  registers, and a whole backend ``read`` and ``write``.

Wake latency = the time the loop resumed minus its deadline; compute = law + checks + actuator stage; I/O =
backend read + write. The load average is recorded with every run (the machine has 2 cores and is shared).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

from ricsmc import load_scenario
from ricsmc.rt import run_realtime

TARGET_P99_US = 50.0


def _run(backend: str, scheduling: str, duration: float, controller: str = "ric-ismc-retuned") -> dict:
    sc = load_scenario("nominal", {"duration": duration, "realtime": {
        "scheduling": scheduling, "watchdog_periods": 1000.0, "safe_ramp_s": 0.0}})  # fmt: skip
    load0 = os.getloadavg()
    res = run_realtime(sc, backend, controller)
    info = res.realtime
    tm = info["timing"]
    us = {k: {q: v / 1e3 for q, v in tm[k].items()} for k in ("wake_latency_ns", "compute_ns", "io_ns")}
    return {
        "backend": backend.split(":")[0], "scheduling": scheduling, "controller": controller, "duration_s": duration,
        "granted": info["scheduling"], "periods": tm["law_periods"], "overruns": tm["overruns"],
        "skipped": tm["skipped_periods"], "wake_us": us["wake_latency_ns"], "compute_us": us["compute_ns"],
        "io_us": us["io_ns"], "load_before": load0, "load_after": os.getloadavg(),
        "allocated_blocks_growth": info["allocated_blocks_growth"], "stop_kind": info["stop_kind"],
        "log_rows_dropped": info["log_rows_dropped"],
    }  # fmt: skip


def _server() -> tuple[subprocess.Popen, int]:
    proc = subprocess.Popen([sys.executable, "-m", "ricsmc", "twin-server", "nominal", "--port", "0"],
                            stdout=subprocess.PIPE, text=True)  # fmt: skip
    return proc, int(proc.stdout.readline().rsplit(":", 1)[1])


def _registers(n: int = 200_000) -> dict:
    from ricsmc.rt.backends.mf624 import Mf624Backend
    from ricsmc.rt.emulator import EmulatedMF624
    from ricsmc.rt.timing import SimClock

    folder = "/dev/shm" if os.access("/dev/shm", os.W_OK) else None
    with tempfile.TemporaryDirectory(dir=folder) as d, EmulatedMF624(d) as emu:
        sc = load_scenario("nominal", {"realtime": {"mf624": {"sysfs_root": emu.sysfs_root}}})
        be = Mf624Backend(emu.device, sc.realtime)
        be.open(None, SimClock())
        card = be.card
        irc, da = card.irc[0], card.da[0]
        t = time.perf_counter_ns()
        for _ in range(n):
            v = irc.value  # noqa: F841 (the load is what is timed)
        t_read = (time.perf_counter_ns() - t) / n
        t = time.perf_counter_ns()
        for i in range(n):
            da.value = i & 0x3FFF
        t_write = (time.perf_counter_ns() - t) / n
        y, u = np.zeros(2), np.array([0.3, 0.1, 0.0])
        m = n // 10
        t = time.perf_counter_ns()
        for k in range(m):
            be.read(k, y)
        t_bread = (time.perf_counter_ns() - t) / m
        t = time.perf_counter_ns()
        for k in range(m):
            be.write(k, u)
        t_bwrite = (time.perf_counter_ns() - t) / m
        del card, irc, da
        be.close()
    return {"irc_read_ns": t_read, "dac_write_ns": t_write, "backend_read_ns": t_bread, "backend_write_ns": t_bwrite}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=60.0)
    p.add_argument("--law-duration", type=float, default=10.0)
    p.add_argument("--skip-udp", action="store_true")
    p.add_argument("--json", default="")
    a = p.parse_args()
    out: dict = {"python": platform.python_version(), "cpus": os.cpu_count(), "kernel": platform.release(),
                 "runs": [], "laws": []}  # fmt: skip
    _run("twin", "auto", 1.0)  # compile / warm everything once
    for sched in ("auto", "off"):
        out["runs"].append(_run("twin", sched, a.duration))
        print(json.dumps(out["runs"][-1]), flush=True)
    if not a.skip_udp:
        for sched in ("auto", "off"):
            proc, port = _server()
            try:
                out["runs"].append(_run(f"udp://127.0.0.1:{port}", sched, a.duration))
            finally:
                proc.terminate()
                proc.wait(30)
            print(json.dumps(out["runs"][-1]), flush=True)
    for ctrl in ("ric-ismc", "ric-ismc-retuned", "ric-ismc-aware", "dob-smc", "dob-smc-retuned", "open-loop"):
        r = _run("twin", "auto", a.law_duration, ctrl)
        out["laws"].append({k: r[k] for k in ("controller", "compute_us", "overruns", "load_before", "stop_kind")})
        print(json.dumps(out["laws"][-1]), flush=True)
    out["mf624_emulated"] = _registers()
    print(json.dumps(out["mf624_emulated"]), flush=True)
    for r in out["runs"]:
        r["p99_target_met"] = r["wake_us"]["p99"] <= TARGET_P99_US
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
