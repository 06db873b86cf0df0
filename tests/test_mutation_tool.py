"""The mutation tool of issue 16 (``tools/mutation_score.py``, Cosmic Ray) keeps working.

It runs on one small module (the vertex generator, ``sim/designs.py``) with a few mutants, twice with the same
seed, hence on the same mutants: once with the module's oracle tests and once with a test that never calls the
module. Oracles: the second implementation of the counts (Cosmic Ray's own ``cr-report`` on the session
database agrees with the tool's score), and the definition of a survivor (a test that cannot see the module
kills nothing, so every mutant run must survive there, while the oracle tests kill at least one).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TOOL = ROOT / "tools" / "mutation_score.py"
ORACLES = [f"tests/test_designs.py::{t}" for t in (
    "test_vertex_signs_are_every_sign_pattern_once", "test_lhs_hits_each_stratum_once_per_parameter",
    "test_random_draws_lie_in_the_box_and_repeat_per_seed", "test_design_parameters_defaults_and_errors")]  # fmt: skip
BLIND = ["tests/test_config.py::test_unknown_shipped_scenario_lists_the_shipped_ones"]
N = 4

pytest.importorskip("cosmic_ray", reason="cosmic-ray is a dev dependency (pip install -e '.[dev]')")


def _run(tmp_path: Path, name: str, tests: list[str]) -> tuple[dict, Path]:
    out = tmp_path / name
    cmd = [sys.executable, str(TOOL), "src/ricsmc/sim/designs.py", "--max", str(N), "--seed", "5", "--out",
           str(out), "--tests", *tests]  # fmt: skip
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return json.loads((out / "score.json").read_text())["modules"]["src/ricsmc/sim/designs.py"], out


def _cr_report(db: Path) -> tuple[int, int]:
    exe = shutil.which("cr-report", path=str(Path(sys.executable).parent)) or "cr-report"
    text = subprocess.run([exe, str(db)], capture_output=True, text=True, check=True).stdout
    complete = int(re.search(r"complete: (\d+)", text).group(1))
    m = re.search(r"surviving mutants: (\d+)", text)
    return complete, int(m.group(1)) if m else 0


def test_mutation_tool_scores_a_module_and_cosmic_rays_report_agrees(tmp_path):
    if not Path(ROOT / "tests" / "test_config.py").is_file():
        pytest.skip("the blind test file is gone")
    real, out_real = _run(tmp_path, "real", ORACLES)
    blind, out_blind = _run(tmp_path, "blind", BLIND)
    for s, out in ((real, out_real), (blind, out_blind)):
        assert s["run"] == N
        assert s["killed"] + len(s["survived"]) + s["incompetent"] == s["run"]
        assert _cr_report(out / "session.sqlite") == (s["run"], len(s["survived"]))
        report = (out / "survivors.md").read_text()
        assert report.count("```diff") == len(s["survived"])
        assert s["annotations"] > 0  # designs.py has annotated signatures: their mutants are not run
    assert blind["killed"] == 0 and len(blind["survived"]) == N
    assert real["killed"] >= 1
