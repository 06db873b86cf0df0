"""The README as a script: every command line of its "Use" block runs, in order, in a scratch folder.

Oracle: the README itself (exit status 0 for every line; the files the later lines read are the ones the
earlier lines wrote). The text is never edited: durations and counts are shortened by flags appended to a
line (a later value of an option wins in click), one rule per command, listed in ``SHORTEN`` and in
docs/testing.md. A line ending in ``&`` starts a background process (the twin server), stopped at the end.
The quick-start block is the CI's own pair (``make demo`` = the ``paper`` line here, ``make test`` = this suite).
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

#: flags appended to each command line of the README (the later value of an option wins); the identification
#: experiments (``run ident-*``) keep their length, which the identification needs
SHORTEN = {
    "run": ["--set", "duration=2"],
    "paper": ["--seeds", "2", "--duration-scale", "0.02", "--quick-map", "--baseline-seeds", "1"],
    "mc": ["--set", "duration=1"],
    "compare": ["--seeds", "2", "--set", "duration=1"],
    "ident": ["--population", "8", "--generations", "2", "--no-polish"],
    "rt": ["--duration", "1.5"],
    "twin-server": ["--max-s", "600"],
}
EXTRA = {"mc": {"--runs": ["--runs", "4"]}}  # only where the line has the option


def readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    use = text[text.index("## Use") :]
    block = use[use.index("```sh") + len("```sh") : use.index("```", use.index("```sh") + 5)]
    lines = []
    for raw in block.strip().splitlines():
        line = raw.split("  #", 1)[0].strip()
        if line:
            lines.append(line)
    return lines


def _argv(line: str) -> tuple[list[str], bool]:
    background = line.endswith("&")
    words = shlex.split(line.rstrip("&").strip())
    assert words[0] == ".venv/bin/ricsmc", line
    argv = [str(BIN / "ricsmc"), *words[1:]]
    cmd = words[1] if len(words) > 1 else ""
    if not (cmd == "run" and len(words) > 2 and words[2].startswith("ident-")):  # an experiment keeps its length
        argv += SHORTEN.get(cmd, [])
    for opt, add in EXTRA.get(cmd, {}).items():
        if opt in words:
            argv += add
    return argv, background


@pytest.mark.skipif(
    os.environ.get("RICSMC_README_TEST") != "1",
    reason="the README script takes 15-25 min on 2 "
    "cores (three shortened `paper` studies, the literature baselines, cold kernels): `make readme`",
)
def test_every_readme_command_runs_in_order(tmp_path):
    lines = readme_commands()
    assert len(lines) >= 20, lines
    os.symlink(ROOT / "examples", tmp_path / "examples")
    env = {**os.environ, "RICSMC_PROGRESS_S": "60"}
    background = []
    try:
        for line in lines:
            argv, bg = _argv(line)
            if bg:
                proc = subprocess.Popen(argv, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        text=True)  # fmt: skip
                first = proc.stdout.readline()
                assert first.startswith("listening on"), (line, first, proc.stderr.read() if proc.poll() else "")
                background.append(proc)
                continue
            t0 = time.monotonic()
            res = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)
            took = time.monotonic() - t0
            print(f"{took:6.1f} s  {line}")
            assert res.returncode == 0, f"{line}\n-> exit {res.returncode}\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}"
            assert "Traceback" not in res.stderr, (line, res.stderr)
    finally:
        for proc in background:
            proc.send_signal(signal.SIGINT)
            try:
                proc.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
    # what the lines promise to write
    for rel in ("out/run/paper-sim__ric-ismc-tuned.parquet", "out/paper/report.html", "out/mc/runs.parquet",
                "out/rt/twin/nominal__ric-ismc-tuned.parquet", "out/rt/udp/nominal__ric-ismc-tuned.parquet",
                "out/ident/params.toml"):  # fmt: skip
        assert (tmp_path / rel).is_file(), rel


def test_the_shortening_rules_name_real_commands():
    """Every rule of SHORTEN belongs to a command of the README, so a renamed command cannot leave its line
    unshortened (and the suite slow) without this failing."""
    used = {shlex.split(line.rstrip("&"))[1] for line in readme_commands() if len(shlex.split(line)) > 1}
    assert set(SHORTEN) <= used, set(SHORTEN) - used
    assert re.search(r"--runs \d+", " ".join(readme_commands()))
    assert shutil.which("ricsmc", path=str(BIN))


if __name__ == "__main__":  # print the shortened script
    for ln in readme_commands():
        print(" ".join(_argv(ln)[0]))
    pytest.main([__file__, "-q"])
