"""The emulated MF624 in its own process, for the real-time tests (``python -m ricsmc.rt.emulator``)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any


def start_card(tmp_path: Path, over: dict[str, Any]) -> tuple[subprocess.Popen[str], str, str, str]:
    """Start the card with its twin on scenario ``nominal`` with ``over``; returns the process, its folder (in
    /dev/shm when writable: a disk file's write-back can stall a store into the map), the device and the sysfs
    root it announced."""
    folder = "/dev/shm" if os.access("/dev/shm", os.W_OK) else str(tmp_path)
    d = tempfile.mkdtemp(dir=folder, prefix="ricsmc-test-mf624-")
    cmd = [sys.executable, "-m", "ricsmc.rt.emulator", "--folder", d, "--overrides", json.dumps(over), "--history",
           f"{d}/history.json"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    line = proc.stdout.readline().split()
    assert line and line[0] == "ready", line
    return proc, d, line[1], line[2]


def stop_card(proc: subprocess.Popen[str], d: str) -> dict[str, Any]:
    """Stop the card; returns its output history (every DAC change, the last outputs, GPIOC)."""
    proc.terminate()
    proc.wait(30)
    with open(f"{d}/history.json") as fh:
        return json.load(fh)
