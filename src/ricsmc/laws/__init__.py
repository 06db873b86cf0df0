"""Control laws: one module per law, named in one table.

A law module owns its config record (TOML ``[controllers.NAME]`` with ``kind = "..."``), its
``design(cfg, model, Ts) -> Design`` and its ``step`` (contract in :mod:`ricsmc.laws._spec`), and exports
one :class:`Law` named ``LAW``. Adding a law is one module plus one line in ``_MODULES`` (and a preset); a law
defined outside the package is one module plus :func:`register_law` (docs/architecture.md).
"""

from __future__ import annotations

import importlib

from .._config import ConfigError, register_entry_points, short_repr
from ._spec import DIAG_NAMES, ND, Design, DesignModel, Law

__all__ = ["get_law", "law_kinds", "all_laws", "register_law", "discover", "registrations", "restore_registrations",
           "Law", "Design", "DesignModel", "ND", "DIAG_NAMES"]  # fmt: skip

#: law kind -> module defining ``LAW``
_MODULES: dict[str, str] = {
    "ric-ismc": "ricsmc.laws.ric_ismc",
    "ric-ismc-aware": "ricsmc.laws.ric_ismc_aware",
    "dob-smc": "ricsmc.laws.dob_smc",
    "open-loop": "ricsmc.laws.open_loop",
    "pid": "ricsmc.laws.pid",
    "dob": "ricsmc.laws.dob",
    "fuzzy": "ricsmc.laws.fuzzy",
    "lqg": "ricsmc.laws.lqg",
    "plq": "ricsmc.laws.plq",
    "mpc": "ricsmc.laws.mpc",
}

_SHIPPED = dict(_MODULES)
_CACHE: dict[str, Law] = {}


#: entry-point group of laws in other installed packages: ``KIND = "package.module"`` (a module defining LAW)
ENTRY_POINTS = "ricsmc.laws"
_DISCOVERED = False


def discover() -> list[str]:
    """Register the laws that installed packages declare in the entry-point group ``ricsmc.laws`` (once per
    process; :func:`get_law` and :func:`law_kinds` call it when needed). Returns the kinds found. A plug-in
    that fails to register is reported by a warning naming it, and the shipped laws stay usable."""
    global _DISCOVERED
    _DISCOVERED = True
    return register_entry_points(ENTRY_POINTS, _MODULES, register_law)


def law_kinds() -> list[str]:
    """Kinds of the registered laws (the shipped ones, those of :func:`register_law` and of installed plug-ins)."""
    if not _DISCOVERED:
        discover()
    return list(_MODULES)


def get_law(kind: str, path: str = "kind") -> Law:
    """The registered law ``kind`` (ConfigError naming ``path`` and the choices otherwise)."""
    if isinstance(kind, str) and kind not in _MODULES and not _DISCOVERED:
        discover()
    if not isinstance(kind, str) or kind not in _MODULES:
        raise ConfigError(f"{path} must be one of {', '.join(_MODULES)}; got {short_repr(kind)}")
    if kind not in _CACHE:
        law = importlib.import_module(_MODULES[kind]).LAW
        if law.kind != kind:
            raise RuntimeError(f"law module {_MODULES[kind]} registers kind {law.kind!r}, expected {kind!r}")
        _CACHE[kind] = law
    return _CACHE[kind]


def all_laws() -> list[Law]:
    """Every registered law (imports each module)."""
    return [get_law(k) for k in _MODULES]


def register_law(module: str, kind: str | None = None, *, replace: bool = False) -> Law:
    """Register the law defined by ``LAW`` in the importable module ``module`` (absolute import path, e.g. a
    module of another package) under its kind, and return it.

    The module is imported now and its ``LAW`` checked: a :class:`Law` whose ``module`` is ``module`` (the compiled
    loop binds its ``step`` by that import path) and whose kind is ``kind`` when given. A kind already registered
    is refused unless ``replace``. After registration the kind works wherever a shipped one does: in a
    scenario's ``[controllers.NAME]``, ``simulate``, ensembles (workers import the module by its path) and the CLI.
    """
    if not isinstance(module, str) or not module:
        raise ConfigError(f"register_law: module must be an import path, got {short_repr(module)}")
    try:
        law = importlib.import_module(module).LAW
    except Exception as exc:  # noqa: BLE001 - any failure to import the user's module is reported as such
        raise ConfigError(f"register_law: {module!r} must be importable and define LAW "
                          f"({type(exc).__name__}: {str(exc)[:200]})") from None  # fmt: skip
    if not isinstance(law, Law):
        raise ConfigError(f"register_law: {module}.LAW must be a ricsmc.laws.Law, got {type(law).__name__}")
    if not isinstance(law.kind, str) or not law.kind:
        raise ConfigError(f"register_law: {module}.LAW.kind must be a non-empty string, got {short_repr(law.kind)}")
    if kind is not None and law.kind != kind:
        raise ConfigError(f"register_law: {module}.LAW has kind {law.kind!r}, expected {kind!r}")
    fields = getattr(law.config, "__dataclass_fields__", {})
    if "kind" not in fields or fields["kind"].default != law.kind:
        raise ConfigError(f"register_law: {module}.LAW.config must be a dataclass whose field 'kind' defaults to "
                          f"{law.kind!r} (the [controllers.NAME] table's kind)")  # fmt: skip
    if law.compiled and not hasattr(law.step, "py_func"):
        raise ConfigError(f"register_law: {module}.LAW.compiled is True but its step is not a numba function "
                          f"(decorate it with @numba.njit, or set compiled=False for a Python step)")  # fmt: skip
    if law.kind in _SHIPPED and _SHIPPED[law.kind] != module:
        raise ConfigError(f"register_law: kind {law.kind!r} is shipped ({_SHIPPED[law.kind]}): the presets of "
                          f"scenarios/controllers.toml use it; register your law under another kind")  # fmt: skip
    if law.module != module:
        raise ConfigError(f"register_law: {module}.LAW.module must be {module!r} (the compiled loop imports the "
                          f"step from there), got {law.module!r}")  # fmt: skip
    if law.kind in _MODULES and _MODULES[law.kind] != module and not replace:
        raise ConfigError(f"register_law: kind {law.kind!r} is already registered by {_MODULES[law.kind]}")
    _MODULES[law.kind] = module
    _CACHE[law.kind] = law
    return law


def registrations() -> tuple[tuple[str, str], ...]:
    """(kind, module) of every law registered beyond the shipped ones: what a worker process needs to register
    them again (ensembles pass it along). The module must be importable there too: a worker process starts with
    the parent's ``sys.path``; a Dask worker elsewhere needs the package installed."""
    return tuple((k, m) for k, m in _MODULES.items() if _SHIPPED.get(k) != m)


def restore_registrations(regs: tuple[tuple[str, str], ...]) -> None:
    """Register ``regs`` (from :func:`registrations` of another process) in this one."""
    for kind, module in regs:
        if _MODULES.get(kind) != module:
            register_law(module, kind, replace=True)
