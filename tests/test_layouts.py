"""Named layouts: the kernel parameter records are filled by field name, and law columns are numbered by
position in one statement.

Oracles: the parameter records themselves (every kernel field that is a parameter equals the record's
same-named value, on a record whose values are all distinct, so a value put in the wrong field cannot match by
chance); the documented derivations of the derived fields (1/T, the stop angles in the kernel frame); a
kernel record declared with two fields swapped, which packing by name still fills correctly; the laws' designs,
whose parameter and state arrays have the widths their layouts declare.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np
import pytest

from ricsmc.laws import all_laws
from ricsmc.plants import get_profile, profile_names
from ricsmc.plants._profile import pack_by_name


def _distinct(rec):
    """The record with every float parameter moved by its own factor or offset (all values distinct)."""
    kw, k = {}, 0
    for f in dataclasses.fields(rec):
        v = getattr(rec, f.name)
        if isinstance(v, float) and not f.name.endswith("_deg"):
            k += 1
            kw[f.name] = v * (1.0 + 0.013 * k) if v != 0.0 else 1e-3 * k
    return dataclasses.replace(rec, **kw)


@pytest.mark.parametrize("name", profile_names())
def test_kernel_record_holds_each_parameter_under_its_own_name(name: str) -> None:
    prof = get_profile(name)
    rec = _distinct(prof.params_type())
    kp = prof.pack(rec)
    direct = [f for f in kp._fields if hasattr(rec, f)]
    assert len(direct) >= 20
    for f in direct:
        assert getattr(kp, f) == float(getattr(rec, f)), f
    vals = [float(getattr(rec, f)) for f in direct]
    assert len(set(vals)) == len(vals)  # distinct: a value in the wrong field could not pass unseen
    for f in kp._fields:  # derived fields: the documented formulas
        if f.startswith("inv_"):
            assert getattr(kp, f) == 1.0 / getattr(rec, f[4:]), f
    off = math.pi / 2 if name == "ce150" else 0.0  # CE 150 kernel: psi from the downward vertical
    assert kp.psi_lo == math.radians(rec.psi_min_deg) + off and kp.psi_hi == math.radians(rec.psi_max_deg) + off
    assert kp.phi_lo == math.radians(rec.phi_min_deg) and kp.phi_hi == math.radians(rec.phi_max_deg)


def test_packing_by_name_survives_a_reordered_declaration_and_refuses_unknown_fields() -> None:
    class Rec(NamedTuple):
        a: float
        b: float
        c: float

    class Swapped(NamedTuple):  # the same fields, b and c swapped in the declaration
        a: float
        c: float
        b: float

    params = type("P", (), {"a": 1.0, "b": 2.0})()
    r, s = pack_by_name(Rec, params, {"c": 3.0}), pack_by_name(Swapped, params, {"c": 3.0})
    assert (r.a, r.b, r.c) == (s.a, s.b, s.c) == (1.0, 2.0, 3.0)
    assert tuple(s) == (1.0, 3.0, 2.0)  # the order is the declaration's
    with pytest.raises(ValueError, match=r"derived values \['d'\] are not fields"):
        pack_by_name(Rec, params, {"c": 3.0, "d": 4.0})
    with pytest.raises(ValueError, match=r"fields \['c'\] are neither derived nor parameters"):
        pack_by_name(Rec, params, {})


def test_every_law_designs_arrays_as_wide_as_its_layout() -> None:
    import importlib

    from ricsmc.scenario import load_scenario
    from ricsmc.sim.simulator import make_controller

    sc = load_scenario("nominal")
    checked = 0
    for law in all_laws():
        mod = importlib.import_module(law.module)
        names = [n for n, _ in sc.controllers if sc.controller_config(n).kind == law.kind]
        if not names or not hasattr(mod, "NP") or not isinstance(mod.NP, int):
            continue
        ctrl = make_controller(sc, names[0])
        P = np.asarray(ctrl.design.params)
        assert P.shape[-1] == mod.NP, law.kind
        if hasattr(mod, "NS") and isinstance(mod.NS, int):
            assert np.asarray(ctrl.design.state0).shape[-1] == mod.NS, law.kind
        checked += 1
    assert checked >= 5
