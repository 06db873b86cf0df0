"""Control laws: one module per law, named in one table.

A law module owns its config record (TOML ``[controllers.NAME]`` with ``kind = "..."``), its
``design(cfg, model, Ts) -> Design`` and its ``step`` (contract in :mod:`ricsmc.laws._spec`), and exports
one :class:`Law` named ``LAW``. Adding a law is one module plus one line in ``_MODULES`` (and a preset).
"""

from __future__ import annotations

import importlib

from .._config import ConfigError, short_repr
from ._spec import DIAG_NAMES, ND, Design, DesignModel, Law

__all__ = ["get_law", "law_kinds", "all_laws", "Law", "Design", "DesignModel", "ND", "DIAG_NAMES"]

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

_CACHE: dict[str, Law] = {}


def law_kinds() -> list[str]:
    """Kinds of the registered laws."""
    return list(_MODULES)


def get_law(kind: str, path: str = "kind") -> Law:
    """The registered law ``kind`` (ConfigError naming ``path`` and the choices otherwise)."""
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
