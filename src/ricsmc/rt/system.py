"""What the process may get for real-time work: SCHED_FIFO, locked memory, a pinned CPU, a quiet collector.

:func:`acquire` tries each and returns a :class:`Grants` that records what was granted and, in words, what was
not and why (the loop logs it); :meth:`Grants.release` restores the previous state. ``mode``: ``auto`` tries,
``off`` changes nothing but the garbage collector, ``require`` raises when SCHED_FIFO or mlockall is refused.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import os
import sys
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Grants", "acquire"]

MCL_CURRENT, MCL_FUTURE = 1, 2


def _libc() -> Any:
    return ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)


@dataclass
class Grants:
    """What :func:`acquire` got (``notes``: one line each, for the log)."""

    fifo: bool = False
    priority: int = 0
    mlock: bool = False
    cpu: int = -1
    gc_frozen: bool = False
    notes: list[str] = field(default_factory=list)
    _old_policy: Any = None
    _old_affinity: Any = None
    _gc_was_enabled: bool = True
    _switch: float = 0.005
    _released: bool = False

    def release(self) -> None:
        """Restore the scheduling policy, affinity, memory locking, collector and switch interval (once)."""
        if self._released:
            return
        self._released = True
        if self.fifo and self._old_policy is not None:
            try:
                os.sched_setscheduler(0, self._old_policy[0], os.sched_param(self._old_policy[1]))
            except OSError:
                pass
        if self._old_affinity is not None:
            try:
                os.sched_setaffinity(0, self._old_affinity)
            except OSError:
                pass
        if self.mlock:
            _libc().munlockall()
        if self.gc_frozen:
            gc.unfreeze()
            if self._gc_was_enabled:
                gc.enable()
        sys.setswitchinterval(self._switch)

    def summary(self) -> dict[str, Any]:
        return {"sched_fifo": self.fifo, "priority": self.priority, "mlockall": self.mlock, "cpu": self.cpu,
                "gc_frozen": self.gc_frozen, "notes": list(self.notes)}  # fmt: skip


def acquire(mode: str, priority: int, cpu: int) -> Grants:
    """Try SCHED_FIFO at ``priority``, mlockall and pinning to ``cpu`` (-1: the last allowed CPU); freeze and
    disable the garbage collector and shorten the interpreter's switch interval (another thread holding the
    lock delays the loop by at most that)."""
    g = Grants()
    g._gc_was_enabled = gc.isenabled()
    g._switch = sys.getswitchinterval()
    gc.collect()
    gc.freeze()  # everything alive now is never scanned again
    gc.disable()
    g.gc_frozen = True
    sys.setswitchinterval(1e-4)
    if mode == "off":
        g.notes.append("real-time scheduling off (realtime.scheduling = off): SCHED_OTHER, memory not locked, "
                       "not pinned")  # fmt: skip
        return g
    try:
        g._old_affinity = os.sched_getaffinity(0)
        allowed = sorted(g._old_affinity)
        want = allowed[-1] if cpu < 0 else cpu
        if want not in allowed:
            g.notes.append(f"CPU {want} is not in the process's set {allowed} (realtime.cpu): not pinned")
            g._old_affinity = None
        else:
            os.sched_setaffinity(0, {want})
            g.cpu = want
    except (OSError, AttributeError) as exc:
        g._old_affinity = None
        g.notes.append(f"CPU pinning refused ({exc}): not pinned")
    try:
        g._old_policy = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        g.fifo, g.priority = True, priority
    except (OSError, AttributeError) as exc:
        g.notes.append(f"SCHED_FIFO {priority} refused ({exc}; needs CAP_SYS_NICE or an rtprio limit, "
                       "docs/realtime.md): running SCHED_OTHER")  # fmt: skip
    lib = _libc()
    if lib.mlockall(MCL_CURRENT | MCL_FUTURE) == 0:
        g.mlock = True
    else:
        err = ctypes.get_errno()
        g.notes.append(f"mlockall refused ({os.strerror(err)}; needs CAP_IPC_LOCK or a memlock limit, "
                       "docs/realtime.md): memory may be paged")  # fmt: skip
    if mode == "require" and not (g.fifo and g.mlock):
        g.release()
        raise PermissionError("realtime.scheduling = require, but " + "; ".join(g.notes))
    return g
