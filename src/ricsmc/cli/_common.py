"""Shared pieces of the command line: the typer app, consoles, error exit, overrides, metrics tables."""

from __future__ import annotations

import math
import os
import time
import tomllib
from typing import Any

import typer
from rich.console import Console, ConsoleOptions, RenderResult
from rich.markup import escape
from rich.measure import Measurement
from rich.table import Table
from rich.text import Text

from .._config import ConfigError, short_repr

app = typer.Typer(
    name="ricsmc",
    help="RIC-based integral sliding mode control on a Humusoft CE 150 digital twin.\n\n"
    "Exit codes: 0 finished (status ok or degraded), 1 the log could not be written or a replay differs, "
    "2 bad input or a diverged run, 130 interrupted (SIGINT), 143 stopped by SIGTERM (rt).",
    no_args_is_help=True,
    add_completion=False,
    rich_markup_mode=None,  # plain click help: no type noise such as '--help <bool>'
)
console = Console()
err_console = Console(stderr=True)

#: exit code of a run stopped by Ctrl-C (128 + SIGINT, the shell convention)
EXIT_INTERRUPTED = 130


def _version(value: bool) -> None:
    if value:
        from .._version import __version__

        console.print(f"ricsmc {__version__}", highlight=False)
        raise typer.Exit()


@app.callback()
def _main(
    version: bool = typer.Option(
        False, "--version", help="Print the version and exit.", is_eager=True, callback=_version
    ),
) -> None:
    """RIC-based integral sliding mode control on a Humusoft CE 150 digital twin."""


_SUFFIX = {"parquet": "parquet", "csv": "csv", "mat": "mat"}


def parse_overrides(items: list[str] | None) -> dict[str, Any]:
    """``["duration=5", "plant.T1=0.25"]`` -> ``{"duration": 5, "plant": {"T1": 0.25}}``.

    Values are read as TOML scalars (numbers, booleans, quoted strings, arrays); anything else is a string.
    """
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"--set expects KEY=VALUE, got {short_repr(item)}")
        if "\n" in raw or "\r" in raw:
            raise ConfigError(f"--set {key[:80]}: the value must be on one line")
        try:
            parsed = tomllib.loads(f"v = {raw.strip()}")
            value: Any = parsed["v"] if list(parsed) == ["v"] else raw.strip()
        except tomllib.TOMLDecodeError:
            value = raw.strip()
        except (ValueError, RecursionError, MemoryError) as exc:  # huge integers, arrays nested too deep
            from ..scenario import _parse_failure

            raise ConfigError(f"--set {key[:80]}: the value cannot be parsed: {_parse_failure(exc)}") from None
        node = out
        parts = key.split(".")
        for p in parts[:-1]:
            nxt = node.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise ConfigError(f"--set {key[:80]}: {short_repr(p)} is set both as a value and as a table")
            node = nxt
        node[parts[-1]] = value
    return out


def _cannot(verb: str, path: object, exc: Exception) -> str:
    """``cannot VERB PATH: problem``, naming the path once when the error already names it (LogReadError)."""
    return f"cannot {verb}: {exc}" if str(path) in str(exc) else f"cannot {verb} {path}: {exc}"


def check_scenario(ref: str) -> None:
    """Refuse an unknown scenario name or a missing file now, before a command imports the records, the laws and
    the compiled parts (:func:`ricsmc.scenario_files.check_ref`: the loader's own message)."""
    from ..scenario_files import check_ref

    try:
        check_ref(ref)
    except ConfigError as exc:
        raise _fail(str(exc)) from None


def _fail(msg: str, code: int = 2) -> typer.Exit:
    """Print ``error: msg`` in red on stderr (``interrupted: msg`` for exit 130; not wrapped: one line per line
    of ``msg``); returns the exit to raise."""
    label, colour = ("interrupted", "yellow") if code == EXIT_INTERRUPTED else ("error", "red")
    err_console.print(f"[bold {colour}]{label}:[/bold {colour}] [{colour}]{escape(msg)}[/{colour}]", highlight=False,
                      soft_wrap=True)  # fmt: skip
    return typer.Exit(code=code)


class PlainProgress:
    """The subset of :class:`rich.progress.Progress` the commands use, as plain lines for a log file, CI or
    ``nohup``: ``description: done/total (pct), elapsed, ETA [fields]``, flushed, at most every ``every_s``
    seconds per task and when a task completes. (A rich bar on a non-terminal prints nothing until the end.)"""

    def __init__(self, out: Console, every_s: float = 10.0):
        self.console = out
        self.every_s = every_s
        self.tasks: dict[int, dict[str, Any]] = {}

    def __enter__(self) -> PlainProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        for tid, t in self.tasks.items():
            if t["printed"] != t["completed"]:
                self._line(tid)

    def add_task(self, description: str, total: float | None = None, **fields: Any) -> int:
        tid = len(self.tasks)
        now = time.monotonic()
        self.tasks[tid] = {"description": description, "total": total, "completed": 0, "fields": dict(fields),
                           "t0": now, "last": -math.inf, "printed": None}  # fmt: skip
        return tid

    def advance(self, tid: int, advance: float = 1) -> None:
        self.update(tid, advance=advance)

    def update(self, tid: int, *, completed: float | None = None, advance: float | None = None,
               description: str | None = None, total: float | None = None, **fields: Any) -> None:  # fmt: skip
        t = self.tasks[tid]
        if completed is not None:
            t["completed"] = completed
        if advance is not None:
            t["completed"] += advance
        if description is not None:
            t["description"] = description
        if total is not None:
            t["total"] = total
        t["fields"].update(fields)
        done = t["total"] is not None and t["completed"] >= t["total"]
        if done or time.monotonic() - t["last"] >= self.every_s:
            self._line(tid)

    def _line(self, tid: int) -> None:
        t = self.tasks[tid]
        now = time.monotonic()
        t["last"], t["printed"] = now, t["completed"]
        elapsed = now - t["t0"]
        done, total = t["completed"], t["total"]
        parts = [f"{done:g}" + (f"/{total:g}" if total else "")]
        if total:
            parts.append(f"{100.0 * done / total:.0f} %")
        parts.append(f"elapsed {_duration(elapsed)}")
        if total and 0 < done < total:
            parts.append(f"ETA {_duration(elapsed * (total - done) / done)}")
        info = " ".join(str(v) for v in t["fields"].values() if v)
        text = Text.from_markup(str(t["description"])).plain
        print(f"{text}: {', '.join(parts)}" + (f" {info}" if info else ""), file=self.console.file, flush=True)


def _duration(s: float) -> str:
    return f"{s:.0f} s" if s < 120 else (f"{s / 60:.1f} min" if s < 7200 else f"{s / 3600:.1f} h")


def progress_bar(*columns: Any, transient: bool = False) -> Any:
    """A rich progress bar on a terminal, else :class:`PlainProgress` lines (docs/cli.md)."""
    from rich.progress import Progress

    if console.is_terminal:
        return Progress(*columns, console=console, transient=transient)
    return PlainProgress(console, float(os.environ.get("RICSMC_PROGRESS_S", "10")))


class FitTable(Table):
    """A rich table that folds into a vertical form (one block per row, ``header: value`` per line) when its
    natural width exceeds the terminal's, instead of cutting names and numbers ("ric-i", "0.06…")."""

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        natural = Measurement.get(console, options.update_width(10_000), self).maximum  # unclamped width
        if natural <= options.max_width:
            yield from super().__rich_console__(console, options)
            return
        if self.title:
            yield Text.from_markup(str(self.title), style="bold italic")
        heads = [str(c.header) for c in self.columns]
        cells = [list(c.cells) for c in self.columns]
        for i in range(self.row_count):
            for j, head in enumerate(heads):
                lead = "- " if j == 0 else "  "
                yield Text.from_markup(f"{lead}{head}: ") + Text.from_markup(str(cells[j][i]))


def _shown(v: Any, unit: str) -> Any:
    """``v`` (SI ``unit``) in the unit a person reads: rad -> deg, fraction (unit "1") -> %."""
    from ..report.html import display_value

    return display_value(v, unit) if isinstance(v, (int, float)) and not isinstance(v, bool) else v


def _num(v: Any) -> str:
    if isinstance(v, float):
        return "–" if math.isnan(v) else ("∞" if math.isinf(v) else f"{v:.3g}")
    return str(v)


#: (metric, header, SI unit of the metric) of the console's metrics table; shown in the units a person reads
#: (docs/logs.md, "Units"): angles in deg, fractions in %, inputs in the profile's unit
_SHOW = (
    ("max_abs_error", "max|e| [deg]", "rad"),
    ("rms_error", "rms e [deg]", "rad"),
    ("iae", "IAE [deg·s]", "rad*s"),
    ("overshoot", "OS [%]", "%"),
    ("ss_error", "ss [deg]", "rad"),
    ("control_tv", "TV [MU/s]", "MU/s"),
    ("sat_fraction", "sat [%]", "1"),
)


def _metrics_table(rows: list[dict[str, Any]], title: str, with_run: bool = False) -> Table:
    """Metrics rows as a rich table; headers escaped so that the units in brackets are not read as markup."""
    table = FitTable(title=title)
    keys = (("scenario", "scenario"), ("controller", "controller")) if with_run else ()
    for _, head in keys:
        table.add_column(head, overflow="fold")
    table.add_column("axis")
    for _, head, _unit in _SHOW:
        table.add_column(escape(head), justify="right")
    for r in rows:
        shown = [_num(_shown(r.get(k, ""), unit)) for k, _, unit in _SHOW]
        table.add_row(*(escape(str(r[k])) for k, _ in keys), str(r["axis"]), *shown)
    return table


_VERDICT_COLOUR = {"yes": "green", "no": "red", "tie": "white", "inconclusive": "yellow", "partly": "yellow"}


def _claims_table(claims: list[dict[str, Any]], title: str = "claims over seeds") -> Table:
    """Claim rows of a study (ricsmc.report.claims) in display units: the medians, the interval of the paired
    difference (or the Wilson interval of an absolute claim) and the verdict, with the pairs that failed."""
    from ..report.html import display_unit, display_value

    n = sorted({int(r["n"]) for r in claims})
    table = FitTable(title=f"{title} (n = {', '.join(map(str, n))} seeds)")
    for head in ("config", "claim", "metric, axis (scenario)", "RIC", "DOB", "RIC-DOB [95 % interval]", "verdict"):
        table.add_column(escape(head), overflow="fold", justify="right" if head in ("RIC", "DOB") else "left")
    for r in claims:
        unit = str(r.get("unit", ""))

        def show(key: str, unit: str = unit, r: dict[str, Any] = r) -> str:
            return _num(float(display_value(r.get(key, math.nan), unit)))

        robust = r.get("key") == "robust"
        interval = f"[{show('lo')}, {show('hi')}] Wilson" if robust else f"{show('diff')} [{show('lo')}, {show('hi')}]"
        metric = "tracks [%]" if robust else f"{r['metric']} [{display_unit(unit)}]"
        v = str(r["verdict"])
        failed = int(r.get("failed", 0) or 0)
        verdict = f"[{_VERDICT_COLOUR.get(v, 'white')}]{escape(v)}[/]" + (f" ({failed} failed)" if failed else "")
        who = "" if not robust else (" RIC" if "RIC-ISMC" in str(r["claim"]) else " DOB")
        table.add_row(escape(str(r["configuration"])), escape(f"{r.get('key', '')}{who}"),
                      escape(f"{metric} {r['axis']} ({r['scenario']})"), show("median_ric"), show("median_dob"),
                      escape(interval), verdict)  # fmt: skip
    return table
