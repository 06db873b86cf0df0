"""Backends of the real-time loop: one interface, one module each, one registry.

A backend is opened on a prepared run, then each period :meth:`Backend.read` fills the measured angles and
:meth:`Backend.write` applies the inputs; :meth:`Backend.safe` drives the outputs to their safe values (0 V)
at once and :meth:`Backend.close` leaves them there and releases the device. Failures raise
:class:`BackendError`. :meth:`Backend.watchdog_action` describes, as plain data, how a separate process can
drive the outputs safe on its own (:mod:`ricsmc.rt.watchdog`).

A backend owns everything about itself; its module's ``BACKEND`` class declares:

* ``spec_syntax`` (its line in the ``--backend`` error text) and ``parse_arg`` (the argument of its specs),
* ``config_key``: the ``[realtime.<key>]`` table it reads (None: none),
* ``applies_disturbances``: the scenario's disturbance torques act on its plant (a twin), so the log's
  torques include them,
* ``watchdog_action()``: the standard-library class the watchdog process loads to drive the outputs safe.

A spec is a registered name followed by what that backend parses: ``twin``, ``udp://HOST:PORT`` (loopback
only), ``mf624`` or ``mf624:/dev/uioN``. :func:`register_backend` adds a backend defined outside the package.
"""

from __future__ import annotations

import importlib
import importlib.util
import re
from types import ModuleType
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from ..._config import ConfigError, register_entry_points, short_repr

__all__ = ["Backend", "BackendClass", "BaseBackend", "BackendError", "open_spec", "backend_names", "parse_spec",
           "register_backend", "unregister_backend", "backend_syntaxes", "backend_class"]  # fmt: skip


class BackendError(RuntimeError):
    """The backend could not read or write (the loop stops safely and logs the message)."""


@runtime_checkable
class Backend(Protocol):
    """What :func:`ricsmc.rt.run_realtime` needs of a backend (checked by mypy; ``isinstance`` checks the names)."""

    @property
    def name(self) -> str:
        """The registered name (``twin``, ``udp``, ``mf624``, ...)."""

    @property
    def state(self) -> np.ndarray | None:
        """The true plant state at the last read (twins), else None (the log's state is built from the angles)."""

    @property
    def hit(self) -> int:
        """1 when the plant touched a stop during the last period (twins), else 0."""

    @property
    def applies_disturbances(self) -> bool:
        """The scenario's disturbance torques act on this plant (a twin): the log's torques include them."""

    def open(self, run: Any, clock: Any) -> None:
        """Connect, initialise the device, outputs at their start values."""

    def arm(self) -> None:
        """Called just before the first period (after the set-up, which may take a while)."""

    def read(self, k: int, y: np.ndarray) -> None:
        """Measured angles of period ``k`` into ``y`` (2,) [rad, user frame]."""

    def write(self, k: int, u: np.ndarray) -> None:
        """Apply inputs ``u`` (3,) [MU] for period ``k``."""

    def safe(self) -> None:
        """Outputs to their safe values (inputs 0, the card's outputs 0 V) now."""

    def close(self) -> None:
        """Outputs safe, device released (idempotent)."""

    def watchdog_action(self) -> dict[str, Any]:
        """Plain data (JSON) naming the watchdog process's safe action (:func:`ricsmc.rt.watchdog.action_spec`);
        ``{}``: the watchdog cannot drive the outputs safe by itself."""

    def watchdog_limit(self, cfg: Any, ts: float) -> tuple[float, str]:
        """The watchdog's limit [s] (no period completed for that long) and the key that set it."""

    def counters(self) -> dict[str, Any]:
        """Backend statistics for the log's metadata (e.g. UDP packet faults)."""

    def describe(self) -> str:
        """The backend as the log's metadata names it (e.g. ``udp://127.0.0.1:9150``)."""


#: the members of :class:`Backend` (listed when an object passed as a backend lacks some)
_MEMBERS = tuple(sorted(n for n in vars(Backend) if not n.startswith("_")))


class BackendClass(Protocol):
    """What :func:`register_backend` needs of a backend class: its spec syntax and its constructor."""

    @property
    def spec_syntax(self) -> str:
        """The ``--backend`` syntax, one line for the error text (e.g. ``mf624[:/dev/uioN]``)."""

    def parse_arg(self, rest: str, spec: str) -> str | None:
        """The argument of ``spec`` (``rest``: the spec after the backend's name, ``""`` or starting with
        ``":"``); None when ``spec`` is not of this backend's syntax; ConfigError for a specific complaint."""

    def __call__(self, arg: str, cfg: Any) -> Backend:
        """The backend of argument ``arg`` on the ``[realtime]`` record ``cfg``, not yet opened."""


class BaseBackend:
    """Defaults shared by the backends (a backend needs only satisfy :class:`Backend`)."""

    name = "?"
    #: the ``--backend`` syntax, for the error text (e.g. ``mf624[:/dev/uioN]``)
    spec_syntax: ClassVar[str] = "?"
    #: the ``[realtime.<key>]`` table this backend reads (None: none)
    config_key: ClassVar[str | None] = None
    applies_disturbances = False
    state: np.ndarray | None = None
    hit: int = 0

    @classmethod
    def parse_arg(cls, rest: str, spec: str) -> str | None:
        """``NAME`` -> ``""``, ``NAME:ARG`` -> ``ARG``."""
        return rest[1:] if rest.startswith(":") else rest

    def section(self, cfg: Any) -> Any:
        """This backend's ``[realtime.<config_key>]`` record of the ``[realtime]`` record ``cfg`` (None: none)."""
        return getattr(cfg, self.config_key) if self.config_key else None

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
        """How the watchdog process drives the outputs safe by itself (``{}``: it cannot)."""
        return {}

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


#: backend name -> its class, a module holding it as ``BACKEND``, or such a module's dotted name (imported on use)
_REGISTRY: dict[str, str | ModuleType | BackendClass] = {}
_NAME = re.compile(r"[a-z][a-z0-9_-]*")


def _as_class(target: str | ModuleType | BackendClass) -> BackendClass:
    if isinstance(target, str):
        target = importlib.import_module(target)
    if isinstance(target, ModuleType):
        target = target.BACKEND
    return target


def register_backend(name: str, module_or_class: str | ModuleType | BackendClass, *, replace: bool = False) -> None:
    """Register the backend ``name``: the specs ``NAME...`` then open it (``ricsmc rt --backend``,
    :func:`ricsmc.rt.run_realtime`).

    ``module_or_class`` is the backend's class (:class:`BackendClass`: ``spec_syntax``, ``parse_arg`` and a
    constructor ``cls(arg, cfg)`` whose objects satisfy :class:`Backend`; :class:`BaseBackend` gives the
    defaults), a module holding it as ``BACKEND``, or that module's dotted name (imported when a spec names it).
    ``name`` is lower case (letters, digits, ``_``, ``-``); a registered name is refused unless ``replace``.
    """
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ConfigError(f"a backend name is lower case letters, digits, '_' or '-', got {short_repr(name)}")
    if name in _REGISTRY and not replace:
        raise ConfigError(f"backend {name!r} is registered already (replace=True replaces it)")
    if isinstance(module_or_class, str):
        try:
            found = bool(module_or_class) and importlib.util.find_spec(module_or_class) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            raise ConfigError(f"backend {name!r}: module {short_repr(module_or_class)} cannot be found")
    else:
        cls = _as_class(module_or_class)
        missing = [m for m in ("spec_syntax", "parse_arg") if not hasattr(cls, m)]
        if missing or not callable(cls):
            raise TypeError(f"backend {name!r}: {short_repr(cls)} is not a backend class (lacks "
                            f"{', '.join(missing) or '__call__'}; see ricsmc.rt.backends.BackendClass)")  # fmt: skip
    _REGISTRY[name] = module_or_class


def unregister_backend(name: str) -> None:
    """Remove the backend ``name`` from the registry (tests, a plug-in being reloaded)."""
    _REGISTRY.pop(name, None)


#: entry-point group of backends in other installed packages: ``NAME = "package.module"`` (a module defining
#: BACKEND)
ENTRY_POINTS = "ricsmc.backends"
_DISCOVERED = False


def discover() -> list[str]:
    """Register the backends that installed packages declare in the entry-point group ``ricsmc.backends``
    (once per process; the spec parser and :func:`backend_names` call it). Returns the names found; a plug-in
    that cannot be registered is reported by a warning naming it."""
    global _DISCOVERED
    _DISCOVERED = True
    return register_entry_points(ENTRY_POINTS, _REGISTRY, lambda module, name: register_backend(name, module))


def backend_names() -> list[str]:
    """Names of the registered backends (the shipped ones, registered ones and installed plug-ins)."""
    if not _DISCOVERED:
        discover()
    return list(_REGISTRY)


def backend_class(name: str) -> BackendClass:
    """The class of the registered backend ``name`` (its module imported on first use)."""
    try:
        return _as_class(_REGISTRY[name])
    except KeyError:
        raise ConfigError(f"no backend named {short_repr(name)}; registered: {', '.join(_REGISTRY)}") from None


def backend_syntaxes() -> list[str]:
    """The spec syntax of every registered backend, in registration order (imports each backend's module; one
    that fails to import is listed by name, marked unavailable)."""
    out = []
    for n in _REGISTRY:
        try:
            out.append(backend_class(n).spec_syntax)
        except Exception as exc:  # noqa: BLE001 - a broken plug-in must not hide the error being reported
            out.append(f"{n} (unavailable: {type(exc).__name__})")
    return out


def parse_spec(spec: str) -> tuple[str, str]:
    """``"udp://127.0.0.1:9000"`` -> ``("udp", "127.0.0.1:9000")``; ``"mf624:/dev/uio0"`` -> ``("mf624", ...)``.

    The name before the first ``:`` selects the backend (only its module is imported); the backend parses the
    rest. The error text lists every registered backend's syntax."""
    if isinstance(spec, str) and spec:
        name = spec.partition(":")[0]
        if name not in _REGISTRY and not _DISCOVERED:
            discover()
        if name in _REGISTRY:
            arg = backend_class(name).parse_arg(spec[len(name) :], spec)
            if arg is not None:
                return name, arg
    raise ConfigError(f"--backend must be one of {', '.join(backend_syntaxes())}; got {short_repr(spec)}")


def open_spec(spec: str | Backend, cfg: Any) -> Backend:
    """The backend named by ``spec`` (or ``spec`` itself when it is a backend), not yet opened."""
    if not isinstance(spec, str):
        if isinstance(spec, Backend):
            return spec
        missing = [m for m in _MEMBERS if not hasattr(spec, m)]
        raise ConfigError(f"--backend must be one of {', '.join(backend_syntaxes())} or a backend object; "
                          f"{short_repr(spec)} lacks {', '.join(missing)} (ricsmc.rt.backends.Backend)")  # fmt: skip
    name, arg = parse_spec(spec)
    return backend_class(name)(arg, cfg)


for _name in ("twin", "udp", "mf624"):
    register_backend(_name, f"{__name__}.{_name}")
del _name
