"""A self-contained HTML report: the records a page is drawn from, and the jinja2 templates that draw it.

Figures are referenced by relative ``<img>`` paths, so the report folder can be moved or zipped as a whole.
Python builds records (:class:`Table` of :class:`Cell`, :class:`Figure`, :func:`scenario_texts`); the templates
in ``ricsmc/report/templates`` (shipped with the package) turn them into HTML with autoescaping on, so every
value is escaped where it is shown. :func:`render` renders a template; jinja2 is imported on the first call
only (the command line's cold start does not pay for it).
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "render", "write_html", "table", "figure", "metrics_table", "claims_table", "runs_table", "scenario_texts",
    "Cell", "Group", "Table", "Figure", "fmt", "display_value", "display_unit", "status_class", "COMPACT_METRICS",
]  # fmt: skip


@dataclass(frozen=True)
class Cell:
    """A table cell: its ``text`` (escaped where shown) and an optional CSS class; ``code`` sets the text in
    ``<code>``, ``href`` makes it a link, ``after`` is plain text after it."""

    text: Any = ""
    cls: str = ""
    code: bool = False
    href: str = ""
    after: str = ""


@dataclass(frozen=True)
class Group:
    """A heading row across the whole table: ``<b>label</b>: text``."""

    label: str
    text: str


@dataclass(frozen=True)
class Table:
    """A table for the template macro ``table``: a header, rows of :class:`Cell` (or :class:`Group`), and what
    to say without rows."""

    head: Sequence[str]
    rows: Sequence[Sequence[Cell] | Group]
    empty: str = "No rows."
    title: str = ""


@dataclass(frozen=True)
class Figure:
    """A figure: heading, caption, image path relative to the page, its alt text."""

    title: str
    caption: str
    src: str
    alt: str = field(default="")


@functools.cache
def _env() -> Any:
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.PackageLoader("ricsmc.report", "templates"),
        autoescape=jinja2.select_autoescape(enabled_extensions=("html", "html.j2"), default=True),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.tests["group"] = lambda row: isinstance(row, Group)
    env.filters["fmt"] = fmt
    return env


def render(template: str, **context: Any) -> str:
    """Render ``templates/{template}`` with ``context`` (autoescaped)."""
    return str(_env().get_template(template).render(**context))


def write_html(path: str | Path, template: str, **context: Any) -> Path:
    """Render ``template`` into ``path`` (its folder created) and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render(template, **context), encoding="utf-8")
    return path


def fmt(v: Any, digits: int = 4) -> str:
    """A value for a table as plain text: floats to ``digits`` significant digits, NaN as "–", inf as "∞"."""
    if isinstance(v, (float, int)) and not isinstance(v, bool):
        f = float(v)
        if math.isnan(f):
            return "–"
        if math.isinf(f):
            return "∞" if f > 0 else "−∞"
        return f"{f:.{digits}g}" if isinstance(v, float) else str(v)
    return str(v)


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


def status_class(status: str) -> str:
    """CSS class of a run status: ok green, degraded amber, anything else red."""
    return "text " + ("yes" if status == "ok" else "partly" if status == "degraded" else "no")


def _cell(v: Any) -> Cell:
    if isinstance(v, Cell):
        return v
    if isinstance(v, str):
        return Cell(v, "text")
    return Cell(fmt(v))


def table(head: Sequence[str], rows: Sequence[Sequence[Any]], title: str = "", empty: str = "No rows.") -> Table:
    """A table; a cell is a :class:`Cell` or a value (strings left-aligned, numbers by :func:`fmt`)."""
    return Table(list(head), [[_cell(v) for v in r] for r in rows], empty, title)


def figure(file: str | Path, title: str, caption: str, base: Path | None = None) -> Figure:
    """A figure: heading, caption and the image by a path relative to ``base`` (the report's folder)."""
    fp = Path(file)
    if base is not None and fp.is_absolute():
        try:
            fp = fp.relative_to(base)
        except ValueError:
            pass
    return Figure(title, caption, fp.as_posix(), fp.name)


#: (key, header, SI unit) of the compact metrics table (the full one is metrics.csv)
COMPACT_METRICS = (
    ("iae", "IAE", "rad*s"), ("max_abs_error", "max|e|", "rad"), ("overshoot", "OS", "%"),
    ("settling_time", "settle", "s"), ("ss_error", "ss err", "rad"), ("hf_rms", "hf_rms", "MU"),
    ("sat_fraction", "sat", "1"), ("stop_time", "stop", "s"), ("sliding_fraction", "sliding", "1"),
)  # fmt: skip


def metrics_table(rows: Sequence[Mapping[str, Any]]) -> Table:
    """The metrics rows that fit a laptop screen: run, axis, :data:`COMPACT_METRICS` in display units, status."""
    head = ["scenario", "controller", "axis"] + [f"{h} [{display_unit(u)}]" for _, h, u in COMPACT_METRICS]
    body = []
    for r in rows:
        cells: list[Any] = [str(r.get("scenario", "")), str(r.get("controller", "")), str(r.get("axis", ""))]
        cells += [display_value(r.get(k, math.nan), u) for k, _, u in COMPACT_METRICS]
        status = str(r.get("status", ""))
        cells.append(Cell(status, status_class(status)))
        body.append(cells)
    return table(head + ["status"], body, empty="No metrics.")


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


def claims_table(rows: Sequence[Mapping[str, Any]]) -> Table:
    """Claim rows (:mod:`ricsmc.report.claims`) grouped under a heading row per configuration and claim: their
    scenario and window, metric, axis, medians, interval, margin and verdict, in display units (a run that did
    not finish counts as +inf)."""
    head = ["scenario, window", "metric", "axis", "n (failed)", "RIC-ISMC", "DOB-SMC",
            "RIC − DOB median [95 % interval]", "margin ±", "verdict"]  # fmt: skip
    body: list[Sequence[Cell] | Group] = []
    group = None
    for r in rows:
        if (r["configuration"], r["claim"]) != group:
            group = (r["configuration"], r["claim"])
            body.append(Group(str(group[0]), str(group[1])))
        unit = str(r.get("unit", ""))
        du = display_unit(unit)
        absolute = r.get("key") == "robust"
        failed = int(r.get("failed", 0) or 0)
        body.append([
            Cell(f"{r['scenario']}, {r['window']}", "text"), Cell(f"{r['metric']} [{du}]", "text"),
            Cell(str(r["axis"]), "text"), Cell(fmt(r["n"]) + (f" ({failed})" if failed else "")),
            Cell(fmt(display_value(r.get("median_ric", math.nan), unit))),
            Cell(fmt(display_value(r.get("median_dob", math.nan), unit))),
            Cell(f"[{fmt(display_value(r['lo'], unit), 3)}, {fmt(display_value(r['hi'], unit), 3)}] Wilson"
                 if absolute else _interval(r, unit)),
            Cell(("≥ " if absolute else "") + fmt(display_value(r.get("margin", math.nan), unit), 3)),
            Cell(str(r["verdict"]), f"text {r['verdict']}"),
        ])  # fmt: skip
    return Table(head, body, "No claims evaluated.")


def runs_table(runs: Sequence[Mapping[str, Any]]) -> Table:
    """Scenario, controller, status, message and log link of every run."""
    body = []
    for r in runs:
        log = str(r.get("log", ""))
        status = str(r.get("status", ""))
        body.append([
            str(r.get("scenario", "")), str(r.get("controller", "")), str(r.get("kind", "")),
            Cell(status, status_class(status)), str(r.get("message", "")), Cell(log, "text", href=log),
        ])  # fmt: skip
    return table(["scenario", "controller", "kind", "status", "message", "log"], body)


def scenario_texts(scenarios: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(name, resolved scenario as indented JSON) of each scenario, for the collapsed raw configuration."""
    return [(name, json.dumps(d, indent=2, sort_keys=False, default=str)) for name, d in scenarios.items()]
