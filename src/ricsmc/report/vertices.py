"""The vertex map: which plants of a design over the uncertainty box meet the robust-performance targets.

The input is an ensemble of :func:`ricsmc.sim.ensemble.simulate_many` with a ``design`` (vertices, lhs or
random, :mod:`ricsmc.sim.designs`): every design row (one plant, ``true = nominal (1 + delta)``) ran once per
noise seed, and the table has the column ``design_row``. Nothing here simulates; the functions only read the
ensemble's columns and its resolved scenario.

:func:`vertex_table` reduces the runs to one row per design row, each metric the *worst over the noise
seeds*. :func:`vertex_map` judges each row against :class:`RobustTargets` (:func:`targets_for` a profile:
issue 14's targets on the CE 150) and names, per target, the failing rows and the worst one.
:func:`render_markdown` and :func:`render_html` draw the map; :func:`csv_text` of :func:`map_rows` is
``vertices.csv``. ``docs/ensemble.md`` ("Vertex and design sweeps") describes the rules.
"""

from __future__ import annotations

import csv
import io
import math
import shlex
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .._config import ConfigError
from ..plants import get_profile, profile_names
from ..sim.ensemble_result import METRIC_UNITS, EnsembleResult

if TYPE_CHECKING:
    from .html import Table

__all__ = ["RobustTargets", "Target", "TargetResult", "VertexMap", "targets_for", "vertex_table", "vertex_map",
           "map_rows", "csv_text", "render_markdown", "render_html", "row_label", "reproduce_args", "summary_rows",
           "RULE", "TABLE_METRICS", "grid_table", "design_line"]  # fmt: skip

AXES = ("psi", "phi")
#: (metric, per axis) of the vertex table, in column order; stop_time is one value per run (the same on both axes)
TABLE_METRICS = (("sliding_fraction", True), ("stop_time", False), ("hf_rms", True), ("iae", True),
                 ("max_abs_error", True))  # fmt: skip
#: metrics where a lower value is worse (for the others a higher value is worse)
LOWER_IS_WORSE = frozenset({"sliding_fraction"})
#: rank of a status in "worst over the noise seeds"; any other status (diverged, error, crashed, ...) ranks 2
_STATUS_RANK = {"ok": 0, "degraded": 1}
_SHORT = {"sliding_fraction": "in band", "stop_time": "stop", "iae": "IAE", "hf_rms": "hf_rms",
          "max_abs_error": "max|e|", "not_finished": "runs not finished"}  # fmt: skip


def _limit(name: str, v: float | None, hi: float | None = None) -> None:
    if v is None:
        return
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0.0:
        raise ConfigError(f"RobustTargets.{name} must be a finite number >= 0 or None (not judged), got {v!r}")
    if hi is not None and v > hi:
        raise ConfigError(f"RobustTargets.{name} must be in [0, {hi:g}] or None (not judged), got {v!r}")


@dataclass(frozen=True)
class RobustTargets:
    """Robust-performance targets of one design row; ``None`` = shown, not judged.

    Every field is compared with the row's worst value over its noise seeds. Whether every run of the row
    finished is always judged (column ``not_finished``). The defaults are the CE 150 targets of issue 14.

    Attributes
    ----------
    sliding_min
        Smallest fraction of time with sigma in the law's band, each axis [1] (``sliding_fraction >=``).
    stop_time_max
        Largest time on a mechanical stop [s]; 0: no stop contact at all (``stop_time == 0``).
    hf_rms_max
        (psi, phi) largest RMS of the input above 5 Hz [the profile's input unit]: psi is u1, phi is u2.
    iae_max
        (psi, phi) largest IAE [rad s].
    max_abs_error_max
        (psi, phi) largest max |e| [rad].
    """

    sliding_min: float | None = 0.98
    stop_time_max: float | None = 0.0
    hf_rms_max: tuple[float | None, float | None] = (0.0023, 0.0004)
    iae_max: tuple[float | None, float | None] = (3.0, 3.6)
    max_abs_error_max: tuple[float | None, float | None] = (None, None)

    def __post_init__(self) -> None:
        _limit("sliding_min", self.sliding_min, 1.0)
        _limit("stop_time_max", self.stop_time_max)
        for name in ("hf_rms_max", "iae_max", "max_abs_error_max"):
            pair = getattr(self, name)
            if not isinstance(pair, tuple) or len(pair) != 2:
                raise ConfigError(f"RobustTargets.{name} must be a (psi, phi) pair, got {pair!r}")
            for axis, v in zip(AXES, pair, strict=True):
                _limit(f"{name} ({axis})", v)

    def targets(self, input_unit: str = "MU") -> tuple[Target, ...]:
        """The map's columns in order: runs not finished, in band, stop, hf_rms, IAE, max|e| (judged or not)."""
        out = [Target("not_finished", None, "<=", 0, "")]
        out += [Target("sliding_fraction", a, ">=", self.sliding_min, "") for a in AXES]
        out.append(Target("stop_time", None, "<=", self.stop_time_max, "s"))
        for metric, pair in (("hf_rms", self.hf_rms_max), ("iae", self.iae_max),
                             ("max_abs_error", self.max_abs_error_max)):  # fmt: skip
            unit = METRIC_UNITS[metric].replace("MU", input_unit)
            out += [Target(metric, a, "<=", v, unit) for a, v in zip(AXES, pair, strict=True)]
        return tuple(out)


def targets_for(profile_name: str) -> RobustTargets:
    """The targets of a plant profile.

    A profile whose record says its targets were measured (``vertex_targets_measured``: the CE 150) gets
    issue 14's targets (:class:`RobustTargets` defaults): in band >= 0.98 per axis, no stop contact,
    hf_rms u1 <= 0.0023 MU and u2 <= 0.0004 MU, IAE psi <= 3.0 and phi <= 3.6 rad s. Any other profile (the
    TRMS 33-220): every run finished and no stop contact; the in-band fraction, hf_rms and IAE are shown with
    their worst row, not judged (issue 14's numbers were measured on the CE 150; the TRMS has none stated).
    """
    if profile_name not in profile_names():
        raise ConfigError(f"profile must be one of {', '.join(profile_names())}, got {profile_name!r}")
    if get_profile(profile_name).vertex_targets_measured:
        return RobustTargets()
    return RobustTargets(sliding_min=None, hf_rms_max=(None, None), iae_max=(None, None))


@dataclass(frozen=True)
class Target:
    """One column of the map: ``metric`` on ``axis`` (None: per run) compared by ``op`` with ``limit``."""

    metric: str
    axis: str | None
    op: str  # "<=" or ">="
    limit: float | None  # None: not judged
    unit: str

    @property
    def key(self) -> str:
        """Column name in :func:`vertex_table`, e.g. ``iae_psi`` or ``stop_time``."""
        return self.metric if self.axis is None else f"{self.metric}_{self.axis}"

    @property
    def judged(self) -> bool:
        return self.limit is not None

    @property
    def title(self) -> str:
        """Header, e.g. ``IAE psi <= 3 rad*s`` (``IAE psi`` when not judged)."""
        head = _SHORT.get(self.metric, self.metric) + ("" if self.axis is None else f" {self.axis}")
        if self.limit is None:
            return head
        return f"{head} {self.op} {self.limit:g}{f' {self.unit}' if self.unit else ''}"

    def passes(self, value: float) -> bool:
        """``value op limit``; NaN never passes (the runs cannot show that the target is met)."""
        if self.limit is None:
            raise ConfigError(f"target {self.key} is not judged (limit None)")
        if math.isnan(value):
            return False
        return value >= self.limit if self.op == ">=" else value <= self.limit


@dataclass(frozen=True)
class TargetResult:
    """A target over all design rows: the per-row values, pass/fail, the failing rows and the worst row."""

    target: Target
    values: tuple[float, ...]  # per design row, worst over the noise seeds
    passed: tuple[bool, ...] | None  # per design row; None when the target is not judged
    failing: tuple[int, ...]  # design rows that fail (empty when not judged)
    worst_row: int  # -1 without rows

    def worst_value(self) -> float:
        return self.values[self.worst_row] if self.worst_row >= 0 else math.nan


@dataclass(frozen=True)
class VertexMap:
    """The judged design: :func:`vertex_table` rows, one :class:`TargetResult` per target, pass per row."""

    scenario: str
    controller: str
    design: str
    params: tuple[str, ...]
    level: float
    n_seeds: int
    rows: tuple[dict[str, Any], ...]
    results: tuple[TargetResult, ...]
    passed: tuple[bool, ...]  # per design row: every judged target met

    @property
    def n_rows(self) -> int:
        return len(self.rows)

    @property
    def judged(self) -> tuple[TargetResult, ...]:
        return tuple(r for r in self.results if r.target.judged)

    @property
    def n_failing(self) -> int:
        return self.passed.count(False)

    @property
    def label_head(self) -> str:
        """What a row label is, with the parameter order, e.g. ``signs of a_psi T1``."""
        what = "signs of" if self.design == "vertices" else "deltas [%] of"
        return f"{what} {' '.join(self.params)}"


def row_label(design: str, values: Sequence[float]) -> str:
    """Label of a design row, in parameter order: a vertex's signs (``+-+--+-``), else the deltas in %
    (``-12 +25``; ``?`` for a delta that is NaN)."""
    if design == "vertices":
        return "".join("+" if s > 0 else "-" for s in values)
    return " ".join("?" if math.isnan(d) else f"{100.0 * d:+.0f}" for d in values)


def _rank(status: str) -> int:
    return _STATUS_RANK.get(status, 2)


def vertex_table(res: EnsembleResult) -> list[dict[str, Any]]:
    """One row per design row of a design ensemble, each metric the worst over the noise seeds.

    Parameters
    ----------
    res
        An ensemble of ``simulate_many(..., design=...)`` (column ``design_row``); read only.

    Returns
    -------
    list of dict
        In design-row order, keys: ``row``; ``label`` (:func:`row_label`); per design parameter ``sign_<p>``
        (+1 / -1, vertices) or ``delta_<p>`` (lhs and random); ``n_seeds``; ``not_finished`` (runs of the row
        that did not finish); ``sliding_fraction_psi``, ``_phi``; ``stop_time``; ``hf_rms_psi``, ``_phi``;
        ``iae_psi``, ``_phi``; ``max_abs_error_psi``, ``_phi``; ``status``, ``message``.

    Notes
    -----
    Of the runs of a row only those that finished (``ok``, ``degraded``) give values, NaN values left out;
    the worst is the largest value (the smallest for ``sliding_fraction``), NaN when no value is left.
    ``status`` is the worst status of the row's runs (ok < degraded < any status of a run that did not
    finish; the first such run on a tie) and ``message`` that run's message. A vertex's signs are those of
    the design (row v: + where bit j of v is set, :func:`ricsmc.sim.designs.vertex_signs`), right even for a
    row whose plant could not be built (delta columns NaN); lhs and random deltas are read from the table.
    """
    if "design_row" not in res.columns:
        raise ConfigError("the ensemble has no design (column design_row): run simulate_many(..., design=...) or "
                          "ricsmc mc --design")  # fmt: skip
    rows_of_run = np.asarray(res.columns["design_row"][::2], dtype=np.int64)
    params = res.params
    n_rows = int(rows_of_run.max()) + 1 if rows_of_run.size else 0
    statuses = res.statuses
    messages = res.columns["message"][::2]
    finished = res.finished
    signs = None
    if res.design == "vertices":
        from ..sim.designs import vertex_signs

        signs = vertex_signs(len(params))
        if signs.shape[0] != n_rows:
            raise ConfigError(f"a vertex design over {len(params)} parameters has {signs.shape[0]} rows, the "
                              f"ensemble {n_rows}")  # fmt: skip
    out = []
    for r in range(n_rows):
        idx = np.flatnonzero(rows_of_run == r)
        coords: dict[str, Any]
        if signs is not None:
            values = [float(s) for s in signs[r]]
            coords = {f"sign_{p}": int(s) for p, s in zip(params, values, strict=True)}
        else:
            values = [float(res.column(f"delta_{p}", "psi")[idx[0]]) if idx.size else math.nan for p in params]
            coords = {f"delta_{p}": d for p, d in zip(params, values, strict=True)}
        row: dict[str, Any] = {"row": r, "label": row_label(res.design, values), **coords, "n_seeds": int(idx.size),
                               "not_finished": int(np.count_nonzero(~finished[idx]))}  # fmt: skip
        done = idx[finished[idx]]
        for metric, per_axis in TABLE_METRICS:
            for axis in AXES if per_axis else ("psi",):
                v = res.column(metric, axis)[done]
                v = v[~np.isnan(v)]
                key = f"{metric}_{axis}" if per_axis else metric
                row[key] = math.nan if v.size == 0 else float(v.min() if metric in LOWER_IS_WORSE else v.max())
        worst = max(idx.tolist(), key=lambda i: (_rank(str(statuses[i])), -i), default=-1)
        row["status"] = str(statuses[worst]) if worst >= 0 else "error"
        row["message"] = str(messages[worst]) if worst >= 0 else "no run of this design row"
        out.append(row)
    return out


def _badness(t: Target, value: float) -> float:
    if math.isnan(value):
        return math.inf
    return -value if t.metric in LOWER_IS_WORSE else value


def vertex_map(res: EnsembleResult, targets: RobustTargets | None = None) -> VertexMap:
    """Judge every design row of ``res`` against ``targets`` (default: :func:`targets_for` its profile).

    Notes
    -----
    Per design row and judged target, on the worst value over the noise seeds (:func:`vertex_table`): the
    row **passes** when every one of its runs finished (``not_finished == 0``) and the value meets the limit
    (``>=`` for the in-band fraction, ``<=`` for the rest; hf_rms psi is u1's, phi is u2's). A NaN value
    fails (e.g. a law without a sliding band, or no period outside the 2 s after each reference step). A row
    with a run that did not finish fails every judged target. The **worst row** of a target (judged or not)
    is, first, a row with a run that did not finish, then the worst value (the largest; the smallest in-band
    fraction; NaN worst of all); ties go to the lowest row index.
    """
    rows = vertex_table(res)
    sc = res.scenario
    tg = targets_for(sc.profile.name) if targets is None else targets
    if not isinstance(tg, RobustTargets):
        raise ConfigError(f"targets must be a RobustTargets, got {type(tg).__name__}")
    finished = [r["not_finished"] == 0 for r in rows]
    results = []
    for t in tg.targets(sc.profile.input_unit):
        values = tuple(float(r[t.key]) for r in rows)
        passed = None
        if t.judged:
            passed = tuple(f and t.passes(v) for f, v in zip(finished, values, strict=True))
        failing = () if passed is None else tuple(i for i, p in enumerate(passed) if not p)
        worst = max(range(len(rows)), key=lambda i: (not finished[i], _badness(t, values[i]), -i), default=-1)
        results.append(TargetResult(t, values, passed, failing, worst))
    ok = tuple(all(r.passed[i] for r in results if r.passed is not None) for i in range(len(rows)))
    return VertexMap(sc.name, res.controller, res.design, res.params, float(sc.uncertainty.level),
                     max((r["n_seeds"] for r in rows), default=0), tuple(rows), tuple(results), ok)  # fmt: skip


def map_rows(vmap: VertexMap) -> list[dict[str, Any]]:
    """The rows of ``vertices.csv``: :func:`vertex_table` plus ``pass`` (every judged target met) and
    ``failed`` (the keys of the judged targets the row fails, space-separated)."""
    out = []
    for i, r in enumerate(vmap.rows):
        failed = [t.target.key for t in vmap.judged if t.passed is not None and not t.passed[i]]
        out.append({**r, "pass": vmap.passed[i], "failed": " ".join(failed)})
    return out


def _csv_value(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    return repr(float(v)) if isinstance(v, (float, np.floating)) else str(v)


def csv_text(rows: Sequence[dict[str, Any]]) -> str:
    """``rows`` (e.g. :func:`map_rows`) as CSV text; floats by ``repr`` (an exact round trip), NaN ``nan``."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    if rows:
        w.writerow(list(rows[0]))
        for r in rows:
            w.writerow([_csv_value(v) for v in r.values()])
    return buf.getvalue()


def reproduce_args(vmap: VertexMap, row: int) -> list[str]:
    """``--set`` arguments of ``ricsmc run`` that give design row ``row`` its plant (``mode = "given"``);
    the run's noise seed is the scenario's seed (the first noise seed of the ensemble); add ``--set seed=S``
    for another and the ensemble's own ``--set`` overrides."""
    r = vmap.rows[row]
    if vmap.design == "vertices":
        deltas = [r[f"sign_{p}"] * vmap.level for p in vmap.params]
    else:
        deltas = [r[f"delta_{p}"] for p in vmap.params]
    names = ",".join(f'"{p}"' for p in vmap.params)
    return ["--set", "uncertainty.mode=given", "--set", f"uncertainty.level={vmap.level!r}",
            "--set", f"uncertainty.parameters=[{names}]",
            "--set", f"uncertainty.deltas=[{','.join(repr(float(d)) for d in deltas)}]"]  # fmt: skip


def _value(v: float) -> str:
    if math.isnan(v):
        return "–"
    if math.isinf(v):
        return "∞" if v > 0 else "−∞"
    return f"{v:.4g}"


def design_line(vmap: VertexMap) -> str:
    """One sentence on the design: its rows, the box, the noise seeds, the label and how many rows pass."""
    what = {"vertices": f"all {vmap.n_rows} vertices", "lhs": f"{vmap.n_rows} Latin-hypercube draws",
            "random": f"{vmap.n_rows} uniform draws"}.get(vmap.design, f"{vmap.n_rows} rows")  # fmt: skip
    return (f"Design {vmap.design}: {what} of the box ±{100 * vmap.level:g} % over {', '.join(vmap.params)} (the "
            f"other parameters nominal), {vmap.n_seeds} noise seed(s) per row; label = {vmap.label_head}. "
            f"{vmap.n_rows - vmap.n_failing} of {vmap.n_rows} rows meet every judged target.")  # fmt: skip


RULE = (
    "A cell is the worst value over the row's noise seeds (largest IAE, hf_rms, stop time, max|e|; smallest "
    "in-band fraction; finished runs only). It passes when every run of the row finished and the value meets "
    "the limit; NaN fails. hf_rms psi is that of u1, phi that of u2. Columns without a limit are not judged."
)


def summary_rows(vmap: VertexMap) -> list[tuple[str, str, str, str, str]]:
    """Per target: (title, failing rows, worst row, its label, its value)."""
    out = []
    for tr in vmap.results:
        fail = f"{len(tr.failing)} / {vmap.n_rows}" if tr.target.judged else "not judged"
        w = tr.worst_row
        label = str(vmap.rows[w]["label"]) if w >= 0 else ""
        out.append((tr.target.title, fail, str(w), label, _value(tr.worst_value())))
    return out


def _cell(tr: TargetResult, i: int) -> tuple[str, str]:
    """(text, css class) of row ``i`` in the column of ``tr``."""
    v = _value(tr.values[i])
    if tr.passed is None:
        return v, "tie"
    return (f"pass {v}", "yes") if tr.passed[i] else (f"FAIL {v}", "no")


def _md(text: str) -> str:
    return text.replace("|", "\\|")


def render_markdown(vmap: VertexMap) -> str:
    """The map as Markdown: the design, the rule, per target the failing count and the worst row, then a row
    per design row and a column per target, the worst status, and how to rerun each failing worst row."""
    md = [f"# Vertex map: {vmap.scenario} / {vmap.controller}", "", design_line(vmap), "", _md(RULE), ""]
    md += [f"| target | failing rows | worst row | {vmap.label_head} | value |", "|---|---|---|---|---|"]
    md += ["| " + " | ".join(_md(c) for c in cells) + " |" for cells in summary_rows(vmap)]
    md += ["", f"| row | {vmap.label_head} | " + " | ".join(_md(tr.target.title) for tr in vmap.results)
           + " | status |", "|---|---|" + "---|" * len(vmap.results) + "---|"]  # fmt: skip
    for i, r in enumerate(vmap.rows):
        cells = [_cell(tr, i)[0].replace("FAIL", "**FAIL**") for tr in vmap.results]
        md.append(f"| {r['row']} | `{r['label']}` | " + " | ".join(cells) + f" | {r['status']} |")
    worst = sorted({tr.worst_row for tr in vmap.judged if tr.failing})
    if worst:
        md += ["", "Rerun a failing worst row (the scenario's seed is the first noise seed; add the ensemble's own "
               "`--set` overrides, e.g. its duration):", ""]  # fmt: skip
        for w in worst:
            cmd = shlex.join(["ricsmc", "run", vmap.scenario, "-c", vmap.controller, *reproduce_args(vmap, w)])
            md.append(f"- row {w} (`{vmap.rows[w]['label']}`): `{cmd}`")
    return "\n".join(md) + "\n"


def grid_table(vmap: VertexMap, rows: Sequence[int] | None = None) -> Table:
    """The map's grid as a table (a row per design row, a column per target, coloured cells, the status); only
    the design rows ``rows`` when given (e.g. the failing ones)."""
    from .html import Cell, status_class, table

    body = []
    for i in range(vmap.n_rows) if rows is None else rows:
        r = vmap.rows[i]
        cells = [Cell(str(r["row"])), Cell(str(r["label"]), "text", code=True)]
        cells += [Cell(text, cls) for text, cls in (_cell(tr, i) for tr in vmap.results)]
        st = str(r["status"])
        cells.append(Cell(st, status_class(st)))
        body.append(cells)
    return table(["row", vmap.label_head, *(tr.target.title for tr in vmap.results), "status"], body)


def render_html(vmap: VertexMap) -> str:
    """The map as a self-contained HTML page (template ``vertex_map.html.j2``), the content of
    :func:`render_markdown`, the cells coloured (green pass, red fail, grey not judged)."""
    from .html import Cell, render, table

    summary = table(["target", "failing rows", "worst row", vmap.label_head, "value"],
                    [[Cell(t, "text"), Cell(f, "text"), Cell(w), Cell(lab, "text", code=True), Cell(v)]
                     for t, f, w, lab, v in summary_rows(vmap)])  # fmt: skip
    return (
        render(
            "vertex_map.html.j2",
            title=f"Vertex map: {vmap.scenario} / {vmap.controller}",
            design=design_line(vmap),
            rule=RULE,
            summary=summary,
            grid=grid_table(vmap),
        )
        + "\n"
    )
