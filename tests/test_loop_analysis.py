"""The generic loop analysis (ricsmc.analysis.loop) against the analytic loop of law (50). Each test names its
oracle."""

from __future__ import annotations

import math

import pytest

from ricsmc import load_scenario
from ricsmc.analysis.loop import loop_analysis
from ricsmc.plants.ce150 import CE150Params
from ricsmc.synthesis.design import loop_margins


@pytest.fixture(scope="module")
def paper_at_horizontal():
    return loop_analysis(load_scenario("nominal"), "ric-ismc", 0.0)


def test_paper_loops_match_the_analytic_continuous_loop(paper_at_horizontal):
    """Oracle: second implementation. At the horizontal (no gravity stiffness, no gyroscopic coupling at rest)
    the loops decouple, and the discrete loop linearised from the compiled law, actuator stage and twin kernel
    must match design.loop_margins, the continuous loop of (50) written out by hand (a (2 Lambda + lambda1) s F
    + ... with the velocity filter F and the motor double lag): phase margin within 0.5 deg and crossover
    within 1 % (the 1 kHz sampling adds ~0.1 deg of lag at 4 rad/s)."""
    p = CE150Params()
    ref = (loop_margins(p.a_psi, p.B_psi, 0.0, p.T1, 3.5, 0.4, wf=40.0, zf=0.8),
           loop_margins(p.a_phi, p.B_phi, 0.0, p.T2, 5.5, 0.7, wf=40.0, zf=0.8))  # fmt: skip
    for i in range(2):
        got = paper_at_horizontal.margins[i]
        assert got["phase_margin_deg"] == pytest.approx(ref[i]["phase_margin_deg"], abs=0.5)
        assert got["crossover_rad_s"] == pytest.approx(ref[i]["crossover_rad_s"], rel=0.01)


def test_stability_verdicts_agree(paper_at_horizontal):
    """Oracle: the analytic closed loop. loop_margins finds a right-half-plane pole for the paper's gains, so
    the discrete closed loop has an eigenvalue outside the unit circle; the retuned preset's loop is stable in
    both analyses (phase margin > 0)."""
    assert paper_at_horizontal.closed_loop_radius > 1.0 and not paper_at_horizontal.stable
    la = loop_analysis(load_scenario("nominal"), "ric-ismc-retuned", math.radians(20.0))
    assert la.stable and all(m["phase_margin_deg"] > 0 for m in la.margins)


def test_the_operating_point_is_an_equilibrium_of_the_controller(paper_at_horizontal):
    """Oracle: invariant of the bumpless start. Designed at the operating point, one controller step with the
    measured angles at the reference leaves its state unchanged (to rounding)."""
    assert paper_at_horizontal.equilibrium_drift < 1e-12
