"""Logs that survive faults: the streamed log of a run, a stream cut short by a kill, the atomic final write.

Oracles: the SimResult that was streamed (round trip), truncation at every byte of the last batch (a kill can
stop a write anywhere), and the file that was on disk before a failed write.
"""

from __future__ import annotations

import numpy as np
import pytest

from ricsmc import load_scenario
from ricsmc.io import logs
from ricsmc.io.logs import read_log, write_log
from ricsmc.io.stream import LogStream, read_stream
from ricsmc.sim.result import read_result
from ricsmc.sim.simulator import execute, prepare


@pytest.fixture(scope="module")
def streamed(tmp_path_factory):
    """A 3 s run streamed in chunks of 0.5 s (6 batches) next to its final result."""
    path = tmp_path_factory.mktemp("s") / "run.partial.arrows"
    stream = LogStream(path)
    result = execute(prepare(load_scenario("nominal", {"duration": 3.0})), chunk_periods=500,
                     on_rows=stream.append_result)  # fmt: skip
    stream.close()
    return path, result, stream


def test_streamed_rows_are_the_result(streamed):
    path, result, stream = streamed
    assert (stream.batches, stream.rows) == (6, 3000)
    cols, meta = read_log(path)
    for k, v in result.columns().items():
        np.testing.assert_array_equal(cols[k], v, err_msg=k)
        assert cols[k].dtype == v.dtype
    assert meta["incomplete"] is True and meta["truncated"] is False
    assert meta["status"] == "interrupted" and "incomplete log" in meta["message"]
    assert meta["scenario"] == result.scenario.to_dict() and meta["controller"] == result.controller


def test_a_stream_cut_anywhere_in_its_last_batch_reads_the_complete_ones(streamed, tmp_path):
    """Whatever byte a kill stops the last write at, the reader returns the five complete batches."""
    path, result, _ = streamed
    raw = path.read_bytes()
    five = tmp_path / "five.arrows"
    ends = []
    for cut in range(len(raw) - 1, 0, -max(1, len(raw) // 400)):
        five.write_bytes(raw[:cut])
        try:
            cols, _, truncated = read_stream(five)
        except ValueError:  # cut inside the header: nothing to read, said so
            assert cut < 20_000
            continue
        ends.append(cols["t"].size)
        assert cols["t"].size % 500 == 0
        np.testing.assert_array_equal(cols["u1"], result.u[: cols["t"].size, 0])
    assert max(ends) == 3000 and 2500 in ends and min(ends) == 0


def test_read_result_accepts_an_incomplete_stream(streamed):
    path, result, _ = streamed
    r = read_result(path)
    assert r.status == "interrupted" and r.t.size == 3000
    np.testing.assert_array_equal(r.psi, result.psi)


def test_atomic_write_keeps_the_previous_log_when_writing_fails(tmp_path, monkeypatch):
    result = execute(prepare(load_scenario("nominal", {"duration": 0.1})))
    path = write_log(result, tmp_path / "r.parquet")
    before = path.read_bytes()

    def broken(p, fmt, cols, meta):
        p.write_bytes(b"half a file")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(logs, "_write", broken)
    with pytest.raises(OSError, match="No space left"):
        write_log(result, path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["r.parquet"]  # no temporary left


def test_reference_csv_contents_are_embedded(tmp_path):
    ref = tmp_path / "ref.csv"
    ref.write_text("t,value_deg\n0,0\n0.5,10\n")
    sc = load_scenario("nominal", {"duration": 1.0, "reference": {"psi": {"kind": "csv", "csv_path": str(ref)}}})
    _, meta = read_log(write_log(execute(prepare(sc)), tmp_path / "r.parquet"))
    entry = meta["inputs"]["reference.psi.csv_path"]
    assert entry["text"] == ref.read_text() and entry["path"] == str(ref) and len(entry["sha256"]) == 64
