"""Tests of the gain search (ricsmc.tune). Each test names its oracle."""

from __future__ import annotations

import numpy as np
import pytest

from ricsmc import ConfigError
from ricsmc.laws import get_law
from ricsmc.tune import TuneSettings, candidate_config, decode, encode, tune


def test_unit_cube_map_is_a_bijection_onto_the_declared_bounds():
    """Oracle: inverse functions. decode(encode(v)) = v inside the bounds; the cube's corners map to the bounds
    (geometrically on a log scale); values outside the bounds are clipped."""
    tun = get_law("ric-ismc-aware").tunable
    lo = np.array([t.lo for t in tun])
    hi = np.array([t.hi for t in tun])
    np.testing.assert_allclose(decode(np.zeros(len(tun)), tun), lo, rtol=1e-12)
    np.testing.assert_allclose(decode(np.ones(len(tun)), tun), hi, rtol=1e-12)
    np.testing.assert_allclose(decode(np.full(len(tun), 0.5), tun), np.sqrt(lo * hi), rtol=1e-12)
    v = np.sqrt(lo * hi) * 1.1
    np.testing.assert_allclose(decode(encode(v, tun), tun), v, rtol=1e-12)
    np.testing.assert_allclose(decode(encode(hi * 10, tun), tun), hi, rtol=1e-12)


def test_candidate_config_sets_only_the_tunable_elements():
    """Oracle: the documented rounding to 4 significant digits, elementwise on the pairs; other keys kept."""
    base = {
        "kind": "dob-smc",
        "Lambda": [1.0, 2.0],
        "lambda2": [0.1, 0.2],
        "boundary_layer": [0.3, 0.4],
        "q_bandwidth": [5.0, 5.0],
        "velocity_cutoff": [40.0, 40.0],
        "lead_tc": [0.05, 0.1],
        "lead_stages": [2, 1],
    }
    tun = get_law("dob-smc").tunable
    cfg = candidate_config(base, tun, [1.234567] * len(tun))
    assert cfg["Lambda"] == [1.235, 1.235] and cfg["lead_stages"] == [2, 1] and base["Lambda"] == [1.0, 2.0]


SMALL = TuneSettings(scenarios=("nominal",), seeds=(0,), budget=4, popsize=2, seed=5, reference=None)


@pytest.fixture(scope="module")
def small_runs():
    over = {"duration": 6.0, "reference": {"psi": {"times": [0.0, 1.0, 30.0]}, "phi": {"times": [0.0, 1.0, 30.0]}}}
    return tune("ric-ismc-aware", SMALL, scenario_overrides=over, workers=1), tune(
        "ric-ismc-aware", SMALL, scenario_overrides=over, workers=1
    )


def test_tuning_is_deterministic_and_never_worse_than_the_start(small_runs):
    """Oracles: determinism (the same settings give the same history) and the documented guarantee (the best of
    all evaluations, the start included); the budget is respected; normalised by itself (reference None) the
    start's cost is 2 axes x (1 + w_hf) plus its non-negative penalties."""
    a, b = small_runs
    assert [h["cost"] for h in a.history] == [h["cost"] for h in b.history]
    assert a.best == b.best
    assert a.cost_best <= a.cost_start
    assert a.cost_start >= 2 * (1 + SMALL.w_hf) - 1e-12
    assert len(a.history) - 1 == SMALL.budget
    assert a.cost_best == min(h["cost"] for h in a.history)
    assert "ric-ismc-aware-tuned" in a.preset_toml("ric-ismc-aware-tuned")


def test_bad_settings_name_the_field():
    with pytest.raises(ConfigError, match=r"tune: budget must be in \[1, 100000\]"):
        tune("ric-ismc-aware", TuneSettings(budget=0))
    with pytest.raises(ConfigError, match="declares no tunable gains"):
        tune("open-loop", TuneSettings(scenarios=("nominal",), seeds=(0,), budget=1))


def test_scenarios_of_two_plant_profiles_are_refused():
    """Oracle: one gain set has one plant's units (MU on the CE 150, V on the TRMS): mixing profiles is a
    ConfigError naming both, before any evaluation."""
    with pytest.raises(ConfigError, match=r"plant profiles ce150, trms-33-220"):
        tune("ric-ismc-tuned", TuneSettings(scenarios=("paper-sim", "trms-paper-sim"), seeds=(0,), budget=2))


def test_cli_seed_ranges_are_bounded():
    """Oracle: the documented range of --seeds (1..100000 seeds): a huge range is one line, exit 2 (it used to
    build the whole range in memory first)."""
    from typer.testing import CliRunner

    from ricsmc.cli import app

    res = CliRunner().invoke(app, ["tune", "ric-ismc-tuned", "--seeds", "0..100000000000"])
    assert res.exit_code == 2 and "allowed 1..100000" in res.output
