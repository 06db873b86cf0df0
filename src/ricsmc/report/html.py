"""A self-contained HTML report: tables, figures with explanations, claims and the raw configuration.

Figures are referenced by relative ``<img>`` paths, so the report folder can be moved or zipped as a whole.
The pieces (:func:`table`, :func:`figure`, :func:`details`, :func:`metrics_table`, :func:`claims_table`) return
HTML strings; :func:`write_page` puts them on a page. :func:`write_report` is the generic report of a folder
of logs.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "write_report", "write_page", "table", "figure", "details", "metrics_table", "claims_table", "Cell", "esc",
    "fmt", "display_value", "display_unit", "COMPACT_METRICS",
]  # fmt: skip

_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.82em; }
th, td { border: 1px solid #ccc; padding: 3px 6px; text-align: right; }
th { background: #f0f0f0; position: sticky; top: 0; }
td.text { text-align: left; }
.yes { background: #d8f5d8; } .no { background: #f8d6d6; } .partly, .inconclusive { background: #fbefc8; }
.tie { background: #e6e6e6; }
img { max-width: 100%; border: 1px solid #ddd; }
pre { background: #f7f7f7; padding: 0.8em; overflow-x: auto; font-size: 0.8em; }
details { margin: 0.8em 0; } summary { cursor: pointer; font-weight: 600; }
.note { color: #555; font-size: 0.9em; }
"""


@dataclass(frozen=True)
class Cell:
    """A table cell: ``html`` (already escaped) and an optional CSS class."""

    html: str
    cls: str = ""


def esc(v: Any) -> str:
    return html.escape(str(v))


def fmt(v: Any, digits: int = 4) -> str:
    """A value for a table: floats to ``digits`` significant digits, NaN as "–", inf as "∞"."""
    if isinstance(v, (float, int)) and not isinstance(v, bool):
        f = float(v)
        if math.isnan(f):
            return "–"
        if math.isinf(f):
            return "∞" if f > 0 else "−∞"
        return f"{f:.{digits}g}" if isinstance(v, float) else str(v)
    return esc(v)


def display_unit(unit: str) -> str:
    """The unit a report shows for an SI unit: angles in deg, fractions in %."""
    return {"rad": "deg", "rad*s": "deg·s", "rad^2*s": "deg²·s", "rad*s^2": "deg·s²", "1": "%",
            "fraction of seeds": "% of seeds"}.get(unit, unit)  # fmt: skip


def display_value(v: Any, unit: str) -> Any:
    """``v`` in :func:`display_unit` of ``unit``."""
    try:
        f = float(v)
    except (TypeError, ValueError):
        return v
    if unit.startswith("rad"):
        return math.degrees(f) if "^2" not in unit else f * (180.0 / math.pi) ** 2
    if unit in ("1", "fraction of seeds"):
        return 100.0 * f
    return f


def table(head: Sequence[str], rows: Sequence[Sequence[Any]], title: str = "") -> str:
    """An HTML table; a cell is a :class:`Cell` or a value (strings left-aligned, numbers by :func:`fmt`)."""
    if not rows:
        return "<p>No rows.</p>"
    out = [f"<table>{f'<caption>{esc(title)}</caption>' if title else ''}<tr>"]
    out += [f"<th>{esc(h)}</th>" for h in head]
    out.append("</tr>")
    for r in rows:
        out.append("<tr>")
        for v in r:
            if isinstance(v, Cell):
                out.append(f'<td class="{esc(v.cls)}">{v.html}</td>' if v.cls else f"<td>{v.html}</td>")
            elif isinstance(v, str):
                out.append(f'<td class="text">{esc(v)}</td>')
            else:
                out.append(f"<td>{fmt(v)}</td>")
        out.append("</tr>")
    out.append("</table>")
    return "".join(out)


def figure(file: str | Path, title: str, caption: str, base: Path | None = None) -> str:
    """A figure: heading, caption and the image by a path relative to ``base`` (the report's folder)."""
    fp = Path(file)
    if base is not None and fp.is_absolute():
        try:
            fp = fp.relative_to(base)
        except ValueError:
            pass
    return (f"<h4>{esc(title)}</h4><p class='note'>{esc(caption)}</p>"
            f'<img src="{esc(fp.as_posix())}" alt="{esc(fp.name)}">')  # fmt: skip


def details(summary: str, inner: str) -> str:
    """A collapsed section."""
    return f"<details><summary>{esc(summary)}</summary>{inner}</details>"


#: (key, header, SI unit) of the compact metrics table (the full one is metrics.csv)
COMPACT_METRICS = (
    ("iae", "IAE", "rad*s"), ("max_abs_error", "max|e|", "rad"), ("overshoot", "OS", "%"),
    ("settling_time", "settle", "s"), ("ss_error", "ss err", "rad"), ("hf_rms", "hf_rms", "MU"),
    ("sat_fraction", "sat", "1"), ("stop_time", "stop", "s"), ("sliding_fraction", "sliding", "1"),
)  # fmt: skip


def metrics_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The metrics rows that fit a laptop screen: run, axis, :data:`COMPACT_METRICS` in display units, status."""
    if not rows:
        return "<p>No metrics.</p>"
    head = ["scenario", "controller", "axis"] + [f"{h} [{display_unit(u)}]" for _, h, u in COMPACT_METRICS]
    body = []
    for r in rows:
        cells: list[Any] = [str(r.get("scenario", "")), str(r.get("controller", "")), str(r.get("axis", ""))]
        cells += [display_value(r.get(k, math.nan), u) for k, _, u in COMPACT_METRICS]
        status = str(r.get("status", ""))
        cells.append(Cell(esc(status), "text " + ("yes" if status == "ok" else "partly" if status == "degraded"
                                                    else "no")))  # fmt: skip
        body.append(cells)
    return table(head + ["status"], body)


def _interval(r: Mapping[str, Any], unit: str) -> str:
    d, lo, hi = (display_value(r.get(k, math.nan), unit) for k in ("diff", "lo", "hi"))
    if isinstance(d, float) and math.isnan(d):
        return "–"
    return f"{_signed(d)} [{_signed(lo)}, {_signed(hi)}]"


def _signed(v: Any) -> str:
    f = float(v)
    if math.isinf(f):
        return "+∞" if f > 0 else "−∞"
    return f"{f:+.3g}"


def claims_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """Claim rows (:mod:`ricsmc.report.claims`) grouped under a heading row per configuration and claim: their
    scenario and window, metric, axis, medians, interval, margin and verdict, in display units (a run that did
    not finish counts as +inf)."""
    if not rows:
        return "<p>No claims evaluated.</p>"
    head = ["scenario, window", "metric", "axis", "n (failed)", "RIC-ISMC", "DOB-SMC",
            "RIC − DOB median [95 % interval]", "margin ±", "verdict"]  # fmt: skip
    out = ["<table><tr>", *(f"<th>{esc(h)}</th>" for h in head), "</tr>"]
    group = None
    for r in rows:
        if (r["configuration"], r["claim"]) != group:
            group = (r["configuration"], r["claim"])
            out.append(f'<tr><td class="text" colspan="{len(head)}"><b>{esc(group[0])}</b>: {esc(group[1])}</td></tr>')
        unit = str(r.get("unit", ""))
        du = display_unit(unit)
        absolute = r.get("key") == "robust"
        failed = int(r.get("failed", 0) or 0)
        cells = [
            Cell(esc(f"{r['scenario']}, {r['window']}"), "text"), Cell(esc(f"{r['metric']} [{du}]"), "text"),
            Cell(esc(str(r["axis"])), "text"), Cell(f"{fmt(r['n'])}" + (f" ({failed})" if failed else "")),
            Cell(fmt(display_value(r.get("median_ric", math.nan), unit))),
            Cell(fmt(display_value(r.get("median_dob", math.nan), unit))),
            Cell(esc(f"[{fmt(display_value(r['lo'], unit), 3)}, {fmt(display_value(r['hi'], unit), 3)}] Wilson")
                 if absolute else esc(_interval(r, unit))),
            Cell(esc(("≥ " if absolute else "") + fmt(display_value(r.get("margin", math.nan), unit), 3))),
            Cell(esc(str(r["verdict"])), f"text {esc(str(r['verdict']))}"),
        ]  # fmt: skip
        out.append("<tr>" + "".join(f'<td class="{c.cls}">{c.html}</td>' if c.cls else f"<td>{c.html}</td>"
                                    for c in cells) + "</tr>")  # fmt: skip
    out.append("</table>")
    return "".join(out)


def write_page(path: str | Path, title: str, blocks: Sequence[str], meta: Mapping[str, Any] | None = None) -> Path:
    """Write an HTML page of ``blocks`` (HTML strings) under a heading; ``meta`` gives version and created."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    m = meta or {}
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>{esc(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{esc(title)}</h1>",
        f"<p>ricsmc version {esc(m.get('version', '?'))} — generated {esc(m.get('created', ''))}</p>",
        *blocks,
        "</body></html>",
    ]
    path.write_text("\n".join(parts), encoding="utf-8")
    return path


def runs_table(runs: Sequence[Mapping[str, Any]]) -> str:
    """Scenario, controller, status, message and log link of every run."""
    body = []
    for r in runs:
        log = str(r.get("log", ""))
        status = str(r.get("status", ""))
        body.append([
            str(r.get("scenario", "")), str(r.get("controller", "")), str(r.get("kind", "")),
            Cell(esc(status), "text " + ("yes" if status == "ok" else "partly" if status == "degraded" else "no")),
            str(r.get("message", "")), Cell(f'<a href="{esc(log)}">{esc(log)}</a>' if log else "", "text"),
        ])  # fmt: skip
    return table(["scenario", "controller", "kind", "status", "message", "log"], body)


def scenarios_block(scenarios: Mapping[str, Any]) -> str:
    """The resolved scenarios as JSON, collapsed."""
    inner = "".join(
        f"<h4>{esc(name)}</h4><pre>{esc(json.dumps(d, indent=2, sort_keys=False, default=str))}</pre>"
        for name, d in scenarios.items()
    )
    return details(f"Raw configuration: the resolved scenarios ({len(scenarios)})", inner)


def write_report(
    path: str | Path,
    rows: Sequence[Mapping[str, Any]],
    figures: Sequence[Mapping[str, Any]],
    findings: Sequence[Mapping[str, Any]],
    meta: Mapping[str, Any],
) -> Path:
    """Write the generic HTML report (a folder of logs, no study plan) to ``path`` and return it.

    Parameters
    ----------
    path : output file; figure paths are written relative to its folder.
    rows : metrics rows (:func:`ricsmc.metrics.compute_metrics`).
    figures : dicts with ``file`` (path of the PNG), ``title`` and ``caption`` (what the figure shows).
    findings : claim rows (:mod:`ricsmc.report.claims`); empty for a plain folder ("No claims evaluated.").
    meta : ``title``, ``version``, ``created``, ``notes`` (list of str), ``runs`` (list of dicts with
        scenario, controller, status, message, log) and ``scenarios`` (name -> resolved scenario dict).
    """
    path = Path(path)
    blocks = []
    notes = meta.get("notes") or []
    if notes:
        blocks.append("<ul>" + "".join(f"<li>{esc(n)}</li>" for n in notes) + "</ul>")
    blocks += ["<h2>Claims</h2>", claims_table(findings)]
    if meta.get("runs"):
        blocks += ["<h2>Runs</h2>", runs_table(meta["runs"])]
    blocks += ["<h2>Metrics</h2><p class='note'>The columns that fit a screen, angles in deg; every metric in SI "
               "units is in metrics.csv.</p>", metrics_table(rows), "<h2>Figures</h2>"]  # fmt: skip
    blocks += [figure(f["file"], str(f.get("title", "")), str(f.get("caption", "")), path.parent) for f in figures]
    if meta.get("scenarios"):
        blocks.append(scenarios_block(meta["scenarios"]))
    return write_page(path, str(meta.get("title", "ricsmc report")), blocks, meta)
