"""Plug-ins found through entry points: a package installed beside ricsmc declares a law (group
``ricsmc.laws``) and a backend (group ``ricsmc.backends``), and ricsmc finds them with no call from the user.

The package is real: a folder with its modules and a ``*.dist-info`` holding ``METADATA`` and
``entry_points.txt``, on ``sys.path``, which is what ``pip install`` leaves in site-packages; the standard
library's ``importlib.metadata`` reads it. Oracles: the registry's contract (the kinds and names appear; a
scenario names the law like a shipped one; a spec names the backend; a broken entry point is reported by a
warning naming it and the shipped ones keep working) and, for the law, the shipped ``open-loop`` law holding
the same inputs, bit for bit.
"""

from __future__ import annotations

import importlib
import sys
import textwrap

import numpy as np
import pytest

from test_architecture import SCRATCH_LAW

BACKEND = '''
from ricsmc.rt.backends import BaseBackend


class Echo(BaseBackend):
    """Spec ``echo``: angles held at 0, inputs recorded."""

    name = "echo"
    spec_syntax = "echo"

    def __init__(self, arg, cfg):
        self.writes = []

    @staticmethod
    def parse_arg(rest, spec):
        return "" if rest == "" else None

    def read(self, k, y):
        y[:] = 0.0

    def write(self, k, u):
        self.writes.append(u.copy())


BACKEND = Echo
'''


@pytest.fixture
def installed(tmp_path, monkeypatch):
    """The package ``ricsmc_demo_plugin`` as pip would leave it, on sys.path; the registries restored after."""
    from ricsmc import laws
    from ricsmc.rt import backends

    pkg = tmp_path / "ricsmc_demo_plugin"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("", encoding="utf-8")
    law = textwrap.dedent(SCRATCH_LAW).replace('"scratch-hold"', '"demo-hold"').replace('("scratch-hold",)',
                                                                                       '("demo-hold",)')  # fmt: skip
    (pkg / "laws.py").write_text(law, encoding="utf-8")
    (pkg / "backends.py").write_text(textwrap.dedent(BACKEND), encoding="utf-8")
    dist = tmp_path / "ricsmc_demo_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: ricsmc-demo-plugin\nVersion: 0.1\n", encoding="utf-8")
    (dist / "entry_points.txt").write_text(
        "[ricsmc.laws]\ndemo-hold = ricsmc_demo_plugin.laws\nbroken-law = ricsmc_demo_plugin.nowhere\n\n"
        "[ricsmc.backends]\necho = ricsmc_demo_plugin.backends\n", encoding="utf-8")  # fmt: skip
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    for mod, names in ((laws, ("_MODULES", "_CACHE")), (backends, ("_REGISTRY",))):
        for n in names:
            monkeypatch.setattr(mod, n, dict(getattr(mod, n)))
        monkeypatch.setattr(mod, "_DISCOVERED", False)
    yield tmp_path
    for m in [m for m in sys.modules if m.startswith("ricsmc_demo_plugin")]:
        del sys.modules[m]


def test_an_installed_law_is_found_and_runs_like_the_shipped_law_of_the_same_input(installed) -> None:
    from ricsmc import laws, load_scenario, simulate

    with pytest.warns(UserWarning, match=r"entry point broken-law = 'ricsmc_demo_plugin.nowhere'"):
        kinds = laws.law_kinds()
    assert "demo-hold" in kinds and "broken-law" not in kinds and "ric-ismc" in kinds
    sc = load_scenario("nominal", {"duration": 1.0, "controllers": {"h": {"kind": "demo-hold"}}})
    mine = simulate(sc, "h")
    u0 = [float(v) for v in mine.u[0]]
    ref = load_scenario("nominal", {"duration": 1.0, "controllers": {"ol": {
        "kind": "open-loop", "times": [0.0], "u1": [u0[0]], "u2": [u0[1]], "u3": [u0[2]]}}})  # fmt: skip
    theirs = simulate(ref, "ol")
    assert np.array_equal(mine.x, theirs.x) and np.array_equal(mine.u, theirs.u)


def test_an_installed_law_is_found_when_a_scenario_names_it_first(installed) -> None:
    from ricsmc import load_scenario

    with pytest.warns(UserWarning, match="broken-law"):
        sc = load_scenario("nominal", {"controllers": {"h": {"kind": "demo-hold"}}})
    assert sc.controller_config("h").kind == "demo-hold"


def test_an_installed_backend_is_found_by_its_spec(installed) -> None:
    from ricsmc.rt.backends import backend_names, open_spec, parse_spec

    assert parse_spec("echo") == ("echo", "")
    assert "echo" in backend_names()
    be = open_spec("echo", None)
    y = np.ones(2)
    be.read(0, y)
    be.write(0, np.array([0.1, 0.2, 0.0]))
    assert np.array_equal(y, [0.0, 0.0]) and len(be.writes) == 1
    with pytest.raises(ValueError, match=r"--backend must be one of .*echo"):
        parse_spec("echo:x")
