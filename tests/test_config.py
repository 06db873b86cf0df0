"""Tests of scenario loading and validation (ricsmc.scenario, ricsmc._config) and of the uncertainty draw.

Each test names its oracle in its docstring: here the oracle is the documented error contract ("a message
naming the field", STYLE.md "Errors are API") or the documented perturbation rule.
"""

from __future__ import annotations

import pytest

from ricsmc import ConfigError
from ricsmc.plants.ce150 import WORST_CASE_SIGNS, CE150Params
from ricsmc.scenario import (
    UncertaintyConfig,
    list_scenarios,
    load_scenario,
    perturb,
    scenario_from_dict,
)  # fmt: skip


def _write(tmp_path, text: str):
    f = tmp_path / "scenario.toml"
    f.write_text(text)
    return f


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[plant]\nfoo = 1\n", r"unknown key 'foo' in plant; allowed keys: .*a_psi"),
        ("Ts = -0.01\n", r"Ts must be in \[1e-05, 0\.1\] s, got -0\.01"),
        ("[plant]\nT1 = 50\n", r"plant\.T1 must be in \[0\.001, 10\] s, got 50"),
        ('duration = "long"\n', r"duration must be a number, got 'long'"),
        ("[sensor]\nquantize = 1\n", r"sensor\.quantize must be true or false"),
        ("substeps = 2.5\n", r"substeps must be an integer"),
        ('[plant]\ninertia_model = "cubic"\n', r"plant\.inertia_model must be one of constant, sin"),
        ("[controllers.ric-ismc]\nfoo = 1\n", r"unknown key 'foo' in controllers\.ric-ismc; allowed keys"),
        ("[controllers.ric-ismc]\nLambda = [3.5]\n", r"controllers\.ric-ismc\.Lambda must have 2 elements"),
        ("[controllers.dob-smc]\nlambda2 = [4.0, -1.0]\n", r"controllers\.dob-smc\.lambda2\[1\] must be in"),
        ("[plant]\nu1_min = 0.7\n", r"plant\.u1_min must be < plant\.u1_max"),
        (
            '[uncertainty]\nparameters = ["a_psi", "mass"]\n',
            r"uncertainty\.parameters: unknown parameter 'mass'",
        ),
        ("Ts = [0.01\n", r"is not valid TOML"),
    ],
)
def test_bad_scenario_file_names_the_field(tmp_path, text, match):
    """Oracle: the error contract: every invalid key or value raises ConfigError naming the dotted field."""
    with pytest.raises(ConfigError, match=match):
        load_scenario(_write(tmp_path, text))


def test_base_scenario_file_overrides_only_what_it_sets(tmp_path):
    """Oracle: documented ``base = "nominal"`` semantics: the shipped scenario, the file's keys merged over."""
    sc = load_scenario(_write(tmp_path, 'base = "nominal"\nduration = 5.0\n[reference.psi]\nsmoothing = 3.0\n'))
    nominal = load_scenario("nominal")
    assert sc.duration == 5.0 and nominal.duration == 60.0
    assert sc.name == "nominal" and sc.Ts == nominal.Ts
    assert sc.reference.psi.smoothing == 3.0
    assert sc.reference.psi.values_deg == nominal.reference.psi.values_deg  # merged, not replaced
    assert sc.controller_names == nominal.controller_names


def test_unknown_shipped_scenario_lists_the_shipped_ones():
    """Oracle: the error contract: an unknown name lists what is shipped."""
    assert "nominal" in list_scenarios()
    with pytest.raises(ConfigError, match=r"unknown scenario 'nope'; shipped scenarios: .*nominal"):
        load_scenario("nope")
    with pytest.raises(ConfigError, match=r"does not exist"):
        load_scenario("/no/such/dir/x.toml")


def test_unknown_controller_name_lists_available():
    """Oracle: the error contract for ``Scenario.controller_config``."""
    sc = scenario_from_dict({})
    with pytest.raises(ConfigError, match=r"unknown controller 'pidd'; available: .*ric-ismc.*dob-smc.*open-loop"):
        sc.controller_config("pidd")


def test_controller_override_is_merged_over_the_preset(tmp_path):
    """Oracle: documented merge of ``[controllers.NAME]`` over ``controllers.toml``: the other keys keep the
    paper values (Lambda = diag(3.5, 5.5), lambda1 = diag(0.4, 0.7), lambda2 = diag(4, 4))."""
    sc = load_scenario(_write(tmp_path, "[controllers.ric-ismc]\nboundary_layer = [0.1, 0.2]\n"))
    cfg = sc.controller_config("ric-ismc")
    assert cfg.boundary_layer == (0.1, 0.2)
    assert (cfg.Lambda, cfg.lambda1, cfg.lambda2) == ((3.5, 5.5), (0.4, 0.7), (4.0, 4.0))


def test_velocity_filter_bound_is_checked_at_build():
    """Oracle: Jury's test on the semi-implicit Euler filter (estimator.py): wf Ts < 2 (sqrt(zf^2 + 1) - zf);
    the error names the field and the bound."""
    from ricsmc.sim.simulator import make_controller

    sc = load_scenario("nominal", {"Ts": 0.05})
    with pytest.raises(ConfigError, match=r"controllers\.ric-ismc\.velocity_cutoff\[0\] \(elevation\) must be <"):
        make_controller(sc, "ric-ismc")


def test_worst_case_uncertainty_uses_documented_signs():
    """Oracle: the documented rule true = nominal (1 + delta), delta = WORST_CASE_SIGNS[p] * level: lighter
    bodies, slower motors, less viscous damping, more Coulomb friction (scenario.py)."""
    nom = CE150Params()
    unc = UncertaintyConfig(mode="worst", level=0.3)
    true, delta = perturb(nom, unc, seed=123)
    assert set(delta) == set(unc.parameters)
    for name in unc.parameters:
        assert getattr(true, name) == pytest.approx(getattr(nom, name) * (1 + 0.3 * WORST_CASE_SIGNS[name]))
    assert true.a_psi == pytest.approx(0.7 * nom.a_psi) and true.a_phi == pytest.approx(0.7 * nom.a_phi)
    assert true.T1 == pytest.approx(1.3 * nom.T1) and true.T2 == pytest.approx(1.3 * nom.T2)
    assert true.B_psi == pytest.approx(0.7 * nom.B_psi) and true.C_psi == pytest.approx(1.3 * nom.C_psi)
    # not in the default set: hover stays feasible
    assert (true.tau_g, true.a1, true.b1) == (nom.tau_g, nom.a1, nom.b1)
    assert perturb(nom, unc, seed=9) == (true, delta)  # the worst case does not depend on the seed


def test_random_uncertainty_is_bounded_and_seeded():
    """Oracle: the documented rule |delta| <= level, uniform and seeded; mode 'none' gives the nominal plant."""
    nom = CE150Params()
    unc = UncertaintyConfig(mode="random", level=0.3)
    true, delta = perturb(nom, unc, seed=1)
    assert all(abs(d) <= 0.3 for d in delta.values()) and len(set(delta.values())) == len(delta)
    for name, d in delta.items():
        assert getattr(true, name) == pytest.approx(getattr(nom, name) * (1 + d))
    assert perturb(nom, unc, seed=1) == (true, delta)
    assert perturb(nom, unc, seed=2)[1] != delta
    assert perturb(nom, UncertaintyConfig(mode="none"), seed=1) == (nom, {})
