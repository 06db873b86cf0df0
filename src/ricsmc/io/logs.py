"""Run logs: the columns of a :class:`~ricsmc.sim.result.SimResult` plus the configuration they came from.

Formats
-------
parquet
    One column per signal (``SimResult.columns()`` order). The file's key-value metadata holds JSON strings
    under the keys ``ricsmc.scenario`` (resolved scenario dict), ``ricsmc.seed``, ``ricsmc.version``,
    ``ricsmc.controller``, ``ricsmc.law``, ``ricsmc.profile``, ``ricsmc.status``, ``ricsmc.message``,
    ``ricsmc.status_reasons``, ``ricsmc.true_plant`` (perturbed plant parameters), ``ricsmc.delta``
    (relative deviations), ``ricsmc.events``, ``ricsmc.every`` (periods per logged row), ``ricsmc.metrics``
    (the full-rate metrics rows of the run), ``ricsmc.inputs`` (the contents of every CSV file the scenario
    names, by dotted key, so that a replay is self-contained), ``ricsmc.incomplete`` and ``ricsmc.dtypes``.
csv
    The same metadata as ``# key: json`` comment lines, then a header line and the rows (17 significant
    digits, so floats round-trip exactly).
mat
    MATLAB file (scipy.io.savemat): one column vector per signal and a ``meta`` struct of JSON strings
    (keys without the ``ricsmc.`` prefix).
arrows
    Arrow IPC stream written while a run goes (:class:`ricsmc.io.stream.LogStream`): the same columns and
    metadata, ``incomplete`` true; what a killed run leaves behind.

:func:`read_log` returns ``(columns, metadata)`` with the metadata keys stripped of ``ricsmc.`` and the
JSON parsed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["write_log", "read_log", "LogReadError", "log_metadata", "stream_metadata", "embedded_inputs",
           "materialize_inputs", "FORMATS", "MAX_EMBED_BYTES"]  # fmt: skip

FORMATS = ("parquet", "csv", "mat")
PREFIX = "ricsmc."
MAX_EMBED_BYTES = 16 << 20  # CSV inputs larger than this are recorded by path and hash only


class LogReadError(ValueError):
    """A log that cannot be read: the message names the file and the problem (not found, unreadable, wrong
    schema)."""


def _json_float(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)  # "nan", "inf", "-inf": JSON has no such numbers
    return v


def _plain(v: Any) -> Any:
    """``v`` with numpy arrays and scalars turned into JSON values (dicts and sequences recursively)."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_plain(x) for x in v]
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float):
        return _json_float(v)
    return v if isinstance(v, (bool, int, str)) or v is None else str(v)


def _csv_paths(d: Any, prefix: str = "") -> list[tuple[str, str]]:
    """(dotted key, path) of every non-empty ``csv_path`` in a scenario dict."""
    out: list[tuple[str, str]] = []
    if isinstance(d, dict):
        for k, v in d.items():
            key = f"{prefix}.{k}" if prefix else str(k)
            if k == "csv_path" and isinstance(v, str) and v:
                out.append((key, v))
            else:
                out += _csv_paths(v, key)
    return out


def embedded_inputs(scenario: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The contents of the CSV files a scenario dict names: dotted key -> {path, sha256, text} (or error)."""
    out: dict[str, dict[str, Any]] = {}
    for key, path in _csv_paths(scenario):
        entry: dict[str, Any] = {"path": path}
        try:
            raw = Path(path).read_bytes()
            entry["sha256"] = hashlib.sha256(raw).hexdigest()
            if len(raw) <= MAX_EMBED_BYTES:
                entry["text"] = raw.decode("utf-8")
            else:
                entry["error"] = f"not embedded: {len(raw)} bytes > {MAX_EMBED_BYTES}"
        except (OSError, ValueError) as exc:
            entry["error"] = f"not embedded: {exc}"
        out[key] = entry
    return out


def materialize_inputs(scenario: dict[str, Any], inputs: dict[str, Any], folder: str | Path) -> dict[str, Any]:
    """A copy of ``scenario`` whose ``csv_path`` values point at the embedded ``inputs`` written to ``folder``.

    Raises ValueError naming the key when an input the scenario needs was not embedded.
    """
    import copy

    out = copy.deepcopy(scenario)
    folder = Path(folder)
    for i, (key, _path) in enumerate(_csv_paths(scenario)):
        entry = inputs.get(key) or {}
        if "text" not in entry:
            raise ValueError(f"input {key} was not embedded in the log ({entry.get('error', 'missing')})")
        f = folder / f"input{i}.csv"
        f.write_text(entry["text"], encoding="utf-8")
        node = out
        parts = key.split(".")
        for p in parts[:-1]:
            node = node[p]
        node[parts[-1]] = str(f)
    return out


def log_metadata(result: Any, every: int = 1) -> dict[str, Any]:
    """Metadata of a result (plain JSON-serialisable values, keys without prefix)."""
    from .._version import __version__

    scenario = result.scenario.to_dict()
    return {
        "scenario": scenario,
        "seed": int(result.seed),
        "version": __version__,
        "controller": result.controller,
        "law": getattr(result, "law", ""),
        "law_info": _plain(getattr(result, "law_info", {})),
        "profile": result.true_plant.profile,
        "status": result.status,
        "message": result.message,
        "status_reasons": list(getattr(result, "status_reasons", [])),
        "true_plant": dataclasses.asdict(result.true_plant),
        "delta": {k: float(v) for k, v in result.delta.items()},
        "events": [[float(t), str(m)] for t, m in result.events],
        "every": int(every) * int(getattr(result, "log_every", 1)),
        "metrics": [{k: _json_float(v) for k, v in r.items()} for r in getattr(result, "metrics", [])],
        "window_metrics": [{k: _json_float(v) for k, v in r.items()} for r in getattr(result, "window_metrics", [])],
        "step_metrics": [{k: _json_float(v) for k, v in r.items()} for r in getattr(result, "step_metrics", [])],
        "inputs": embedded_inputs(scenario),
        "incomplete": False,
        **dict(getattr(result, "extra_metadata", None) or {}),  # e.g. the real-time loop's "realtime" summary
    }


def stream_metadata(part: Any) -> dict[str, Any]:
    """Header metadata of a streamed log (:class:`ricsmc.io.stream.LogStream`): status ``interrupted``,
    ``incomplete`` true, until the final log replaces the stream."""
    from .stream import INCOMPLETE_MESSAGE

    cols = part.columns()
    meta = log_metadata(part)
    meta.update(status="interrupted", message=INCOMPLETE_MESSAGE, status_reasons=[INCOMPLETE_MESSAGE],
                incomplete=True, dtypes={k: str(v.dtype) for k, v in cols.items()})  # fmt: skip
    return meta


def _columns(result: Any, every: int) -> dict[str, np.ndarray]:
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    return {k: np.ascontiguousarray(v[::every]) for k, v in result.columns().items()}


def write_log(result: Any, path: str | Path, fmt: str = "parquet", every: int = 1) -> Path:
    """Write ``result`` (every ``every``-th sample) to ``path`` in format ``fmt``; returns the path.

    Parent folders are created. A path without a suffix gets ``.{fmt}``.
    """
    if fmt not in FORMATS:
        raise ValueError(f"log format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    path = Path(path)
    if not path.suffix:
        path = path.with_suffix(f".{fmt}")
    path.parent.mkdir(parents=True, exist_ok=True)
    cols = _columns(result, int(every))
    meta = log_metadata(result, int(every))
    meta["dtypes"] = {k: str(v.dtype) for k, v in cols.items()}
    tmp = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        _write(tmp, fmt, cols, meta)
        os.replace(tmp, path)  # atomic: a reader never sees a half-written log where a good one was
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _write(path: Path, fmt: str, cols: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    if fmt == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.table(cols)
        kv = {f"{PREFIX}{k}".encode(): json.dumps(v).encode() for k, v in meta.items()}
        pq.write_table(table.replace_schema_metadata(kv), path, write_page_checksum=True)  # flipped bits are found
    elif fmt == "csv":
        names = list(cols)
        with path.open("w", newline="") as fh:
            for k, v in meta.items():
                fh.write(f"# {PREFIX}{k}: {json.dumps(v)}\n")
            fh.write(",".join(names) + "\n")
            data = np.column_stack([cols[k].astype(np.float64) for k in names]) if names else np.zeros((0, 0))
            np.savetxt(fh, data, delimiter=",", fmt="%.17g")
    else:
        import scipy.io

        mdict: dict[str, Any] = {k: v.reshape(-1, 1) for k, v in cols.items()}
        mdict["meta"] = {k: json.dumps(v) for k, v in meta.items()}
        scipy.io.savemat(path, mdict, do_compression=True)


def _parse_meta(raw: dict[str, str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in raw.items():
        key = k[len(PREFIX) :] if k.startswith(PREFIX) else k
        try:
            out[key] = json.loads(v)
        except json.JSONDecodeError:
            out[key] = v
    return out


def _restore_dtypes(cols: dict[str, np.ndarray], meta: dict[str, Any]) -> dict[str, np.ndarray]:
    dtypes = meta.get("dtypes") or {}
    return {k: v.astype(dtypes[k]) if k in dtypes else v for k, v in cols.items()}


def read_log(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read a log written by :func:`write_log`: ``(columns, metadata)``, format from the file suffix.

    Raises :class:`LogReadError` naming the file for a missing file, an unknown suffix, a file its format's
    reader rejects (truncated, flipped bits) and a wrong schema: every column must be one-dimensional,
    numeric and as long as ``t``, and the metadata a table.
    """
    if not isinstance(path, (str, Path)) or not str(path):
        raise LogReadError(f"log path must be a file path, got {path!r:.80}")
    path = Path(path)
    if not path.exists():
        raise LogReadError(f"{path}: not found")
    if not path.is_file():
        raise LogReadError(f"{path}: not a file")
    try:
        cols, meta = _read_any(path)
    except LogReadError:
        raise
    except Exception as exc:  # noqa: BLE001 -- pyarrow, scipy.io, zlib and numpy raise many kinds on bad bytes
        what = str(exc).splitlines()[0][:200] if str(exc) else ""
        raise LogReadError(f"{path}: cannot be read as a {path.suffix or 'suffix-less'} log "
                           f"({type(exc).__name__}{': ' + what if what else ''})") from None  # fmt: skip
    _check_schema(path, cols, meta)
    return cols, meta


def _check_schema(path: Path, cols: dict[str, np.ndarray], meta: Any) -> None:
    if not isinstance(meta, dict):
        raise LogReadError(f"{path}: its metadata is not a table")
    if "t" not in cols:
        raise LogReadError(f"{path}: no column t (a ricsmc log has t, psi_meas, phi_meas, u1, ...)")
    n = None
    for name, v in cols.items():
        v = np.asarray(v)
        if v.ndim != 1 or v.dtype.kind not in "biuf":
            what = "non-numeric values (text or lists)" if v.dtype.kind in "OUS" else f"{v.dtype} values"
            raise LogReadError(f"{path}: column {name} holds {what}; a log column is one number per row")
        if n is None:
            n = v.shape[0]
        elif v.shape[0] != n:
            raise LogReadError(f"{path}: column {name} has {v.shape[0]} rows, the first column {n}")
    if not n:
        raise LogReadError(f"{path}: holds no rows")


def _read_any(path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    suffix = path.suffix.lower()
    if suffix == ".arrows":
        from .stream import read_stream

        cols, raw, truncated = read_stream(path)
        meta = _parse_meta(raw)
        meta["incomplete"] = True
        meta["truncated"] = truncated
        return cols, meta
    if suffix == ".parquet":
        import pyarrow.parquet as pq

        table = pq.read_table(path, page_checksum_verification=True)  # pages of older logs have none: not checked
        raw = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()}
        cols = {name: table.column(name).to_numpy() for name in table.column_names}
        return cols, _parse_meta(raw)
    if suffix == ".csv":
        raw = {}
        with path.open() as fh:
            line = fh.readline()
            while line.startswith("#"):
                key, _, value = line[1:].strip().partition(": ")
                raw[key] = value
                line = fh.readline()
            names = line.strip().split(",")
            with warnings.catch_warnings():  # an empty body: "holds no rows" below, not numpy's warning
                warnings.simplefilter("ignore", UserWarning)
                data = np.loadtxt(fh, delimiter=",", ndmin=2)
        meta = _parse_meta(raw)
        if data.size == 0:
            data = np.zeros((0, len(names)))
        cols = {n: data[:, i] for i, n in enumerate(names)}
        return _restore_dtypes(cols, meta), meta
    if suffix == ".mat":
        import scipy.io

        m = scipy.io.loadmat(path, squeeze_me=True, chars_as_strings=True)
        meta_raw = m.pop("meta")
        raw = {name: str(meta_raw[name].item()) for name in meta_raw.dtype.names}
        meta = _parse_meta(raw)
        cols = {k: np.atleast_1d(np.asarray(v)) for k, v in m.items() if not k.startswith("__")}
        return _restore_dtypes(cols, meta), meta
    raise LogReadError(f"{path}: unknown log suffix {suffix!r} (expected .parquet, .csv, .mat, .arrows)")


def _unjson(v: Any) -> Any:
    if isinstance(v, str) and v in ("nan", "inf", "-inf"):
        return float(v)
    return v


def __getattr__(name: str) -> Any:
    """``read_result`` moved to :func:`ricsmc.sim.result.read_result` (alias kept; CHANGELOG.md, 0.3): the log
    module reads files, the result record lives with the simulator."""
    if name == "read_result":
        import importlib

        return importlib.import_module("ricsmc.sim.result").read_result
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
