"""Validate the tuned presets on held-out seeds and check the targets of the working-controller issue.

Runs ``simulate_many`` of paper-sim and paper-ballast-robust (random 30 % uncertainty, wind, quantisation and,
for the ballast test, encoder noise) on seeds 1000..1000+N-1 for the tuned and the retuned presets, writes the
ensemble tables (Parquet) to ``--out`` and prints the table and the paired comparisons of docs/validation.md.

Usage: python tools/validate_tuned.py [--seeds 200] [--workers 2] [--out out/validation]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from ricsmc import load_scenario, simulate_many
from ricsmc.report.verdicts import compare_paired
from ricsmc.sim.ensemble_result import EnsembleResult

SCENARIOS = ("paper-sim", "paper-ballast-robust")
CONTROLLERS = ("ric-ismc-tuned", "dob-smc-tuned", "ric-ismc-retuned", "dob-smc-retuned")
HEADER = (
    "| controller | axis | median IAE [rad s] | p95 IAE | median max\\|e\\| [deg] | median hf_rms [mMU] "
    "| median sliding fraction | seeds with stop contact | seeds settled < 1 deg | status ok |"
)
PAIRED = (
    "Paired comparisons, tuned RIC-ISMC vs tuned DOB-SMC (median difference RIC - DOB, 95 % bootstrap, "
    "margin 5 % of the DOB median):\n"
)


def run(out: Path, n: int, workers: int) -> dict[tuple[str, str], EnsembleResult]:
    res = {}
    for s in SCENARIOS:
        sc = load_scenario(s)
        for c in CONTROLLERS:
            path = out / f"{s}__{c}.parquet"
            if path.is_file():
                res[(s, c)] = EnsembleResult.read_parquet(path)
                continue
            e = simulate_many(sc, c, seeds=list(range(1000, 1000 + n)), workers=workers, uncertainty="random")
            e.to_parquet(path)
            res[(s, c)] = e
    return res


def report(res: dict[tuple[str, str], EnsembleResult]) -> str:
    lines = []
    for s in SCENARIOS:
        lines.append(f"### {s}\n")
        lines.append(HEADER)
        lines.append("|---|---|---|---|---|---|---|---|---|---|")
        for c in CONTROLLERS:
            e = res[(s, c)]
            stop = float(np.mean(e.column("stop_time", "psi") > 0))
            for ax in ("psi", "phi"):
                ss = e.column("ss_error", ax)
                iae = e.column("iae", ax)
                cells = [
                    c, ax, f"{np.nanmedian(iae):.3f}", f"{np.nanpercentile(iae, 95):.3f}",
                    f"{math.degrees(np.nanmedian(e.column('max_abs_error', ax))):.2f}",
                    f"{1e3 * np.nanmedian(e.column('hf_rms', ax)):.2f}",
                    f"{np.nanmedian(e.column('sliding_fraction', ax)):.3f}", f"{100 * stop:.1f} %",
                    f"{100 * np.mean(ss <= math.radians(1.0)):.1f} %", f"{100 * np.mean(e.statuses == 'ok'):.1f} %",
                ]  # fmt: skip
                lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
        lines.append(PAIRED)
        keys = ["iae", "max_abs_error", "hf_rms"] + (
            ["after_ballast.iae", "after_ballast.max_abs_error"] if s == "paper-ballast-robust" else []
        )
        for ax in ("psi", "phi"):
            for k in keys:
                cmp = compare_paired(res[(s, "ric-ismc-tuned")].column(k, ax), res[(s, "dob-smc-tuned")].column(k, ax))
                lines.append(f"- {ax} {k}: **{cmp.verdict}** — {cmp.text()}")
        lines.append("")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("out/validation"))
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    print(report(run(a.out, a.seeds, a.workers)))


if __name__ == "__main__":
    main()
