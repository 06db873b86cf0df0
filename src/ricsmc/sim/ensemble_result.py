"""The result of an ensemble: one table row per run and axis, percentiles, failure rate, Parquet I/O."""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._config import ConfigError, to_dict
from ..metrics import METRIC_KEYS, WINDOW_KEYS
from ..scenario import Scenario

__all__ = ["EnsembleResult", "METRIC_UNITS", "column_units", "AXES"]

FINISHED = ("ok", "degraded")  # statuses of runs that ran to the end
AXES = ("psi", "phi")
PREFIX = "ricsmc."

#: unit of every metric column (definitions in :mod:`ricsmc.metrics`)
METRIC_UNITS = {
    "iae": "rad*s", "ise": "rad^2*s", "itae": "rad*s^2", "rms_error": "rad", "max_abs_error": "rad",
    "overshoot": "%", "settling_time": "s", "ss_error": "rad", "control_tv": "MU/s", "control_energy": "MU^2*s",
    "sat_fraction": "1", "hf_rms": "MU", "stop_time": "s", "sliding_fraction": "1",
}  # fmt: skip
_STRINGS = ("axis", "status", "message", "log")
_INTS = ("run", "seed", "design_row")


def column_units(params: Sequence[str], design: bool = False) -> dict[str, str]:
    """Unit of every column of the table, in column order (``""`` for labels)."""
    return {
        "run": "", "seed": "", "axis": "", "status": "", "message": "",
        **{k: METRIC_UNITS[k] for k in METRIC_KEYS},
        **{f"delta_{p}": "1" for p in params},
        "wall_time": "s", "log": "", "loop_time": "s",
        **({"design_row": ""} if design else {}),
    }  # fmt: skip


@dataclass
class EnsembleResult:
    """Runs of one scenario and controller over many seeds.

    ``columns`` maps each column name to an array with two rows per run (axis psi, then phi), sorted by
    ``run``; see ``docs/ensemble.md`` for the columns and their units. ``scenario`` is the resolved scenario
    the runs used (its ``uncertainty`` is the one drawn from), so ``simulate(scenario, controller, seed=s)``
    reproduces the row of seed ``s``.
    """

    scenario: Scenario
    controller: str
    columns: dict[str, np.ndarray]
    wall_time: float = 0.0  # s, the whole ensemble
    backend: str = ""
    design: str = ""  # "" (draws per seed), "vertices", "lhs" or "random" (ricsmc.sim.designs)

    @property
    def params(self) -> tuple[str, ...]:
        """The uncertain parameters (columns ``delta_<name>``)."""
        return tuple(k[6:] for k in self.columns if k.startswith("delta_"))

    @property
    def n_runs(self) -> int:
        return int(self.columns["run"].size // 2)

    @property
    def seeds(self) -> np.ndarray:
        """(n_runs,) seed of each run."""
        return self.columns["seed"][::2]

    @property
    def statuses(self) -> np.ndarray:
        """(n_runs,) status of each run."""
        return self.columns["status"][::2]

    @property
    def finished(self) -> np.ndarray:
        """(n_runs,) True where the run finished (status ``ok`` or ``degraded``, :mod:`ricsmc.status`)."""
        return np.isin(self.statuses, FINISHED)

    @property
    def failure_rate(self) -> float:
        """Fraction of runs that did not finish (diverged, error, crashed, interrupted)."""
        return float(np.mean(~self.finished)) if self.n_runs else math.nan

    @property
    def degraded_rate(self) -> float:
        """Fraction of runs that finished ``degraded`` (stop contact, saturation, not settled)."""
        return float(np.mean(self.statuses == "degraded")) if self.n_runs else math.nan

    def failures(self) -> list[dict[str, Any]]:
        """Run, seed, status and message of every run that did not finish."""
        c = self.columns
        return [{"run": int(c["run"][i]), "seed": int(c["seed"][i]), "status": str(c["status"][i]),
                 "message": str(c["message"][i])}
                for i in range(0, c["run"].size, 2) if c["status"][i] not in FINISHED]  # fmt: skip

    def column(self, name: str, axis: str) -> np.ndarray:
        """(n_runs,) values of column ``name`` on ``axis`` (psi or phi)."""
        if name not in self.columns:
            raise ConfigError(f"column must be one of {', '.join(self.columns)}; got {name!r}")
        if axis not in AXES:
            raise ConfigError(f"axis must be psi or phi, got {axis!r}")
        return self.columns[name][AXES.index(axis) :: 2]

    def percentiles(self, metric: str, axis: str, q: Sequence[float] = (5, 50, 95),
                    include_failed: bool = False) -> dict[float, float]:  # fmt: skip
        """Percentiles ``q`` [%] of ``metric`` on ``axis`` over the finished runs (every run with
        ``include_failed``), ignoring NaN (a metric undefined for a run); NaN when no run qualifies."""
        if metric not in METRIC_KEYS:
            raise ConfigError(f"metric must be one of {', '.join(METRIC_KEYS)}; got {metric!r}")
        try:
            qs = [float(v) for v in np.atleast_1d(np.asarray(q, dtype=np.float64))]
        except (TypeError, ValueError):
            raise ConfigError(f"q must be percentiles in [0, 100], got {q!r}") from None
        if not qs or not all(0.0 <= v <= 100.0 for v in qs):
            raise ConfigError(f"q must be percentiles in [0, 100], got [{', '.join(f'{v:g}' for v in qs)}]")
        values = self.column(metric, axis)
        if not include_failed:
            values = values[self.finished]
        values = values[~np.isnan(values)]
        if values.size == 0:
            return dict.fromkeys(qs, math.nan)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # inf metrics (a step that never settles)
            out = np.percentile(values, qs)
        return {k: float(v) for k, v in zip(qs, out, strict=True)}

    def rows(self) -> Iterator[dict[str, Any]]:
        """The table row by row, as dicts."""
        for i in range(self.columns["run"].size):
            yield {k: v[i] if v.dtype == object else v[i].item() for k, v in self.columns.items()}

    # ------------------------------------------------------------------------------------------ Parquet
    def metadata(self) -> dict[str, Any]:
        """What the Parquet file stores beside the table (JSON values, keys without the ``ricsmc.`` prefix)."""
        from .._version import __version__

        cfg = self.scenario.controller_config(self.controller)
        return {
            "kind": "ensemble",
            "version": __version__,
            "scenario": self.scenario.to_dict(),
            "controller": self.controller,
            "controller_config": to_dict(cfg),
            "n_runs": self.n_runs,
            "failure_rate": self.failure_rate,
            "degraded_rate": self.degraded_rate,
            "wall_time": self.wall_time,
            "backend": self.backend,
            "design": self.design,
            "units": column_units(self.params, "design_row" in self.columns),
        }

    def to_arrow(self) -> Any:
        """The table as a ``pyarrow.Table`` with :meth:`metadata` in its schema."""
        import pyarrow as pa

        arrays = {k: pa.array(list(v), type=pa.string()) if k in _STRINGS else pa.array(v)
                  for k, v in self.columns.items()}  # fmt: skip
        kv = {f"{PREFIX}{k}".encode(): json.dumps(v).encode() for k, v in self.metadata().items()}
        return pa.table(arrays).replace_schema_metadata(kv)

    def to_parquet(self, path: str | Path) -> Path:
        """Write the table to ``path`` (Parquet; parent folders created); returns the path."""
        import pyarrow.parquet as pq

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(self.to_arrow(), path, write_page_checksum=True)
        return path

    @classmethod
    def read_parquet(cls, path: str | Path) -> EnsembleResult:
        """An ensemble written by :meth:`to_parquet`."""
        import pyarrow.parquet as pq

        from ..scenario import scenario_from_dict

        table = pq.read_table(path, page_checksum_verification=True)
        meta = {k.decode()[len(PREFIX) :]: json.loads(v) for k, v in (table.schema.metadata or {}).items()
                if k.decode().startswith(PREFIX)}  # fmt: skip
        if meta.get("kind") != "ensemble":
            raise ValueError(f"{str(path)!r} is not a ricsmc ensemble table (metadata ricsmc.kind missing)")
        cols: dict[str, np.ndarray] = {}
        for name in table.column_names:
            col = table.column(name)
            if name in _STRINGS:
                cols[name] = np.array(col.to_pylist(), dtype=object)
            else:
                cols[name] = col.to_numpy()
        return cls(scenario_from_dict(meta["scenario"]), meta["controller"], cols, float(meta["wall_time"]),
                   meta["backend"], str(meta.get("design", "")))  # fmt: skip


def build_columns(records: Sequence[Any], params: Sequence[str], windows: Sequence[str] = ()) -> dict[str, np.ndarray]:
    """Table columns from :class:`~ricsmc.sim._ensemble_workers.RunRecord` objects (sorted by run)."""
    recs = sorted(records, key=lambda r: r.run)
    n = len(recs)

    def twice(values: list[Any], dtype: Any) -> np.ndarray:
        return np.repeat(np.array(values, dtype=dtype), 2)

    cols: dict[str, np.ndarray] = {
        "run": twice([r.run for r in recs], np.int64),
        "seed": twice([r.seed for r in recs], np.int64),
        "axis": np.array(list(AXES) * n, dtype=object),
        "status": twice([r.status for r in recs], object),
        "message": twice([r.message for r in recs], object),
    }
    metrics = np.stack([r.metrics for r in recs]) if n else np.zeros((0, 2, len(METRIC_KEYS)))
    for j, k in enumerate(METRIC_KEYS):
        cols[k] = np.ascontiguousarray(metrics[:, :, j].reshape(-1))
    for w, name in enumerate(windows):  # evaluation windows: columns "WINDOW.KEY" (e.g. after_ballast.iae)
        for j, k in enumerate(WINDOW_KEYS):
            vals = [r.windows[w, :, j] if r.windows is not None else (np.nan, np.nan) for r in recs]
            cols[f"{name}.{k}"] = np.ascontiguousarray(np.asarray(vals, dtype=np.float64).reshape(-1))
    delta = np.stack([r.delta for r in recs]) if n else np.zeros((0, len(params)))
    for j, p in enumerate(params):
        cols[f"delta_{p}"] = np.repeat(delta[:, j], 2)
    cols["wall_time"] = twice([r.wall_time for r in recs], np.float64)
    cols["log"] = twice([r.log for r in recs], object)
    cols["loop_time"] = twice([r.loop_time for r in recs], np.float64)
    return cols
