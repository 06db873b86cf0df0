"""Typed, frozen, validated configuration records.

Every configuration record is a frozen dataclass whose fields carry metadata made by :func:`param`:
a unit, a closed range ``[lo, hi]``, a one-line doc and, where no public source gives the value, an
``estimate`` flag. :func:`build` turns a plain mapping (as read from TOML) into such a record and rejects
unknown keys and out-of-range values with a message that names the dotted field path, the allowed range
and the value it got, e.g. ``plant.T1 must be in [0.001, 10] s, got -1``.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any

__all__ = ["ConfigError", "param", "build", "to_dict", "describe", "replace_path", "short_repr"]


class ConfigError(ValueError):
    """A configuration value or key is invalid; the message names the field."""


def param(
    default: Any,
    unit: str = "",
    lo: float | None = None,
    hi: float | None = None,
    doc: str = "",
    *,
    estimate: bool = False,
    choices: tuple[str, ...] | None = None,
    open_lo: bool = False,
) -> Any:
    """Declare a configuration field with its unit, bounds and doc string."""
    meta = {
        "unit": unit,
        "lo": lo,
        "hi": hi,
        "doc": doc,
        "estimate": estimate,
        "choices": choices,
        "open_lo": open_lo,
    }
    if isinstance(default, (list, dict)):
        raise TypeError("mutable defaults are not allowed")
    if dataclasses.is_dataclass(default):
        return dataclasses.field(default_factory=lambda: default, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _range_text(meta: Mapping[str, Any]) -> str:
    lo, hi = meta.get("lo"), meta.get("hi")
    left = "(" if meta.get("open_lo") else "["
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    return f"{left}{lo_s}, {hi_s}]{unit}"


def short_repr(value: Any, limit: int = 80) -> str:
    """``repr(value)`` cut to about ``limit`` characters; never fails (huge integers, odd objects)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 256:
        return f"an integer of about {int(value.bit_length() * 0.30103) + 1} digits"
    try:
        text = repr(value)
    except Exception:  # e.g. a list holding an integer beyond the str conversion limit
        return f"a {type(value).__name__} that cannot be shown"
    return text if len(text) <= limit else text[: limit - 20] + f"... ({len(text)} characters)"


_short = short_repr


def _check_number(path: str, value: Any, meta: Mapping[str, Any], want_int: bool) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{path} must be a number, got {_short(value)}")
    try:
        as_float = float(value)
    except OverflowError:
        digits = int(int(value).bit_length() * 0.30103) + 1
        raise ConfigError(f"{path} must be in {_range_text(meta)}, got an integer of about {digits} digits") from None
    if want_int and not as_float.is_integer():
        raise ConfigError(f"{path} must be an integer, got {value!r}")
    if not math.isfinite(as_float):
        raise ConfigError(f"{path} must be finite, got {value!r}")
    lo, hi = meta.get("lo"), meta.get("hi")
    bad = (lo is not None and (value < lo or (meta.get("open_lo") and value == lo))) or (hi is not None and value > hi)
    if bad:
        raise ConfigError(f"{path} must be in {_range_text(meta)}, got {value!r}")
    return int(value) if want_int else as_float


def _coerce(path: str, tp: Any, value: Any, meta: Mapping[str, Any]) -> Any:
    origin = typing.get_origin(tp)
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{path} must be a table, got {_short(value)}")
        return build(tp, value, path)
    if tp is float:
        return _check_number(path, value, meta, want_int=False)
    if tp is int:
        return _check_number(path, value, meta, want_int=True)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{path} must be true or false, got {_short(value)}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{path} must be a string, got {_short(value)}")
        choices = meta.get("choices")
        if choices and value not in choices:
            raise ConfigError(f"{path} must be one of {', '.join(choices)}; got {_short(value)}")
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{path} must be an array, got {_short(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(f"{path}[{i}]", args[0], v, meta) for i, v in enumerate(value))
        if len(args) != len(value):
            raise ConfigError(f"{path} must have {len(args)} elements, got {len(value)}")
        return tuple(_coerce(f"{path}[{i}]", a, v, meta) for i, (a, v) in enumerate(zip(args, value, strict=True)))
    if origin in (typing.Union, types.UnionType):
        members = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _coerce(path, members[0], value, meta)
    raise TypeError(f"unsupported config type {tp!r} at {path}")


def build(cls: type, data: Mapping[str, Any], path: str = "",
          hooks: Mapping[str, Any] | None = None) -> Any:  # fmt: skip
    """Build the frozen record ``cls`` from ``data``, validating every key.

    Missing keys take their defaults; unknown keys raise :class:`ConfigError` listing the allowed ones.
    ``hooks`` maps a field name to ``fn(value, path) -> value`` for fields the caller builds itself.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path or cls.__name__} must be a table, got {_short(data)}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(str(k) for k in set(data) - set(fields))
    if unknown:
        where = path or cls.__name__
        raise ConfigError(f"unknown key {_short(unknown[0])} in {where}; allowed keys: {', '.join(sorted(fields))}")
    kwargs = {}
    for name, value in data.items():
        sub = f"{path}.{name}" if path else name
        if hooks and name in hooks:
            kwargs[name] = hooks[name](value, sub)
        else:
            kwargs[name] = _coerce(sub, hints[name], value, fields[name].metadata)
    obj = cls(**kwargs)
    # defaults are validated too: a default out of its own range is a programming error
    check = getattr(obj, "check", None)
    if check is not None:
        check(path or cls.__name__)
    return obj


def to_dict(obj: Any) -> Any:
    """Plain nested dict/list form of a record (TOML/JSON serialisable)."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple):
        return [to_dict(v) for v in obj]
    return obj


def describe(cls: type, prefix: str = "") -> list[dict[str, Any]]:
    """Rows (key, type, default, unit, range, doc, estimate) for documentation tables."""
    rows = []
    hints = typing.get_type_hints(cls)
    inst = cls()
    for f in dataclasses.fields(cls):
        key = f"{prefix}{f.name}"
        tp = hints[f.name]
        if isinstance(tp, type) and dataclasses.is_dataclass(tp):
            rows += describe(tp, key + ".")
            continue
        m = f.metadata
        rng = ""
        if m.get("choices"):
            rng = " | ".join(m["choices"])
        elif m.get("lo") is not None or m.get("hi") is not None:
            rng = _range_text({**m, "unit": ""})
        rows.append(
            {
                "key": key,
                "type": getattr(tp, "__name__", str(tp)),
                "default": to_dict(getattr(inst, f.name)),
                "unit": m.get("unit", ""),
                "range": rng,
                "doc": m.get("doc", ""),
                "estimate": bool(m.get("estimate")),
            }
        )
    return rows


def replace_path(obj: Any, dotted: str, value: Any) -> Any:
    """Return a copy of nested record ``obj`` with the field at ``dotted`` (``a.b.c``) replaced and validated."""
    head, _, rest = dotted.partition(".")
    names = {f.name for f in dataclasses.fields(obj)}
    if head not in names:
        raise ConfigError(f"unknown key {head!r}; allowed keys: {', '.join(sorted(names))}")
    if rest:
        return dataclasses.replace(obj, **{head: replace_path(getattr(obj, head), rest, value)})
    data = to_dict(obj)
    data[head] = value
    return build(type(obj), data)


def register_entry_points(group: str, known: Any, register: Any) -> list[str]:
    """Call ``register(module, name)`` for every entry point ``name = "module"`` of ``group`` in the installed
    packages whose name is not in ``known``; the names registered. One that fails with a ConfigError is
    reported by a warning naming it (a broken plug-in must not stop the shipped parts)."""
    import warnings
    from importlib.metadata import entry_points

    found = []
    for ep in entry_points(group=group):
        if ep.name in known:
            continue
        try:
            register(ep.value.partition(":")[0], ep.name)
            found.append(ep.name)
        except ConfigError as exc:
            warnings.warn(f"entry point {ep.name} = {ep.value!r} ({group}) not registered: {exc}", stacklevel=3)
    return found
