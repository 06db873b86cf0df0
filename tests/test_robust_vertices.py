"""The default controller at the vertices of the ±30 % box (issue 14), judged by its robust invariants.

Oracle: issue 14's structural targets, which are physical facts of a working sliding-mode loop, not recorded
results: on every vertex tested, no mechanical stop contact, the run finishes ``ok``, and sigma of each axis
stays within its boundary layer (the invariant set the sizing rule makes |sigma| <= Phi) for >= 98 % of the
time outside 2 s after each step. The vertices are the box's corners where the median-tuned preset failed
(light bodies with fast motors: a high-gain limit cycle), the slow-motor heavy corners, and mixed ones. A law
broken on purpose (the motor model dropped from the inversion, the integrator never frozen, a compensation sign
flipped: tools/mutate.py, docs/testing.md) fails here.
"""

from __future__ import annotations

import pytest

from ricsmc import load_scenario, simulate

PARAMS = ("a_psi", "B_psi", "a_phi", "B_phi", "T1", "T2", "K")
#: signs of (a_psi, B_psi, a_phi, B_phi, T1, T2, K)
VERTICES = ("-------", "+++++++", "-+-+-+-", "+-+-+-+", "--++--+", "++--++-", "-+++-++", "+---+--")


@pytest.fixture(scope="module")
def vertex_runs():
    """Issue 14's setup (w = 1/1.5 rad/s, wind, quantisation, 0.05 deg noise, noise seed 1) at each vertex:
    the full-rate metrics rows of one simulate() per vertex (the plant given by [uncertainty] mode = given)."""
    out = []
    for v in VERTICES:
        deltas = [0.3 if c == "+" else -0.3 for c in v]
        over = {"seed": 1, "sensor": {"noise_std_deg": 0.05},
                "uncertainty": {"mode": "given", "level": 0.3, "parameters": list(PARAMS), "deltas": deltas},
                "reference": {"psi": {"smoothing": 1 / 1.5, "max_rate_deg_s": 0.0},
                              "phi": {"smoothing": 1 / 1.5, "max_rate_deg_s": 0.0}}}  # fmt: skip
        res = simulate(load_scenario("paper-sim", over), log_every=1000)
        out.append(res)
    return out


def test_the_default_is_the_vertex_tuned_preset():
    """Oracle: issue 14's requirement 7. Every shipped CE 150 tracking scenario defaults to ric-ismc-tuned."""
    for name in ("paper-sim", "paper-ballast", "paper-ballast-robust", "nominal"):
        assert load_scenario(name).controller == "ric-ismc-tuned"


@pytest.mark.parametrize("k", range(len(VERTICES)), ids=VERTICES)
def test_no_stop_contact_and_sigma_in_its_layer_at_the_vertex(vertex_runs, k):
    """Oracle: the structural targets of issue 14 (see the module docstring)."""
    res = vertex_runs[k]
    assert res.controller == "ric-ismc-tuned"
    assert res.status == "ok", res.message
    rows = {m["axis"]: m for m in res.metrics}
    for axis in ("psi", "phi"):
        assert rows[axis]["stop_time"] == 0.0
        assert rows[axis]["sliding_fraction"] >= 0.98, (axis, rows[axis]["sliding_fraction"])
