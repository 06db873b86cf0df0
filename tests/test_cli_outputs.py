"""Command line: outputs stay inside --out, are checked before simulating and are not overwritten silently;
--version, clean help, controller names. Oracle: the documented CLI contract (docs/robustness.md, README)."""

from __future__ import annotations

import os

import pytest
from typer.testing import CliRunner

from ricsmc.cli import app
from ricsmc.io.logs import read_log
from ricsmc.io.paths import MAX_NAME_BYTES, safe_name

runner = CliRunner()
SHORT = ["--set", "duration=0.05"]


def _run(*args: str):
    return runner.invoke(app, ["run", "nominal", *SHORT, *args])


def _files(root):
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file())


@pytest.mark.parametrize("name", ["/abs/x", "../../x", "..", "a/../../b", "a\\b", "x" * 300, "nul\0name", ".hidden"])
def test_scenario_names_cannot_leave_out(tmp_path, name):
    """A scenario name from --set becomes one sanitised file name directly inside --out."""
    out = tmp_path / "a" / "b"
    res = _run("--out", str(out), "--set", f"name={name!r}".replace("'", '"') if "\0" not in name else "name=x")
    if "\0" in name:  # a NUL cannot pass through argv; the name sanitiser is tested directly
        assert "\0" not in safe_name(name) and "/" not in safe_name(name)
        return
    assert res.exit_code == 0, res.output
    assert _files(tmp_path) == [f"a/b/{safe_name(name)}__ric-ismc-tuned.parquet"]
    assert len(safe_name(name).encode()) <= MAX_NAME_BYTES and ".." not in safe_name(name)
    _, meta = read_log(out / f"{safe_name(name)}__ric-ismc-tuned.parquet")
    assert meta["scenario"]["name"] == name  # the name itself is kept in the log


def test_controller_names_from_a_file_cannot_leave_out(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('base = "nominal"\nduration = 0.05\ncontroller = "../../evil"\n[controllers."../../evil"]\n'
                 'kind = "ric-ismc"\n')  # fmt: skip
    out = tmp_path / "out"
    res = runner.invoke(app, ["run", str(f), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert _files(tmp_path) == [f"out/nominal__{safe_name('../../evil')}.parquet", "s.toml"]
    assert "/" not in safe_name("../../evil") and ".." not in safe_name("../../evil")


def test_safe_name_keeps_distinct_names_distinct():
    names = ["a/b", "a_b", "a\\b", "x" * 300, "x" * 301, "ok-name_1.2"]
    safe = [safe_name(n) for n in names]
    assert len(set(safe)) == len(safe)
    assert safe_name("ok-name_1.2") == "ok-name_1.2"


def test_out_that_is_a_file_fails_before_simulating(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    res = _run("--out", str(f))
    assert res.exit_code == 2
    assert "is a file, not a folder" in res.output and "Traceback" not in res.output
    assert "simulating" not in res.output


def test_out_below_a_file_fails_before_simulating(tmp_path):
    (tmp_path / "file").write_text("x")
    res = _run("--out", str(tmp_path / "file" / "sub"))
    assert res.exit_code == 2
    assert "is not a writable folder" in res.output


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_unwritable_out_fails_before_simulating(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        res = _run("--out", str(ro))
    finally:
        ro.chmod(0o700)
    assert res.exit_code == 2 and "is not a writable folder" in res.output


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux /proc")
def test_out_on_a_file_system_that_refuses_writes(tmp_path):
    """/proc refuses new folders even to root: the check runs before any simulation."""
    res = _run("--out", "/proc/self/ricsmc-out")
    assert res.exit_code == 2 and "is not a writable folder" in res.output
    assert "status" not in res.output


def test_existing_log_is_not_overwritten_without_force(tmp_path):
    assert _run("--out", str(tmp_path)).exit_code == 0
    log = tmp_path / "nominal__ric-ismc-tuned.parquet"
    before = log.stat().st_mtime_ns
    res = _run("--out", str(tmp_path))
    assert res.exit_code == 2 and "exists; use --force" in res.output
    assert log.stat().st_mtime_ns == before
    res = _run("--out", str(tmp_path), "--force", "--set", "seed=3")
    assert res.exit_code == 0, res.output
    assert read_log(log)[1]["seed"] == 3


def test_errors_are_one_line_without_traceback(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('base = "s.toml"\n')
    res = runner.invoke(app, ["run", str(f), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: base chain has a cycle")


def test_version_option_and_clean_help():
    import ricsmc

    res = runner.invoke(app, ["--version"])
    assert res.exit_code == 0 and res.output.strip() == f"ricsmc {ricsmc.__version__}"
    for args in ([], ["run"], ["replay"], ["scenarios"], ["paper"]):
        out = runner.invoke(app, [*args, "--help"]).output
        assert "<bool>" not in out and "<str>" not in out, args
    assert "out/paper" in runner.invoke(app, ["paper", "--help"]).output  # README's path is the default
    assert "ric-ismc-retuned" in runner.invoke(app, ["run", "--help"]).output


def test_scenarios_lists_controllers_and_law_kinds():
    from ricsmc.laws import law_kinds

    out = runner.invoke(app, ["scenarios"]).output
    for name in ("ric-ismc", "ric-ismc-retuned", "dob-smc", "dob-smc-retuned", "open-loop", *law_kinds()):
        assert name in out
