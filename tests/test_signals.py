"""``ricsmc run`` under signals, in a subprocess: Ctrl-C (SIGINT) and kill -9 (SIGKILL) during a long run.

Oracles: the documented interrupt contract (exit 130, a message, the partial log with status interrupted, no
stream left behind) and log durability (after SIGKILL the streamed file is readable by pyarrow and by
read_log / read_result, marked incomplete, holding whole chunks). No timing is asserted: the tests wait until
the run has streamed a chunk (so it is past start-up) before sending the signal.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow as pa
import pytest

from ricsmc.io.logs import read_log, read_result
from ricsmc.io.stream import read_stream

# 20000 s simulated with 20 substeps: minutes of work, far longer than the tests wait; 100 rows per 10 s chunk
LONG = ["run", "nominal", "--set", "duration=20000", "--set", "substeps=20", "--log-every", "100"]
STREAM = "nominal__ric-ismc-tuned.partial.arrows"


def _start(out: Path) -> subprocess.Popen:
    # the default SIGINT handler explicitly: a child inherits an ignored SIGINT from a CI runner without job control
    code = ("import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
            "from ricsmc.cli import main; sys.argv[0] = 'ricsmc'; main()")  # fmt: skip
    return subprocess.Popen([sys.executable, "-c", code, *LONG, "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "COLUMNS": "200"})  # fmt: skip


def _wait_for_rows(proc: subprocess.Popen, path: Path, rows: int, limit: float = 300.0) -> int:
    """Poll until the stream holds at least ``rows`` rows (or fail if the process ends first)."""
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"ricsmc run ended early ({proc.returncode}): {proc.stderr.read()}")
        if path.exists():
            try:
                n = read_stream(path)[0]["t"].size
            except ValueError:  # header not complete yet
                n = 0
            if n >= rows:
                return n
        time.sleep(0.05)
    proc.kill()
    pytest.fail("the run streamed no rows in time")


def _finish(proc: subprocess.Popen) -> tuple[str, str]:
    try:
        return proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("ricsmc run did not stop after the signal")


def test_sigint_stops_the_run_writes_the_partial_log_and_exits_130(tmp_path):
    proc = _start(tmp_path)
    streamed = _wait_for_rows(proc, tmp_path / STREAM, 100)
    proc.send_signal(signal.SIGINT)
    out, err = _finish(proc)
    assert proc.returncode == 130, err
    assert "interrupted: interrupted by the user at t = " in err and "partial log written to" in err
    assert "Traceback" not in err
    assert not (tmp_path / STREAM).exists()
    cols, meta = read_log(tmp_path / "nominal__ric-ismc-tuned.parquet")
    assert meta["status"] == "interrupted" and meta["incomplete"] is False
    assert cols["t"].size >= streamed and cols["t"].size % 100 == 0


def test_sigkill_leaves_a_readable_stream(tmp_path):
    proc = _start(tmp_path)
    _wait_for_rows(proc, tmp_path / STREAM, 200)
    proc.send_signal(signal.SIGKILL)
    _finish(proc)
    assert proc.returncode == -signal.SIGKILL
    path = tmp_path / STREAM
    with pa.OSFile(str(path)) as fh:  # plain pyarrow reads every complete batch
        reader = pa.ipc.open_stream(fh)
        batches = []
        try:
            while True:
                batches.append(reader.read_next_batch())
        except (StopIteration, pa.ArrowInvalid):
            pass
    rows = sum(b.num_rows for b in batches)
    assert rows >= 200 and rows % 100 == 0
    cols, meta = read_log(path)
    assert cols["t"].size == rows and meta["incomplete"] is True and meta["status"] == "interrupted"
    r = read_result(path)
    assert r.status == "interrupted" and r.t.size == rows and r.scenario.duration == 20000


def test_sigint_during_a_paper_study_keeps_the_finished_runs_and_says_so(tmp_path):
    """Oracle: the documented interrupt contract of ``ricsmc paper``: Ctrl-C after the first finished run exits
    130 with a message, keeps every finished log readable, and ``run.log`` says how many are finished and that
    the same command resumes (resuming itself: tests/test_report.py)."""
    out = tmp_path / "study"
    code = ("import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
            "from ricsmc.cli import main; sys.argv[0] = 'ricsmc'; main()")  # fmt: skip
    args = ["paper", "--out", str(out), "--seeds", "2", "--workers", "1", "--duration-scale", "0.5"]
    proc = subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, "COLUMNS": "200"})  # fmt: skip
    run_log = out / "run.log"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"ricsmc paper ended early ({proc.returncode}): {proc.stderr.read()}")
        text = run_log.read_text() if run_log.exists() else ""
        if any(line.split("  ", 1)[-1].startswith(("ok ", "degraded ")) for line in text.splitlines()):
            break
        time.sleep(0.05)
    else:
        proc.kill()
        pytest.fail("no run finished in time")
    proc.send_signal(signal.SIGINT)
    _out, err = _finish(proc)
    assert proc.returncode == 130, err
    assert "interrupted:" in err and "resumes" in err and "Traceback" not in err
    text = run_log.read_text()
    last = [line for line in text.splitlines() if "study interrupted:" in line]
    assert len(last) == 1, text
    n_done = int(last[0].split("study interrupted: ", 1)[1].split(" of ", 1)[0])
    finished = sorted((out / "logs").glob("*.parquet"))
    finished = [p for p in finished if not p.name.endswith(".interrupted.parquet")]
    assert n_done >= 1 and len(finished) == n_done, (n_done, finished)
    for p in finished:
        cols, meta = read_log(p)
        assert cols["t"].size > 0 and meta["status"] in ("ok", "degraded")
