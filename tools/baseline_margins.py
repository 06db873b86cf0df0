"""Print the small-signal loop margins of the baseline presets as the Markdown tables of docs/baselines.md.

For each preset (``pid``, ``dob``, ``fuzzy`` and, for reference, ``ric-ismc-retuned``) and profile, the loops of
:func:`ricsmc.analysis.loop.loop_analysis` (the compiled step, the actuator stage and the twin's linearisation,
nominal plant) at three elevations: CE 150 psi = -45, 0, +45 deg (paper-sim), TRMS -12, 0, +12 deg
(trms-paper-sim). The fuzzy law is linearised at the origin of its rule table (its linear equivalent).
Run: python tools/baseline_margins.py
"""

from __future__ import annotations

import math
import sys

from ricsmc.analysis.loop import loop_analysis
from ricsmc.scenario import load_scenario

CASES = (("paper-sim", (-45.0, 0.0, 45.0)), ("trms-paper-sim", (-12.0, 0.0, 12.0)))
PRESETS = ("pid", "dob", "fuzzy", "ric-ismc-retuned")


def _cell(m: dict[str, float]) -> str:
    gm = m["gain_margin"]
    gm_s = "∞" if math.isinf(gm) else f"{gm:.2f}"
    return f"{m['phase_margin_deg']:.0f}° / {gm_s} / {m['crossover_rad_s']:.1f}"


def main(presets: tuple[str, ...] = PRESETS) -> None:
    for scenario, elevations in CASES:
        sc = load_scenario(scenario)
        print(f"\n{scenario} ({sc.plant.profile}): phase margin / gain margin / crossover [rad/s]\n")
        heads = [f"{a} ψ = {e:+g}°" for a in ("elevation", "azimuth") for e in elevations]
        print("| preset | " + " | ".join(heads) + " | stable |")
        print("|---|" + "---|" * (len(heads) + 1))
        for name in presets:
            las = [loop_analysis(sc, name, math.radians(e)) for e in elevations]
            cells = [_cell(la.margins[i]) for i in range(2) for la in las]
            print(f"| `{name}` | " + " | ".join(cells) + f" | {'yes' if all(la.stable for la in las) else 'NO'} |")


if __name__ == "__main__":
    main(tuple(sys.argv[1:]) or PRESETS)
