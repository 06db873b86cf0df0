"""The watchdog: a separate process that drives the outputs safe when the loop stops completing periods.

The loop and the watchdog share a small heartbeat file (``/dev/shm``, sixteen int64 slots: state, time of the last
completed period, periods completed, time of the trip, watchdog pid, timeout, loop pid, safe writes, the
stall it saw when it tripped). Every
period the loop writes the time it completed it. The watchdog polls; when no period completed for
``timeout`` (the backend's limit: ``realtime.watchdog_ms``, ``realtime.mf624.watchdog_ms`` on the rig, or
``realtime.watchdog_periods`` sample times), when the loop asks it to (``TRIP_NOW``: the safe
stop itself failed), or when the loop's process is gone (``kill -9``), it applies the backend's safe action on
its own: for an MF624 it has the card's registers mapped and writes 0 V to the wired DACs and clears DACEN
(:class:`ricsmc.rt.mf624_map.SafeOutputs`); for the UDP twin it sends SAFE datagrams
(:class:`ricsmc.rt.protocol.SafeSender`). It then keeps the outputs safe until the loop ends.

The action belongs to the backend: :meth:`Backend.watchdog_action` returns plain data (:func:`action_spec`)
naming a file and a class in it; the watchdog loads that file alone (standard library only: no package, no
numpy), builds ``CLASS(params)`` at start and calls its ``apply()`` on a trip and ``close()`` at the end.

Standard library only and runnable as a script (``python .../watchdog.py``), so it starts in tens of
milliseconds and never waits on the loop's interpreter lock. With SCHED_FIFO available it runs one priority
above the loop.
"""

from __future__ import annotations

import argparse
import ctypes
import importlib.util
import json
import mmap
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType
from typing import Any

__all__ = ["Heartbeat", "start_watchdog", "action_spec", "load_action", "STARTING", "ARMED", "DONE", "TRIPPED",
           "TRIP_NOW", "TRIP_GAP"]  # fmt: skip

STARTING, ARMED, DONE, TRIPPED, TRIP_NOW = 0, 1, 2, 3, 4
STATE, LAST, COUNT, TRIP_T, WD_PID, TIMEOUT, LOOP_PID, SAFE_WRITES, TRIP_GAP = range(9)
_SLOTS = 16
_SIZE = 8 * _SLOTS


class Heartbeat:
    """The shared heartbeat (created by the loop, opened by the watchdog)."""

    def __init__(self, path: str | Path, create: bool = False):
        self.path = Path(path)
        if create:
            self.path.write_bytes(b"\0" * _SIZE)
        self._fh = open(self.path, "r+b")  # noqa: SIM115 (closed by close())
        self._mm = mmap.mmap(self._fh.fileno(), _SIZE)
        self.a = (ctypes.c_int64 * _SLOTS).from_buffer(self._mm)

    def beat(self, now_ns: int, k: int) -> None:
        """Period ``k`` completed at ``now_ns``."""
        a = self.a
        a[LAST] = now_ns
        a[COUNT] = k

    @property
    def state(self) -> int:
        return int(self.a[STATE])

    def close(self, unlink: bool = False) -> None:
        del self.a
        try:
            self._mm.close()
        except BufferError:
            pass
        self._fh.close()
        if unlink:
            self.path.unlink(missing_ok=True)


def action_spec(module: ModuleType | str | Path, factory: str, **params: Any) -> dict[str, Any]:
    """The plain data (JSON) of a safe action: ``factory`` is a class in ``module`` (a module object or its file),
    which must import the standard library only (it is loaded from its file alone); the watchdog builds
    ``factory(params)`` and calls ``apply()`` (outputs safe now, repeatable, fast) and ``close()``."""
    path = module.__file__ if isinstance(module, ModuleType) else str(module)
    if not path:
        raise ValueError(f"the safe action's module {module!r} has no file")
    return {"factory": f"{Path(path).resolve()}:{factory}", "params": params}


class _NoAction:
    """The watchdog cannot drive the outputs safe by itself (the twin in the loop's process)."""

    def apply(self) -> None:
        pass

    def close(self) -> None:
        pass


def load_action(spec: dict[str, Any]) -> Any:
    """The safe action ``spec`` (:func:`action_spec`) names, built; ``{}`` (no ``factory``): no action."""
    factory = spec.get("factory")
    if not factory:
        return _NoAction()
    path, _, cls_name = str(factory).rpartition(":")
    name = "_ricsmc_wd_" + re.sub(r"\W", "_", path)
    mod = sys.modules.get(name)
    if mod is None:
        found = importlib.util.spec_from_file_location(name, path)
        if found is None or found.loader is None:
            raise ImportError(f"cannot load the watchdog's safe action from {path}")
        mod = importlib.util.module_from_spec(found)
        sys.modules[name] = mod
        found.loader.exec_module(mod)
    return getattr(mod, cls_name)(dict(spec.get("params", {})))


def _run(heartbeat: str, action: dict[str, Any], timeout_ns: int, poll_s: float, priority: int, loop_pid: int) -> int:
    # Ctrl-C reaches the whole foreground group, a session manager's SIGTERM/SIGHUP too: the watchdog outlives
    # them (the loop's safe stop runs after a signal); it ends on DONE or when its loop is gone
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_IGN)
    if priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        except (OSError, AttributeError):
            pass
    hb = Heartbeat(heartbeat)
    act = load_action(action)
    a = hb.a
    a[WD_PID] = os.getpid()
    reapply_ns = 20_000_000
    last_apply = 0
    orphan = False
    try:
        while True:
            st = int(a[STATE])
            if st == DONE:
                return 0
            now = time.monotonic_ns()
            orphan = os.getppid() != loop_pid
            last = int(a[LAST])
            if st == TRIP_NOW or orphan or (st == ARMED and now - last > timeout_ns):
                act.apply()
                a[SAFE_WRITES] += 1
                if st != TRIPPED:
                    a[TRIP_GAP] = now - last  # the stall it saw (the loop may complete a period meanwhile)
                    a[TRIP_T] = time.monotonic_ns()
                    a[STATE] = TRIPPED
                last_apply = now
                if orphan:
                    return 3
            elif st == TRIPPED and now - last_apply > reapply_ns:  # keep them safe until the loop ends
                act.apply()
                a[SAFE_WRITES] += 1
                last_apply = now
            time.sleep(poll_s)
    finally:
        act.close()
        hb.close(unlink=orphan)  # its loop is gone (kill -9): nobody else removes the heartbeat file


def start_watchdog(action: dict[str, Any], ts: float, periods: float, priority: int = 0,
                   wait_s: float = 10.0) -> tuple[subprocess.Popen[bytes], Heartbeat]:  # fmt: skip
    """Start the watchdog process for a loop of sample time ``ts``; returns it and the (unarmed) heartbeat."""
    folder = "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else tempfile.gettempdir()
    fd, path = tempfile.mkstemp(prefix=f"ricsmc-wd-{os.getpid()}-", dir=folder)
    os.close(fd)
    hb = Heartbeat(path, create=True)
    timeout_ns = int(periods * ts * 1e9)
    hb.a[TIMEOUT] = timeout_ns
    hb.a[LOOP_PID] = os.getpid()
    poll = min(max(ts / 4.0, 2e-4), 0.01)
    cmd = [sys.executable, "-S", str(Path(__file__).resolve()), "--heartbeat", path, "--action", json.dumps(action),
           "--timeout-ns", str(timeout_ns), "--poll", repr(poll), "--priority", str(priority),
           "--loop-pid", str(os.getpid())]  # fmt: skip
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL)
    t_end = time.monotonic() + wait_s
    while hb.a[WD_PID] == 0:
        if proc.poll() is not None:
            hb.close(unlink=True)
            raise RuntimeError(f"the watchdog process exited with code {proc.returncode} before it was ready")
        if time.monotonic() > t_end:
            proc.kill()
            hb.close(unlink=True)
            raise RuntimeError(f"the watchdog process was not ready after {wait_s:g} s")
        time.sleep(0.002)
    return proc, hb


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="ricsmc real-time watchdog (started by the loop)")
    p.add_argument("--heartbeat", required=True)
    p.add_argument("--action", required=True)
    p.add_argument("--timeout-ns", type=int, required=True)
    p.add_argument("--poll", type=float, required=True)
    p.add_argument("--priority", type=int, default=0)
    p.add_argument("--loop-pid", type=int, required=True)
    a = p.parse_args(argv)
    return _run(a.heartbeat, json.loads(a.action), a.timeout_ns, a.poll, a.priority, a.loop_pid)


if __name__ == "__main__":
    sys.exit(main())
