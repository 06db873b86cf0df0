"""Every hand-picked mutant of ``tools/mutate.py`` still applies to the source it names.

A mutant whose original text no longer occurs (the code was refactored under it) is not run against the suite
at all: it is a test that cannot fail. Oracle: the source files themselves; each mutant's ``old`` text must occur
exactly once in its file (the rule ``tools/mutate.py`` applies), and its ``new`` text must differ.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import mutate  # noqa: E402

SRC = ROOT / "src" / "ricsmc"


@pytest.mark.parametrize("m", mutate.MUTATIONS, ids=[m.name for m in mutate.MUTATIONS])
def test_mutant_applies_exactly_once(m: mutate.Mutation) -> None:
    path = SRC / m.path
    assert path.is_file(), f"{m.name}: {m.path} does not exist"
    assert m.old != m.new, f"{m.name}: the mutant changes nothing"
    n = path.read_text(encoding="utf-8").count(m.old)
    assert n == 1, f"{m.name}: its original text occurs {n} times in {m.path} (expected once): refresh the mutant"
