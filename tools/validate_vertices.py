"""Issue 14's judgement of the vertex-tuned presets: every vertex, the held-out half, random draws, shipped w.

Usage::

    python tools/validate_vertices.py [--controllers ric-ismc-tuned,dob-smc-tuned,...] [--draws 200]
                                      [--noise-seeds 21..25] [--out out/validation-vertices]

Sets, each judged against issue 14's targets (``ricsmc.report.vertices.targets_for("ce150")``):

* ``vertices``: all 128 vertices of the ±30 % box over (a_psi, B_psi, a_phi, B_phi, T1, T2, K), issue 14's setup
  (paper-sim, w = 1/1.5 rad/s, wind, quantisation, 0.05 deg noise, noise seed 1);
* ``held-out``: the 64 of them that the search of ``tools/robust_search.py`` never saw (its ``TUNE_ROWS`` are the
  others), the same runs;
* ``draws``: ``--draws`` uniform interior draws of the same box (design seed 1) on each of the
  ``--noise-seeds`` (seeds no tuning used; the search used noise seed 11), worst over the noise seeds per draw;
* ``shipped``: all 128 vertices on the shipped paper-sim (w = 1.5 rad/s with its command shaper, no encoder
  noise), judged on stop contact only (target 3 of the issue).

Writes ``summary.md`` (the tables of docs/validation.md) and one vertex map per set and controller.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from ricsmc import load_scenario
from ricsmc.report import vertices as V
from ricsmc.sim.ensemble import simulate_many

sys.path.insert(0, str(Path(__file__).resolve().parent))
from robust_search import TUNE_ROWS  # noqa: E402

ISSUE = {"duration": 180.0, "seed": 1, "sensor": {"noise_std_deg": 0.05}, "uncertainty": {"level": 0.3},
         "reference": {"psi": {"smoothing": 1 / 1.5, "max_rate_deg_s": 0.0},
                       "phi": {"smoothing": 1 / 1.5, "max_rate_deg_s": 0.0}}}  # fmt: skip
METRICS = (("sliding_fraction_psi", "min"), ("sliding_fraction_phi", "min"), ("stop_time", "max"),
           ("hf_rms_psi", "max"), ("hf_rms_phi", "max"), ("iae_psi", "max"), ("iae_phi", "max"))  # fmt: skip


def _seeds(raw: str) -> list[int]:
    if ".." in raw:
        a, b = raw.split("..")
        return list(range(int(a), int(b) + 1))
    return [int(v) for v in raw.split(",")]


def _summary(vmap: V.VertexMap, rows: list[int] | None = None) -> dict:
    """Passing rows, worst and median of each metric over the selected design rows."""
    sel = range(vmap.n_rows) if rows is None else rows
    out = {"rows": len(sel), "pass": sum(vmap.passed[r] for r in sel)}
    for key, how in METRICS:
        vals = np.array([vmap.rows[r][key] for r in sel], dtype=float)
        out[key] = (float(np.nanmin(vals) if how == "min" else np.nanmax(vals)), float(np.nanmedian(vals)))
    out["stops"] = int(sum(vmap.rows[r]["stop_time"] > 0 for r in sel))
    return out


def _line(name: str, ctrl: str, s: dict) -> str:
    cells = [f"{s[k][0]:.4g} / {s[k][1]:.4g}" for k, _ in METRICS]
    return f"| {name} | {ctrl} | {s['pass']} of {s['rows']} | {s['stops']} | " + " | ".join(cells) + " |"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controllers", default="ric-ismc-tuned,dob-smc-tuned")
    ap.add_argument("--draws", type=int, default=200, help="interior draws (0: none)")
    ap.add_argument("--noise-seeds", default="21..25")
    ap.add_argument("--out", type=Path, default=Path("out/validation-vertices"))
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    targets = V.targets_for("ce150")
    held = sorted(set(range(128)) - {int(r) for r in TUNE_ROWS})
    head = ("| set | controller | rows meeting every target | rows with stop contact | "
            + " | ".join(f"{k} worst / median" for k, _ in METRICS) + " |")  # fmt: skip
    lines = [head, "|" + "---|" * (4 + len(METRICS))]
    ships = []
    for ctrl in args.controllers.split(","):
        t0 = time.perf_counter()
        sc = load_scenario("paper-sim", ISSUE)
        ens = simulate_many(sc, ctrl, seeds=[1], workers=args.workers, design="vertices", uncertainty="scenario")
        vmap = V.vertex_map(ens, targets)
        (args.out / f"vertices__{ctrl}.md").write_text(V.render_markdown(vmap), encoding="utf-8")
        lines.append(_line("all 128 vertices", ctrl, _summary(vmap)))
        lines.append(_line("64 held-out vertices", ctrl, _summary(vmap, held)))
        if args.draws > 0:
            ens_d = simulate_many(sc, ctrl, seeds=_seeds(args.noise_seeds), workers=args.workers, design="random",
                                  draws=args.draws, design_parameters=ens.params, uncertainty="scenario")  # fmt: skip
            dmap = V.vertex_map(ens_d, targets)
            (args.out / f"draws__{ctrl}.md").write_text(V.render_markdown(dmap), encoding="utf-8")
            lines.append(_line(f"{args.draws} draws x {len(_seeds(args.noise_seeds))} noise seeds", ctrl,
                               _summary(dmap)))  # fmt: skip
        shipped = load_scenario("paper-sim", {"uncertainty": {"level": 0.3}})
        ens_s = simulate_many(shipped, ctrl, seeds=[shipped.seed], workers=args.workers, design="vertices",
                              uncertainty="scenario")  # fmt: skip
        smap = V.vertex_map(ens_s, targets)
        st = [r["stop_time"] for r in smap.rows]
        ships.append(f"| {ctrl} | {sum(s > 0 for s in st)} of {len(st)} | {max(st):.3g} s | "
                     f"{sum(r['status'] == 'ok' for r in smap.rows)} |")  # fmt: skip
        print(f"{ctrl}: {time.perf_counter() - t0:.0f} s", flush=True)
    text = "\n".join(lines) + "\n\nShipped paper-sim (w = 1.5 rad/s, command shaper), 128 vertices:\n\n"
    text += "| controller | vertices with stop contact | longest contact | status ok |\n|---|---|---|---|\n"
    text += "\n".join(ships) + "\n"
    (args.out / "summary.md").write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
