"""Property-based fuzzing of every reader of a user's file: logs (Parquet, Arrow stream, CSV, MAT), parameter
files and identification folders.

Oracle: the reader contract (docs/robustness.md). A file either reads into the same columns it was written
with, or the reader raises its one error type (:class:`ricsmc.io.logs.LogReadError`, ``ConfigError`` for a
parameter file, ``LogDataError`` for an identification log) whose message names the file. Anything else --
``zlib.error`` from inside ``scipy.io``, ``ArrowInvalid``, ``struct.error``, a ``TypeError`` on a wrong schema --
is a hole: the CLI would print a traceback instead of one line and exit 2. The commands are checked end to end
on a sample of the same corruptions (``replay``, ``validate``, ``ident``, ``run --plant``).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from ricsmc import ConfigError, load_scenario, simulate
from ricsmc.cli import app
from ricsmc.ident._data import LogDataError, load_experiment
from ricsmc.ident._output import read_plant_file
from ricsmc.io.logs import LogReadError, read_log, read_result, write_log

FORMATS = ("parquet", "csv", "mat", "arrows")


@pytest.fixture(scope="module")
def originals(tmp_path_factory) -> dict[str, Path]:
    """One short run of the nominal scenario written in every format (the stream by the real LogStream)."""
    from ricsmc.io.stream import LogStream
    from ricsmc.sim.simulator import execute, prepare

    d = tmp_path_factory.mktemp("logs")
    sc = load_scenario("nominal", {"duration": 1.2})
    res = simulate(sc)
    out = {fmt: write_log(res, d / f"nominal__x.{fmt}", fmt) for fmt in ("parquet", "csv", "mat")}
    stream = d / "nominal__x.partial.arrows"
    ls = LogStream(stream)
    execute(prepare(sc, None), on_rows=ls.append_result)
    ls.close()
    out["arrows"] = stream
    return out


def _corrupt(data: bytes, how: str, a: int, b: int) -> bytes:
    n = len(data)
    if how == "truncate":
        return data[: a % (n + 1)]
    if how == "flip":  # b bits flipped, spread over the file from position a
        buf = bytearray(data)
        for j in range(1 + b % 16):
            i = (a + j * 7919) % n
            buf[i] ^= 1 << (j % 8)
        return bytes(buf)
    if how == "zero":  # a block zeroed
        i = a % n
        return data[:i] + bytes(min(1 + b % 512, n - i)) + data[i + 1 + b % 512 :]
    return b""  # empty


CORRUPTIONS = st.tuples(st.sampled_from(["truncate", "flip", "zero", "empty"]), st.integers(0, 2**31),
                        st.integers(0, 2**16))  # fmt: skip


def _check_reader(path: Path, original_cols: dict[str, np.ndarray]) -> None:
    try:
        cols, _meta = read_log(path)
    except LogReadError as exc:
        assert str(path) in str(exc), exc
        return
    # it read: the columns are a log's (one number per row, equal lengths) -- possibly altered values
    n = {np.asarray(v).shape for v in cols.values()}
    assert len(n) == 1 and all(np.asarray(v).dtype.kind in "biuf" for v in cols.values())
    try:
        read_result(path)
    except LogReadError as exc:
        assert str(path) in str(exc), exc


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_corrupted_log_reads_or_raises_one_error_naming_the_file(fmt, originals, tmp_path):
    src = originals[fmt]
    data = src.read_bytes()
    cols0, _ = read_log(src)

    @given(CORRUPTIONS)
    def check(c):
        path = tmp_path / src.name
        path.write_bytes(_corrupt(data, *c))
        _check_reader(path, cols0)

    check()


def test_wrong_schemas_are_named(tmp_path):
    """A valid Parquet file of the wrong schema: a list column t (the issue's reproduction), a string column,
    columns of unequal length (CSV), no t at all."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    cases = {
        "list.parquet": pa.table({"t": pa.array([[0.0, 1.0]] * 4), "u1": [0.0] * 4}),
        "text.parquet": pa.table({"t": [0.0, 0.001], "u1": ["a", "b"]}),
        "no_t.parquet": pa.table({"time": [0.0, 0.001]}),
    }
    expect = {"list.parquet": "column t holds", "text.parquet": "column u1 holds", "no_t.parquet": "no column t"}
    for name, table in cases.items():
        pq.write_table(table, tmp_path / name)
        with pytest.raises(LogReadError, match=expect[name]) as info:
            read_log(tmp_path / name)
        assert str(tmp_path / name) in str(info.value)
    (tmp_path / "ragged.csv").write_text("t,u1\n0,1\n0.001\n")
    with pytest.raises(LogReadError, match="ragged.csv"):
        read_log(tmp_path / "ragged.csv")
    with pytest.raises(LogReadError, match="not found"):
        read_log(tmp_path / "missing.parquet")
    with pytest.raises(LogReadError, match="not a file"):
        read_log(tmp_path)


@given(st.binary(max_size=300) | st.text(max_size=300).map(str.encode))
def test_a_parameter_file_reads_or_raises_config_error_naming_it(data):
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "plant.toml"
        p.write_bytes(b"[plant]\n" + data)
        try:
            read_plant_file(p)
        except ConfigError as exc:
            assert "plant" in str(exc)


@pytest.mark.parametrize("fmt", ["parquet", "csv", "mat"])
def test_an_identification_log_reads_or_raises_log_data_error_naming_it(fmt, originals, tmp_path):
    src = originals[fmt]
    data = src.read_bytes()

    @given(CORRUPTIONS)
    def check(c):
        path = tmp_path / src.name
        path.write_bytes(_corrupt(data, *c))
        try:
            load_experiment(path)
        except LogDataError as exc:
            assert src.name in str(exc), exc

    check()


def test_the_commands_give_one_line_and_exit_2_on_corrupted_files(originals, tmp_path):
    """End to end through the CLI (in-process): the issue's reproductions and a sample of corruptions."""
    runner = CliRunner()
    mat = tmp_path / "flipped.mat"
    mat.write_bytes(_corrupt(originals["mat"].read_bytes(), "flip", 400, 12))
    cut = tmp_path / "cut.parquet"
    cut.write_bytes(originals["parquet"].read_bytes()[:3000])
    (tmp_path / "plant.toml").write_text("[plant]\nT1 = 0.25\n")
    folder = tmp_path / "ident"
    folder.mkdir()
    shutil.copy(cut, folder / "cut__x.parquet")
    cases = [
        (["replay", str(mat)], str(mat)),
        (["validate", str(mat)], str(mat)),
        (["replay", str(cut)], str(cut)),
        (["replay", str(tmp_path / "none.parquet")], "not found"),
        (["ident", str(folder)], "cut__x.parquet"),
        (
            ["run", "nominal", "--plant", str(tmp_path / "plant.toml"), "--set", "plant=3", "-o", str(tmp_path)],
            "--set plant",
        ),
    ]
    for args, named in cases:
        res = runner.invoke(app, args)
        assert res.exit_code == 2, (args, res.output, res.exception)
        assert not isinstance(res.exception, Exception) or isinstance(res.exception, SystemExit), res.exception
        assert named in res.output and "Traceback" not in res.output, res.output


def test_flipped_bits_in_a_parquet_log_are_refused_and_older_logs_still_read(originals, tmp_path):
    """Oracle: the CRC of each data page, written since 0.3 (pyarrow's ``write_page_checksum``). Two bits flipped
    in a page make the log unreadable, with the file named, where before they read back as other numbers. A log
    written without checksums (before 0.3) reads as it did."""
    import pyarrow.parquet as pq

    src = originals["parquet"]
    cols0, meta0 = read_log(src)
    data = bytearray(src.read_bytes())
    meta_at = pq.ParquetFile(src).metadata
    first = meta_at.row_group(0).column(0)  # the first column chunk's data pages: flip inside them
    i = first.data_page_offset + first.total_compressed_size // 2
    data[i] ^= 0x11
    flipped = tmp_path / "flipped.parquet"
    flipped.write_bytes(bytes(data))
    with pytest.raises(LogReadError, match="flipped.parquet"):
        read_log(flipped)
    old = tmp_path / "old.parquet"
    table = pq.read_table(src)
    pq.write_table(table, old)  # no page checksums, as before
    cols1, meta1 = read_log(old)
    assert meta1 == meta0 and all(np.array_equal(cols0[k], cols1[k], equal_nan=True) for k in cols0)
