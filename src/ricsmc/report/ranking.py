"""Ranking of paired ensembles: the table and verdicts of ``ricsmc compare`` and of the study's baselines.

Pure: it reads ensembles (their tables, :class:`ricsmc.sim.ensemble_result.EnsembleResult`) and writes no
simulation. **Ranking.** Per run the score is the total IAE, iae_psi + iae_phi [rad s]. Controllers are ranked
by the number of runs that did not finish (fewer first), then by the median score. Each is compared with the
first and with the next one by :func:`ricsmc.report.verdicts.compare_paired` on the paired scores (margin 5 %
of the other's median): "yes" = lower by more than the margin, "no" = higher, "tie", or "inconclusive" (more
seeds needed, or a pair with an unfinished run). The runner is :mod:`ricsmc.studies.compare`.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..metrics import METRIC_COLUMNS
from ..sim.ensemble_result import EnsembleResult
from .verdicts import Comparison, compare_paired, median_interval

if TYPE_CHECKING:
    from ..scenario import Scenario

__all__ = ["rank_ensembles", "ranking_blocks", "ranking_view", "write_csv", "TIME_COLUMN", "METRICS", "MARGIN_REL"]


TIME_COLUMN = "loop_us_per_period"


METRICS = METRIC_COLUMNS[3:]  # the metric columns of metrics.csv


AXES = ("psi", "phi")


MARGIN_REL = 0.05


def _score(ens: EnsembleResult) -> np.ndarray:
    """(n_runs,) total IAE per run; NaN for a run that did not finish."""
    s = ens.column("iae", "psi") + ens.column("iae", "phi")
    return np.where(ens.finished, s, np.nan)


def _verdict(a: np.ndarray, b: np.ndarray) -> Comparison:
    return compare_paired(a, b, margin_rel=MARGIN_REL, seed=0)


def _rows(sc: Scenario, ranked: list[str], ens: dict[str, EnsembleResult]) -> list[dict[str, Any]]:
    rows = []
    for rank, name in enumerate(ranked, 1):
        e = ens[name]
        ok = e.finished
        per = 1e6 * e.columns["loop_time"][::2] / sc.n_periods  # us per period
        t_med, t_lo, t_hi = median_interval(per[ok])
        for axis in AXES:
            row: dict[str, Any] = {"rank": rank, "scenario": sc.name, "controller": name, "axis": axis}
            bounds: dict[str, float] = {}
            for m in METRICS:
                med, lo, hi = median_interval(e.column(m, axis)[ok])
                row[m] = med
                bounds[f"{m}_lo"], bounds[f"{m}_hi"] = lo, hi
            row[TIME_COLUMN] = t_med
            row.update(bounds)
            row[f"{TIME_COLUMN}_lo"], row[f"{TIME_COLUMN}_hi"] = t_lo, t_hi
            row["n_runs"], row["n_finished"] = e.n_runs, int(ok.sum())
            row["n_degraded"] = int(np.sum(e.statuses == "degraded"))
            rows.append(row)
    return rows


def _fmt(v: Any) -> str:
    return repr(float(v)) if isinstance(v, (float, np.floating)) else str(v)


def _write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> Path:
    cols = list(rows[0]) if rows else ["rank", *METRIC_COLUMNS, TIME_COLUMN]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([_fmt(r[c]) for c in cols])
    return path


def _ranking(ranked: list[str], scores: dict[str, np.ndarray], ens: dict[str, EnsembleResult]) -> list[dict[str, Any]]:
    out = []
    best = ranked[0]
    for k, name in enumerate(ranked):
        med, lo, hi = median_interval(scores[name])
        item: dict[str, Any] = {"rank": k + 1, "controller": name, "score": med, "score_lo": lo, "score_hi": hi,
                                "n_runs": ens[name].n_runs, "n_unfinished": int(np.sum(~ens[name].finished)),
                                "n_degraded": int(np.sum(ens[name].statuses == "degraded"))}  # fmt: skip
        item["vs_first"] = _verdict(scores[best], scores[name]) if k > 0 else None
        item["vs_next"] = _verdict(scores[name], scores[ranked[k + 1]]) if k + 1 < len(ranked) else None
        out.append(item)
    return out


def _cell(v: Any, lo: Any = None, hi: Any = None, scale: float = 1.0) -> tuple[str, str | None]:
    """(value, its interval or None) as text for the templates."""

    def f(x: Any) -> str:
        x = float(x) * scale
        return "–" if math.isnan(x) else ("∞" if math.isinf(x) else f"{x:.4g}")

    if lo is None:
        return f(v), None
    return f(v), f"[{f(lo)}, {f(hi)}]"


def _verdict_text(c: Comparison | None, a: str, b: str) -> str:
    if c is None:
        return "–"
    if c.n == 0:
        return "no pair of finished runs: inconclusive"
    words = {"yes": f"{a} lower by more than the margin", "no": f"{a} higher by more than the margin",
             "tie": "equal within the margin", "inconclusive": "not resolved by these seeds"}  # fmt: skip
    extra = f"; {c.n_nonfinite} pairs with an unfinished run" if c.n_nonfinite else ""
    return (f"{c.verdict}: {words[c.verdict]} (median difference {c.diff:+.3g} rad·s, 95 % interval "
            f"[{c.lo:+.3g}, {c.hi:+.3g}], margin ±{c.margin:.3g}, n = {c.n}{extra})")  # fmt: skip


def _summary(ranking: list[dict[str, Any]], n_seeds: int) -> list[str]:
    """One honest sentence per controller: its rank, its score, and whether the order is resolved."""
    lines = []
    for item in ranking:
        name = item["controller"]
        s = (f"#{item['rank']} {name}: median total IAE {item['score']:.4g} rad·s "
             f"[{item['score_lo']:.4g}, {item['score_hi']:.4g}] over {item['n_runs'] - item['n_unfinished']} "
             f"finished runs of {item['n_runs']}")  # fmt: skip
        if item["n_unfinished"]:
            s += f" ({item['n_unfinished']} did not finish: ranked below every controller with fewer)"
        if item["n_degraded"]:
            s += f"; {item['n_degraded']} degraded"
        nxt = item["vs_next"]
        if nxt is not None:
            k, following = item["rank"] + 1, ranking[item["rank"]]["controller"]
            pct = f"{100 * MARGIN_REL:g} %"
            if nxt.verdict == "yes":
                s += f". Lower than #{k} {following} by more than {pct}, seed by seed"
            elif nxt.verdict == "tie":
                s += f". Tied with #{k} {following} within {pct}"
            elif nxt.verdict == "no":
                s += (f". Above #{k} {following} by its median only: seed by seed it is higher by more than {pct} "
                      f"(median paired difference {nxt.diff:+.3g} rad·s), so this order is not supported")  # fmt: skip
            else:
                s += (f". Its order against #{k} {following} is not resolved by {n_seeds} seeds (paired interval "
                      f"[{nxt.lo:+.3g}, {nxt.hi:+.3g}] rad·s against a margin of ±{nxt.margin:.3g})")  # fmt: skip
        lines.append(s + ".")
    return lines


def ranking_view(ranking: Sequence[dict[str, Any]], rows: Sequence[dict[str, Any]], n_seeds: int,
                 level: int = 2) -> dict[str, Any]:  # fmt: skip
    """What the template macro ``ranking`` (``_ranking.html.j2``) draws of a ranking (:func:`rank_ensembles`):
    the ranking in words, the verdict table and the metrics table with intervals; headings at ``level``."""
    first = ranking[0]["controller"]
    items = []
    for item in ranking:
        nxt = ranking[item["rank"]]["controller"] if item["rank"] < len(ranking) else ""
        items.append({"rank": item["rank"], "controller": item["controller"],
                      "score": _cell(item["score"], item["score_lo"], item["score_hi"]),
                      "unfinished": item["n_unfinished"], "runs": item["n_runs"],
                      "vs_first": _verdict_text(item["vs_first"], first, item["controller"]),
                      "vs_next": _verdict_text(item["vs_next"], item["controller"], nxt)})  # fmt: skip
    deg = {"rms_error", "max_abs_error", "ss_error"}
    table = []
    for r in rows:
        cells: list[tuple[str, str | None]] = [(str(r["rank"]), None), (str(r["controller"]), None),
                                               (str(r["axis"]), None)]  # fmt: skip
        for m in (*METRICS, TIME_COLUMN):
            scale = 180.0 / math.pi if m in deg else 1.0
            cells.append(_cell(r[m], r[f"{m}_lo"], r[f"{m}_hi"], scale))
        table.append(cells)
    return {"level": level, "summary": _summary(list(ranking), n_seeds), "ranking": items,
            "head": ["rank", "controller", "axis", *METRICS, TIME_COLUMN], "rows": table,
            "time_column": TIME_COLUMN}  # fmt: skip


def ranking_blocks(ranking: Sequence[dict[str, Any]], rows: Sequence[dict[str, Any]], n_seeds: int,
                   level: int = 2) -> list[str]:  # fmt: skip
    """HTML of a ranking (:func:`ranking_view` drawn by the template ``ranking.html.j2``), as one block."""
    from .html import render

    return [render("ranking.html.j2", v=ranking_view(ranking, rows, n_seeds, level))]


def write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> Path:
    """Write the rows of :func:`rank_ensembles` as ``compare.csv`` (floats by repr: exact round trip)."""
    return _write_csv(path, rows)


def rank_ensembles(ens: Mapping[str, EnsembleResult]) -> tuple[list[str], list[dict[str, Any]], list[dict[str, Any]]]:
    """Rank paired ensembles of one scenario (module docstring): the ranked names, the rows of ``compare.csv``
    and the ranking with its paired verdicts. ``ens`` maps controller -> ensemble, in the order that breaks ties;
    every ensemble must hold the same scenario and seeds (ValueError otherwise). Pure: no simulation, so a
    report can rank ensembles read back from their tables."""
    names = list(ens)
    if not names:
        raise ValueError("rank_ensembles needs at least one ensemble")
    first = ens[names[0]]
    for n in names[1:]:
        e = ens[n]
        if e.scenario.name != first.scenario.name or [int(s) for s in e.seeds] != [int(s) for s in first.seeds]:
            raise ValueError(f"ensembles {names[0]!r} and {n!r} are not paired (scenario or seeds differ)")
    scores = {n: _score(e) for n, e in ens.items()}
    ranked = sorted(names, key=lambda n: (int(np.sum(~ens[n].finished)), _median_or_inf(scores[n]), names.index(n)))
    return ranked, _rows(first.scenario, ranked, dict(ens)), _ranking(ranked, scores, dict(ens))


def _median_or_inf(x: np.ndarray) -> float:
    """Median of the finite values; inf without one (ranked last)."""
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else math.inf
