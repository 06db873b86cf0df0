"""Cold start of the package and the CLI (issue 15): CPU time of fresh processes, side by side.

Usage::

    .venv/bin/python benchmarks/bench_cold_start.py [--repeats 7] [--src OTHER/src ...] [--out results_cold_start.json]

Each case is a new Python process (``PYTHONPATH`` at a ``src`` folder, so two checkouts, e.g. before and after
a change, are measured in one run, interleaved): ``python -c pass`` (the interpreter alone, the plain
reference), ``import ricsmc``, ``ricsmc --version`` and the one-line error of ``ricsmc run nosuch``. The time
is the child's user + system CPU time (``os.wait4``), which the load of a shared machine disturbs far less
than wall time; min and median over the repeats, with the load average. Target of issue 15: 0.5 s of CPU for
``--version`` and for the unknown-scenario error.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = {
    "python -c pass": ["-c", "pass"],
    "import ricsmc": ["-c", "import ricsmc"],
    "ricsmc --version": ["-m", "ricsmc", "--version"],
    "ricsmc run nosuch (error)": ["-m", "ricsmc", "run", "nosuch"],
}


def cpu_of(args: list[str], src: Path) -> float:
    """User + system CPU seconds of one fresh ``python ARGS`` with ``PYTHONPATH=src``."""
    env = dict(os.environ, PYTHONPATH=str(src))
    proc = subprocess.Popen([sys.executable, *args], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, _, ru = os.wait4(proc.pid, 0)
    return ru.ru_utime + ru.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--src", type=Path, nargs="*", default=[], help="other src folders to measure beside this one")
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args()
    srcs = [ROOT / "src", *a.src]
    load0 = os.getloadavg()
    times: dict[str, dict[str, list[float]]] = {str(s): {c: [] for c in CASES} for s in srcs}
    for _ in range(a.repeats):
        for case, args in CASES.items():
            for s in srcs:  # interleaved, so that a change of load hits every source alike
                times[str(s)][case].append(cpu_of(args, s))
    load1 = os.getloadavg()
    result = {"date": time.strftime("%Y-%m-%d %H:%M"), "repeats": a.repeats, "load_before": load0,
              "load_after": load1, "cpu_s": {}}  # fmt: skip
    print(f"CPU time [s], min / median of {a.repeats}; load {load0[0]:.2f} -> {load1[0]:.2f}")
    for s in srcs:
        print(f"  {s}")
        result["cpu_s"][str(s)] = {}
        for case in CASES:
            v = times[str(s)][case]
            result["cpu_s"][str(s)][case] = {"min": min(v), "median": statistics.median(v)}
            print(f"    {case:28s} {min(v):6.3f} / {statistics.median(v):6.3f}")
    if a.out:
        a.out.write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
