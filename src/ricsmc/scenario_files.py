"""Where a scenario's TOML comes from: the shipped scenario names and the checks of a scenario reference.

Light on purpose (the standard library and :mod:`ricsmc._config` only): a command can refuse an unknown
scenario name before it imports the records, the laws and the compiled parts (:func:`check_ref`; issue 15's
cold start). :mod:`ricsmc.scenario` reads the files through the same functions.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

from ._config import ConfigError, short_repr

__all__ = ["list_scenarios", "check_ref", "resolve", "is_shipped", "shipped_file", "probe"]


def shipped_file(name: str) -> Any:
    return resources.files("ricsmc") / "scenarios" / f"{name}.toml"


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios."""
    d = resources.files("ricsmc") / "scenarios"
    return sorted(p.name[:-5] for p in d.iterdir() if p.name.endswith(".toml") and p.name != "controllers.toml")


def is_shipped(name: str) -> bool:
    return ("/" not in name and "\\" not in name and not name.endswith(".toml") and name != "controllers"
            and shipped_file(name).is_file())  # fmt: skip


def probe(p: Path, text: str) -> Path:
    """The resolved scenario file ``p`` (ConfigError when it is missing, a log, or not a regular file)."""
    if "\0" in text:
        raise ConfigError(f"scenario path {text[:80]!r} contains a NUL character")
    try:
        exists = p.exists()
        if not exists and "/" not in text and not text.endswith(".toml"):
            raise ConfigError(f"unknown scenario {short_repr(text)}; shipped scenarios: {', '.join(list_scenarios())}")
        if p.suffix.lower() in (".parquet", ".csv", ".mat", ".arrow", ".arrows"):
            raise ConfigError(f"scenario file {text!r} is a log, not a scenario (scenarios are .toml files)")
        if not exists:
            raise ConfigError(f"scenario file {str(p)!r} does not exist")
        if not p.is_file():
            raise ConfigError(f"scenario file {str(p)!r} is not a regular file")
        return p.resolve()
    except OSError as exc:  # e.g. a name too long for the file system
        raise ConfigError(f"scenario file {text[:120]!r} cannot be opened: {exc.strerror or exc}") from None


def resolve(ref: Any, origin: Path | None = None, what: str = "scenario") -> tuple[Any, bool]:
    """What the scenario reference ``ref`` names: ``(file, True)`` for a shipped scenario (a name with no path
    separator and no ``.toml`` suffix), else ``(resolved path, False)``, a relative path taken from ``origin``
    (the including file's folder) or the working directory. ConfigError naming ``what`` when it is neither."""
    if not isinstance(ref, (str, Path)) or not str(ref):
        raise ConfigError(f"{what} must be a scenario name or a file path, got {short_repr(ref)}")
    text = str(ref)
    if isinstance(ref, str) and "\0" not in text and len(text) < 256 and is_shipped(text):
        return shipped_file(text), True
    p = Path(text)
    if not p.is_absolute() and origin is not None:
        p = origin / p
    return probe(p, text), False


def check_ref(ref: Any) -> None:
    """Raise the loader's ConfigError now when the scenario reference ``ref`` names neither a shipped scenario
    nor a readable scenario file (nothing is parsed or built)."""
    resolve(ref)
