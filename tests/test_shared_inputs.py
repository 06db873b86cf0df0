"""Seed-free inputs shared between the runs of one scenario in a process (issue 15).

Oracle: the same runs with the sharing off (``INPUT_CACHE_BYTES = 0``), bit for bit: states, inputs, angles,
references and metrics. Covered paths: every chunk read from the store; a store too small for the whole run,
so that a run reads its first chunk from the store and must then catch its reference streams up (their
prefilter state) before computing the next; a different chunking; another scenario replacing the store.
"""

from __future__ import annotations

import numpy as np
import pytest

from ricsmc.scenario import load_scenario
from ricsmc.sim import simulator as S


def _run(sc, seed: int, chunk: int | None = None):
    r = S.execute(S.prepare(sc, None, seed), chunk_periods=chunk)
    return r.x, r.u, r.y, r.ref, [m["iae"] for m in r.metrics]


def _same(a, b) -> bool:
    return all(np.array_equal(p, q, equal_nan=True) for p, q in zip(a[:4], b[:4], strict=True)) and a[4] == b[4]


@pytest.fixture
def fresh(monkeypatch):
    monkeypatch.setattr(S, "_INPUTS", {})
    return monkeypatch


def test_runs_reading_shared_inputs_equal_runs_computing_their_own(fresh) -> None:
    steps = {"kind": "steps", "times": [0.0, 0.3], "values_deg": [0.0, 10.0]}  # moving within the first chunk
    sc = load_scenario("paper-ballast-robust", {"duration": 3.0, "reference": {"psi": steps, "phi": steps}})
    own = []
    fresh.setattr(S, "INPUT_CACHE_BYTES", 0)
    for seed in (1, 2):
        own.append(_run(sc, seed, 1000))
    fresh.setattr(S, "INPUT_CACHE_BYTES", 256 << 20)
    shared = [_run(sc, seed, 1000) for seed in (1, 2)]  # the second reads every chunk from the store
    assert len(S._INPUTS) == 1 and len(next(iter(S._INPUTS.values()))) == 2 * 3  # R and DT of 3 chunks
    assert all(_same(a, b) for a, b in zip(own, shared, strict=True))
    assert _same(_run(sc, 2, 700), own[1])  # another chunking: misses, computed from its own streams

    one_chunk = sum(a.nbytes for k, a in next(iter(S._INPUTS.values())).items() if k[1:] == (0, 1000))
    fresh.setattr(S, "_INPUTS", {})
    fresh.setattr(S, "INPUT_CACHE_BYTES", one_chunk)  # room for the first chunk only
    assert _same(_run(sc, 1, 1000), own[0])
    assert _same(_run(sc, 2, 1000), own[1])  # chunk 0 from the store, then its streams catch up to 1000
    assert not np.array_equal(own[1][3][0], own[1][3][999])  # the prefilter state moved in chunk 0

    first = list(S._INPUTS)
    other = load_scenario("paper-sim", {"duration": 1.0})
    _run(other, 1)
    assert len(first) == 1 and len(S._INPUTS) == 1 and list(S._INPUTS) != first  # the store follows the scenario
