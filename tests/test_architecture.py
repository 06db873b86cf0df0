"""The architecture holds: one-way imports (import-linter contracts in pyproject.toml) and laws added from outside.

Oracles:
* the contracts themselves, checked by import-linter (a second program, reading every import, also those inside
  functions) on the installed package;
* a broken copy: the same package with one upward import added to a scratch module, which the same contracts
  must reject with the layer named (a contract that cannot fail would pass it);
* a law written outside the package: a constant-voltage law in a scratch module registered with
  :func:`ricsmc.laws.register_law` must give, bit for bit, the run of the shipped ``open-loop`` law holding the
  same voltages (two implementations of one input); in an ensemble, the worker processes (which register it
  again) give the runs of this process.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import ricsmc

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")
pytestmark = pytest.mark.skipif(
    not LINT.is_file(), reason="import-linter is a dev dependency (pip install -e '.[dev]')"
)


def _lint(src: Path) -> subprocess.CompletedProcess[str]:
    import os

    env = {**os.environ, "PYTHONPATH": str(src)}
    return subprocess.run([str(LINT), "--config", str(ROOT / "pyproject.toml"), "--no-cache"], cwd=src,
                          capture_output=True, text=True, env=env, timeout=300)  # fmt: skip


def test_the_package_keeps_its_import_contracts() -> None:
    out = _lint(Path(ricsmc.__file__).resolve().parents[1])
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert "0 broken" in out.stdout


@pytest.mark.parametrize(
    ("where", "line", "expected"),
    [
        ("io/_upward.py", "from ..sim import simulator  # noqa\n", "ricsmc.io is not allowed to import ricsmc.sim"),
        ("report/_upward.py", "def f():\n    from ..sim.simulator import simulate  # noqa\n",
         "ricsmc.report is not allowed to import ricsmc.sim.simulator"),
        ("scenario_extra.py", "from .rt import loop  # noqa\n", None),  # a module outside every layer: allowed
        ("plants/_upward.py", "from ..laws import get_law  # noqa\n",
         "ricsmc.plants is not allowed to import ricsmc.laws"),
    ],
)  # fmt: skip
def test_an_upward_import_breaks_a_contract(tmp_path: Path, where: str, line: str, expected: str | None) -> None:
    pkg = tmp_path / "ricsmc"
    shutil.copytree(Path(ricsmc.__file__).resolve().parent, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    (pkg / where).write_text(line, encoding="utf-8")
    out = _lint(tmp_path)
    if expected is None:
        assert out.returncode == 0, out.stdout[-2000:]
    else:
        assert out.returncode != 0 and expected in out.stdout, out.stdout[-3000:]


SCRATCH_LAW = '''
"""A law from outside ricsmc: hold the start inputs (the trim voltages of a run that starts in equilibrium)."""
from dataclasses import dataclass

import numpy as np
from numba import njit

from ricsmc._config import param
from ricsmc.actuator import ActuatorDesign
from ricsmc.laws import Design, Law


@dataclass(frozen=True)
class HoldConfig:
    kind: str = param("scratch-hold", doc="control law", choices=("scratch-hold",))
    scale: float = param(1.0, "", 0.0, 2.0, "factor on the held inputs")


def design(cfg, model, ts, path="controllers"):
    return Design(np.array([cfg.scale * u for u in model.u0]), np.zeros(1), ActuatorDesign("voltage"))


@njit
def step(P, S, t, y, r, fb, cmd, diag):
    cmd[0] = P[0]
    cmd[1] = P[1]
    cmd[2] = P[2]
    for i in range(diag.shape[0]):
        for c in range(diag.shape[1]):
            diag[i, c] = np.nan


LAW = Law(kind="scratch-hold", summary="hold the start inputs", config=HoldConfig, design=design, step=step,
          compiled=True, module=__name__, feedback=False)
'''


def test_a_law_registered_from_outside_runs_like_the_shipped_law_of_the_same_input(tmp_path, monkeypatch) -> None:
    from ricsmc import laws, load_scenario, simulate, simulate_many

    (tmp_path / "scratch_hold_law.py").write_text(textwrap.dedent(SCRATCH_LAW), encoding="utf-8")
    dup = SCRATCH_LAW.replace('"scratch-hold"', '"open-loop"').replace('("scratch-hold",)', '("open-loop",)')
    (tmp_path / "scratch_dup_law.py").write_text(textwrap.dedent(dup), encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(laws, "_MODULES", dict(laws._MODULES))  # the registry is restored after the test
    monkeypatch.setattr(laws, "_CACHE", dict(laws._CACHE))
    with pytest.raises(ricsmc.ConfigError, match="must be importable"):
        laws.register_law("no_such_module_here")
    with pytest.raises(ricsmc.ConfigError, match="kind 'open-loop' is shipped"):
        laws.register_law("scratch_dup_law")
    with pytest.raises(ricsmc.ConfigError, match="kind 'scratch-hold', expected 'other'"):
        laws.register_law("scratch_hold_law", "other")
    law = laws.register_law("scratch_hold_law", "scratch-hold")
    assert law is laws.get_law("scratch-hold") and "scratch-hold" in laws.law_kinds()
    assert laws.registrations() == (("scratch-hold", "scratch_hold_law"),)

    short = {"duration": 2.0}
    sc = load_scenario("nominal", {**short, "controllers": {"hold": {"kind": "scratch-hold"}}})
    mine = simulate(sc, "hold")
    u0 = [float(v) for v in mine.u[0]]
    ref = load_scenario("nominal", {**short, "controllers": {"ol": {
        "kind": "open-loop", "times": [0.0], "u1": [u0[0]], "u2": [u0[1]], "u3": [u0[2]]}}})  # fmt: skip
    theirs = simulate(ref, "ol")
    assert mine.status == theirs.status == "ok" and mine.t.size == sc.n_periods
    assert np.array_equal(mine.x, theirs.x) and np.array_equal(mine.u, theirs.u) and np.array_equal(mine.y, theirs.y)
    assert np.all(mine.u == mine.u[0])  # held: the law's own definition

    ens = simulate_many(sc, "hold", seeds=[1, 2], workers=2, uncertainty="random")  # workers register it again
    assert bool(np.all(ens.finished)), ens.failures()
    for i, seed in enumerate(ens.seeds):  # the worker processes ran what this process runs
        one = simulate(ens.scenario, "hold", seed=int(seed))
        by_axis = {row["axis"]: row["iae"] for row in one.metrics}
        assert ens.column("iae", "psi")[i] == by_axis["psi"] and ens.column("iae", "phi")[i] == by_axis["phi"]


def _profile_literals(path: Path, names: set[str]) -> list[str]:
    import ast

    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [f"{path.name}:{n.lineno} {n.value!r}" for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and n.value in names]  # fmt: skip


def test_no_module_outside_plants_names_a_profile(tmp_path: Path) -> None:
    """Oracle: the syntax tree of every source file. A profile's name appears as a string only inside
    ``ricsmc/plants/`` (its module, the registry and ``DEFAULT_PROFILE``); everything else asks the registry or
    the profile record. A literal planted in a copy of a module is found (the check can fail)."""
    from ricsmc.plants import profile_names

    names = set(profile_names())
    pkg = Path(ricsmc.__file__).resolve().parent
    found = [hit for p in sorted(pkg.rglob("*.py")) if "plants" not in p.relative_to(pkg).parts
             for hit in _profile_literals(p, names)]  # fmt: skip
    assert found == [], found
    planted = tmp_path / "planted.py"
    planted.write_text('PROFILE = "ce150"\n', encoding="utf-8")
    assert _profile_literals(planted, names) == ["planted.py:1 'ce150'"]


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda s: s.replace('LAW = Law(kind="scratch-hold"', 'LAW = Law(kind=7'), "kind must be a non-empty string"),
        (lambda s: s.replace('LAW = Law(kind="scratch-hold"', 'LAW = Law(kind="other"'),
         "field 'kind' defaults to 'other'"),
        (lambda s: s.replace("@njit\ndef step", "def step"), "compiled is True but its step is not a numba function"),
        (lambda s: s.replace('"scratch-hold"', '"pid"').replace('("scratch-hold",)', '("pid",)'),
         "kind 'pid' is shipped"),
        (lambda s: s + "\nraise RuntimeError('broken plug-in')\n", "RuntimeError: broken plug-in"),
    ],
)  # fmt: skip
def test_register_law_refuses_a_law_that_would_break_other_runs(tmp_path, monkeypatch, edit, message) -> None:
    """Oracle: the registry's contract. A law whose kind is not a string, disagrees with its config record,
    claims a compiled step that is not compiled, takes over a shipped kind (whose presets every scenario
    loads) or fails on import is refused with a ConfigError naming the problem; the registry is unchanged."""
    from ricsmc import laws

    name = f"scratch_bad_law_{sum(map(ord, message))}"  # one module name per case (imports are cached)
    (tmp_path / f"{name}.py").write_text(edit(textwrap.dedent(SCRATCH_LAW)), encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    before = dict(laws._MODULES)
    with pytest.raises(ricsmc.ConfigError, match=message):
        laws.register_law(name)
    assert laws._MODULES == before


def test_bad_backend_registration_is_refused_and_cannot_hide_the_spec_error(monkeypatch) -> None:
    """Oracle: the documented errors. A dotted name that cannot be found is refused at registration; a
    registered backend whose module breaks later is listed as unavailable in the spec error, which stays a
    ConfigError naming the allowed specs."""
    from ricsmc.rt import backends as B

    monkeypatch.setattr(B, "_REGISTRY", dict(B._REGISTRY))
    for bad in ("no.such.module", ""):
        with pytest.raises(ricsmc.ConfigError, match="cannot be found"):
            B.register_backend("ghost", bad)
    B._REGISTRY["ghost"] = "no.such.module"  # as if its module had been removed after registration
    with pytest.raises(ricsmc.ConfigError, match=r"--backend must be one of twin, .*ghost \(unavailable"):
        B.parse_spec("nope")


def test_scenario_and_section_errors_name_their_own_field(tmp_path) -> None:
    """Oracle: each message names what the caller passed: the presets file is not a scenario, a base that
    fails is reported with the file that names it, an unknown profile as a profile."""
    from ricsmc.scenario import load_scenario
    from ricsmc.scenario_files import check_ref
    from ricsmc.studies.paper import section_of

    for f in (check_ref, load_scenario):
        with pytest.raises(ricsmc.ConfigError, match="unknown scenario 'controllers'"):
            f("controllers")
    with pytest.raises(ricsmc.ConfigError, match="^scenario must be a scenario name"):
        load_scenario("")
    bad = tmp_path / "badbase.toml"
    bad.write_text('base = "no-such-base"\n', encoding="utf-8")
    with pytest.raises(ricsmc.ConfigError, match=r"badbase.toml: base: unknown scenario 'no-such-base'"):
        load_scenario(str(bad))
    with pytest.raises(ricsmc.ConfigError, match="^profile must be one of ce150, trms-33-220; got 'nope'"):
        section_of("nope")
    from ricsmc.io.logs import LogReadError, read_log

    for nothing in (None, 5, ""):
        with pytest.raises(LogReadError, match="log path must be a file path"):
            read_log(nothing)  # type: ignore[arg-type]
