"""The report's files beside the page: CSV tables (floats by repr, so a rebuilt report is byte-identical) and
the vertex maps of the vertex ensembles."""

from __future__ import annotations

import csv
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..metrics import METRIC_COLUMNS

__all__ = ["write_csv", "write_metrics_csv", "write_vertex_maps", "vertex_stem"]


def _fmt(v: Any) -> str:
    return repr(float(v)) if isinstance(v, float) else str(v)


def write_csv(path: Path, rows: Sequence[Mapping[str, Any]], first: Sequence[str] = ()) -> Path:
    """Write rows: ``first`` columns, then other keys in order of appearance; floats by repr."""
    cols = list(first)
    for r in rows:
        cols += [k for k in r if k not in cols]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([_fmt(r.get(c, "")) for c in cols])
    return path


def write_metrics_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> Path:
    """Write metrics rows: ``METRIC_COLUMNS`` first, then other keys in order of appearance; floats by repr."""
    return write_csv(path, rows, METRIC_COLUMNS)


def vertex_stem(scenario: str, controller: str) -> str:
    """Stem of the vertex map files of one vertex ensemble: ``vertices_{scenario}__{controller}``."""
    return re.sub(r"[^\w.-]", "_", f"vertices_{scenario}__{controller}")


def write_vertex_maps(vertices: Mapping[tuple[str, str], Any], out: Path) -> dict[tuple[str, str], Any]:
    """The vertex map of every vertex ensemble (its profile's targets), written as ``vertices_{scenario}__
    {controller}.csv`` and ``.html`` next to the report; (scenario, controller) -> VertexMap."""
    from .vertices import csv_text, map_rows, render_html, vertex_map

    vmaps = {}
    for (s, c), ens in vertices.items():
        vm = vmaps[(s, c)] = vertex_map(ens)
        stem = vertex_stem(s, c)
        (out / f"{stem}.csv").write_text(csv_text(map_rows(vm)), encoding="utf-8")
        (out / f"{stem}.html").write_text(render_html(vm), encoding="utf-8")
    return vmaps
