"""Backends of the real-time loop: one interface, one module each, one table.

A backend is opened on a prepared run, then each period :meth:`Backend.read` fills the measured angles and
:meth:`Backend.write` applies the inputs; :meth:`Backend.safe` drives the outputs to their safe values (0 V)
at once and :meth:`Backend.close` leaves them there and releases the device. Failures raise
:class:`BackendError`. :meth:`Backend.watchdog_action` describes, as plain data, how a separate process can
drive the outputs safe on its own (:mod:`ricsmc.rt.watchdog`).

Specs: ``twin``, ``udp://HOST:PORT`` (loopback only), ``mf624`` or ``mf624:/dev/uioN``.
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from ..._config import ConfigError, short_repr

__all__ = ["Backend", "BackendError", "open_spec", "backend_names", "parse_spec"]

#: backend name -> module defining ``BACKEND`` (a class taking the spec's argument)
_MODULES: dict[str, str] = {
    "twin": "ricsmc.rt.backends.twin",
    "udp": "ricsmc.rt.backends.udp",
    "mf624": "ricsmc.rt.backends.mf624",
}


class BackendError(RuntimeError):
    """The backend could not read or write (the loop stops safely and logs the message)."""


class Backend:
    """Interface of a backend (the base does nothing; each module's class fills it in)."""

    name = "?"
    #: the true plant state at the last read (twins), else None
    state: np.ndarray | None = None
    #: 1 when the plant touched a stop during the last period (twins)
    hit: int = 0

    def open(self, run: Any, clock: Any) -> None:
        """Connect, initialise the device, outputs at their start values."""

    def arm(self) -> None:
        """Called just before the first period (after the set-up, which may take a while)."""

    def read(self, k: int, y: np.ndarray) -> None:
        """Measured angles of period ``k`` into ``y`` (2,) [rad, user frame]."""
        raise NotImplementedError

    def write(self, k: int, u: np.ndarray) -> None:
        """Apply inputs ``u`` (3,) [MU] for period ``k``."""
        raise NotImplementedError

    def safe(self) -> None:
        """Outputs to their safe values (inputs 0, the card's outputs 0 V) now."""

    def close(self) -> None:
        """Outputs safe, device released (idempotent)."""

    def watchdog_action(self) -> dict[str, Any]:
        """How the watchdog process drives the outputs safe by itself (``{"kind": "none"}``: it cannot)."""
        return {"kind": "none"}

    def watchdog_limit(self, cfg: Any, ts: float) -> tuple[float, str]:
        """The watchdog's limit [s] (no period completed for that long) and the key that set it:
        ``realtime.watchdog_periods`` sample times when it is > 0, else one sample time plus this backend's
        stall allowance (the base: ``realtime.watchdog_ms``, suited to a desktop or a VM)."""
        if cfg.watchdog_periods > 0:
            return cfg.watchdog_periods * ts, f"realtime.watchdog_periods = {cfg.watchdog_periods:g}"
        return ts + cfg.watchdog_ms * 1e-3, f"Ts + realtime.watchdog_ms = {cfg.watchdog_ms:g}"

    def counters(self) -> dict[str, Any]:
        """Backend statistics for the log's metadata (e.g. UDP packet faults)."""
        return {}

    def describe(self) -> str:
        return self.name


def backend_names() -> list[str]:
    """Names of the registered backends."""
    return list(_MODULES)


def parse_spec(spec: str) -> tuple[str, str]:
    """``"udp://127.0.0.1:9000"`` -> ``("udp", "127.0.0.1:9000")``; ``"mf624:/dev/uio0"`` -> ``("mf624", ...)``."""
    if not isinstance(spec, str) or not spec:
        raise ConfigError(f"--backend must be one of twin, udp://HOST:PORT, mf624[:/dev/uioN]; got {short_repr(spec)}")
    if spec.startswith("udp://"):
        return "udp", spec[len("udp://") :]
    name, _, arg = spec.partition(":")
    if name not in _MODULES or name == "udp":
        raise ConfigError(f"--backend must be one of twin, udp://HOST:PORT, mf624[:/dev/uioN]; got {short_repr(spec)}")
    if name == "twin" and arg:
        raise ConfigError(f"--backend twin takes no argument, got {short_repr(spec)}")
    return name, arg


def open_spec(spec: str | Backend, cfg: Any) -> Backend:
    """The backend named by ``spec`` (or ``spec`` itself when it is a backend), not yet opened."""
    if isinstance(spec, Backend):
        return spec
    name, arg = parse_spec(spec)
    cls = importlib.import_module(_MODULES[name]).BACKEND
    return cls(arg, cfg)
