"""The paper's claims judged by code, over seeds, per axis, on the right window.

Inputs are the seeded ensembles of a study (:class:`~ricsmc.sim.ensemble.EnsembleResult`, one per scenario
and controller, the same seeds for both controllers of a configuration: the runs are paired). Nothing here
reads signals, so the verdicts do not depend on the decimation of any log.

Comparative claims ("RIC-ISMC lower than DOB-SMC") use :func:`~ricsmc.report.verdicts.compare_paired` on the
per-seed values of one metric on one axis, with the margin ``MARGIN_REL`` (5 %) of the DOB-SMC's median, plus
one encoder count for angle metrics of a quantised sensor (a smaller difference cannot be seen on the rig). A
run that did not finish (diverged, error) counts as +inf, worse than any finished run, whatever the partial
metrics it logged; so does a NaN metric of a finished run (``nonfinite="worst"``). Each axis is judged on its
own: the other axis never changes its verdict.

The absolute claim ("excellent tracking over the entire range", "robust stability") is judged per
controller and axis: the fraction of seeds whose run finishes without mechanical stop contact (one flag per
run: the kernel does not tell the axes apart) and with every step segment of that axis settled within
``SETTLE_DEG`` (the ``ss_error`` metric, the worst segment). Its Wilson 95 % interval decides against the
target ``ROBUST_TARGET``: ``yes`` when the whole interval is at or above it, ``no`` when below, else
``inconclusive``.

Where the study also ran every vertex of the uncertainty box (``vertices``: one design ensemble per
controller of a configuration on the section's sim scenario, :mod:`ricsmc.report.vertices`), the absolute
claim is judged at the vertices too (key ``robust_vertices``, one row per configuration and axis): the
fraction of vertices on which every run tracks (the same rule, per vertex), RIC-ISMC and DOB-SMC side by
side; ``yes`` only when the RIC-ISMC tracks on every vertex, else ``no``; the window names each law's worst
vertex. :func:`fair_rows` sets, per metric and axis, the worst vertex of each law
(:func:`~ricsmc.report.verdicts.compare_worst`) beside its median over the random draws
(:func:`~ricsmc.report.verdicts.compare_paired`, as the comparative claims), and says in a sentence which law
is the more robust one at the worst vertex and whether the median verdict agrees.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..sim.ensemble_result import EnsembleResult
from .inputs import Section
from .verdicts import compare_paired, compare_worst, fraction_true

__all__ = [
    "Claim", "PAIRED_CLAIMS", "ROBUST_CLAIM", "CLAIM_COLUMNS", "MARGIN_REL", "SETTLE_DEG", "ROBUST_TARGET",
    "evaluate_claims", "paired_rows", "robust_rows", "metric_unit", "encoder_count", "vertex_robust_rows",
    "fair_rows", "fair_summary", "FAIR_COLUMNS", "FAIR_METRICS", "VERTEX_CLAIM", "vertex_configs",
]  # fmt: skip

MARGIN_REL = 0.05  # margin of a comparison: 5 % of the DOB-SMC's median
SETTLE_DEG = 1.0  # deg: a segment is settled when its steady-state error is below this
ROBUST_TARGET = 0.8  # fraction of seeds that must track for the absolute claim
#: columns of claims.csv, in order
CLAIM_COLUMNS = ("claim", "configuration", "scenario", "axis", "metric", "unit", "window", "n", "failed",
                 "median_ric", "median_dob", "diff", "lo", "hi", "margin", "verdict")  # fmt: skip
_ANGLE_METRICS = ("max_abs_error", "ss_error", "rms_error")  # rad: one encoder count is added to their margin
_UNITS = {"iae": "rad*s", "max_abs_error": "rad", "ss_error": "rad", "rms_error": "rad", "overshoot": "%",
          "hf_rms": "MU", "control_tv": "MU/s", "settling_time": "s", "stop_time": "s",
          "sliding_fraction": "1"}  # fmt: skip
#: columns of fair_verdicts.csv (:func:`fair_rows`), in order
FAIR_COLUMNS = ("section", "configuration", "scenario", "metric", "axis", "unit", "better", "n_vertices", "n_draws",
                "worst_ric", "vertex_ric", "median_ric", "worst_dob", "vertex_dob", "median_dob", "margin",
                "worst_verdict", "median_verdict", "agree", "sentence")  # fmt: skip
#: (metric, per axis) judged at the worst vertex and by the median: the columns of the vertex map
#: (ricsmc.report.vertices.TABLE_METRICS); stop_time is one value per run (axis "both")
FAIR_METRICS = (("sliding_fraction", True), ("stop_time", False), ("hf_rms", True), ("iae", True),
                ("max_abs_error", True))  # fmt: skip
_HIGHER_IS_BETTER = frozenset({"sliding_fraction"})
_NAMES = {"sliding_fraction": "time in band", "stop_time": "stop contact", "hf_rms": "chattering (hf_rms)",
          "iae": "IAE", "max_abs_error": "max |e|"}  # fmt: skip


@dataclass(frozen=True)
class Claim:
    """One claim of the paper: its words, where it is made, the scenario role and the metrics judging it.

    ``role`` is "sim" (the section's Figs. 8-9 scenario) or "ballast" (Figs. 10-12); ``metrics`` are columns
    of the ensemble table (``after_ballast.iae`` is the window after the ballast move).
    """

    key: str
    text: str
    where: str
    role: str
    metrics: tuple[str, ...]


PAIRED_CLAIMS = (
    Claim("tracking", "improved tracking, especially near the output limits", "Sec. IV-A, Figs. 8-9", "sim",
          ("iae", "max_abs_error")),
    Claim("overshoot", "lower overshoots and steady state errors", "Sec. IV-A", "sim", ("overshoot", "ss_error")),
    Claim("ballast", "superior tracking with lower tracking errors after the ballast move", "Sec. IV-B, Figs. 10-11",
          "ballast", ("after_ballast.iae", "after_ballast.max_abs_error")),
    Claim("chatter", "reduced chattering of the inputs", "Sec. I, Fig. 12", "ballast", ("hf_rms",)),
    Claim("chatter", "reduced chattering of the inputs", "Sec. I, Fig. 12", "sim", ("hf_rms",)),
)  # fmt: skip
ROBUST_CLAIM = Claim(
    "robust",
    "excellent tracking over the entire range, robust stability",
    "abstract, Sec. IV-A, Sec. V",
    "both",
    ("finished, no stop contact, every segment settled",),
)


def metric_unit(metric: str, input_unit: str = "MU") -> str:
    """Unit of a metric or window column (``after_ballast.iae`` -> ``rad*s``); input metrics in ``input_unit``
    (the profile's: MU on the CE 150, V on the TRMS)."""
    return _UNITS.get(metric.split(".")[-1], "").replace("MU", input_unit)


def encoder_count(ens: EnsembleResult) -> float:
    """One count of the scenario's quantising encoder [rad] (0 when the sensor does not quantise)."""
    s = ens.scenario.sensor
    return 2.0 * math.pi / s.counts_per_rev if getattr(s, "quantize", False) and s.counts_per_rev > 0 else 0.0


def _floor(ens: EnsembleResult, metric: str) -> float:
    """The absolute part of a comparison's margin: one encoder count for an angle metric (the smallest error a
    quantised sensor resolves); 0 for other metrics (an IAE averages the quantisation out) or without quantisation."""
    return encoder_count(ens) if metric.split(".")[-1] in _ANGLE_METRICS else 0.0


def _window(ens: EnsembleResult, metric: str) -> str:
    sc = ens.scenario
    if metric.startswith("after_ballast."):
        return f"after_ballast [{sc.ballast.move_time:g}, {sc.duration:g}] s"
    return f"whole [0, {sc.duration:g}] s"


def _values(ens: EnsembleResult, metric: str, axis: str) -> np.ndarray:
    """Per-seed values, +inf for a run that did not finish (its partial metrics do not count)."""
    v = np.asarray(ens.column(metric, axis), dtype=np.float64).copy()
    v[~ens.finished] = math.inf
    return v


def _pair(tables: Mapping[tuple[str, str], EnsembleResult], scenario: str, ric: str, dob: str
          ) -> tuple[EnsembleResult, EnsembleResult]:  # fmt: skip
    a, b = tables[(scenario, ric)], tables[(scenario, dob)]
    if not np.array_equal(a.seeds, b.seeds):
        raise ValueError(f"ensembles {scenario} / {ric} and {scenario} / {dob} are not paired: their seeds differ")
    return a, b


def _row(claim: Claim, cfg: str, scenario: str, axis: str, metric: str, window: str, **kw: Any) -> dict[str, Any]:
    row: dict[str, Any] = {"claim": f"{claim.text} ({claim.where})", "configuration": cfg, "scenario": scenario,
                           "axis": axis, "metric": metric,
                           "unit": kw.pop("unit", metric_unit(metric, kw.pop("input_unit", "MU"))),
                           "window": window}  # fmt: skip
    row.update({k: kw.get(k, math.nan) for k in CLAIM_COLUMNS if k not in row})
    row["verdict"] = kw.get("verdict", "inconclusive")
    row["key"] = claim.key
    return row


def paired_rows(
    tables: Mapping[tuple[str, str], EnsembleResult], section: Section, margin_rel: float = MARGIN_REL
) -> list[dict[str, Any]]:
    """Rows of the comparative claims of ``section``: per configuration, claim, metric and axis.

    Claims whose scenario role the section lacks (no ballast test) are left out. A metric with no finite
    value in any finished run of either controller (e.g. hf_rms at a sample rate below 10 Hz) is reported
    ``inconclusive`` with n = 0.
    """
    out = []
    for cfg, (ric, dob) in section.configs.items():
        for claim in PAIRED_CLAIMS:
            scenario = section.sim if claim.role == "sim" else section.ballast
            if scenario is None:
                continue
            a_ens, b_ens = _pair(tables, scenario, ric, dob)
            iu = a_ens.scenario.profile.input_unit
            for metric in claim.metrics:
                if metric not in a_ens.columns or metric not in b_ens.columns:  # e.g. the move after the end
                    for axis in ("psi", "phi"):
                        out.append(
                            _row(claim, cfg, scenario, axis, metric, "not in the runs", n=0, failed=0, input_unit=iu)
                        )
                    continue
                window = _window(a_ens, metric)
                extra = _floor(b_ens, metric)
                for axis in ("psi", "phi"):
                    a, b = _values(a_ens, metric, axis), _values(b_ens, metric, axis)
                    fin = np.isfinite(np.concatenate([a[a_ens.finished], b[b_ens.finished]]))
                    failed = int(np.count_nonzero(~np.isfinite(a) | ~np.isfinite(b)))
                    if not fin.any():
                        out.append(_row(claim, cfg, scenario, axis, metric, window, n=0, failed=failed, input_unit=iu))
                        continue
                    c = compare_paired(a, b, margin_rel=margin_rel, margin_abs=extra, nonfinite="worst")
                    out.append(_row(claim, cfg, scenario, axis, metric, window, n=c.n, failed=failed, input_unit=iu,
                                    median_ric=c.median_a, median_dob=c.median_b, diff=c.diff, lo=c.lo, hi=c.hi,
                                    margin=c.margin, verdict=c.verdict))  # fmt: skip
    return out


def tracks(ens: EnsembleResult, axis: str, settle_deg: float = SETTLE_DEG) -> np.ndarray:
    """(n_runs,) True where the run finished without stop contact and every segment of ``axis`` settled."""
    ss = np.asarray(ens.column("ss_error", axis), dtype=np.float64)
    stop = np.asarray(ens.column("stop_time", axis), dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return ens.finished & (stop == 0.0) & (np.degrees(ss) < settle_deg)


def robust_rows(
    tables: Mapping[tuple[str, str], EnsembleResult], section: Section, target: float = ROBUST_TARGET
) -> list[dict[str, Any]]:
    """Rows of the absolute claim: per configuration, verdict scenario, controller and axis.

    ``median_ric`` (RIC-ISMC rows) or ``median_dob`` (DOB-SMC rows, the baseline for reference) hold the
    fraction of seeds that track, ``lo``/``hi`` its Wilson interval, ``margin`` the target fraction.
    """
    out = []
    metric = f"finished, no stop contact, every segment settled < {SETTLE_DEG:g} deg"
    for cfg, (ric, dob) in section.configs.items():
        for scenario in section.ensembles:
            for who, ctrl in (("RIC-ISMC", ric), ("DOB-SMC", dob)):
                ens = tables[(scenario, ctrl)]
                for axis in ("psi", "phi"):
                    ok = tracks(ens, axis)
                    p, lo, hi = fraction_true(ok)
                    verdict = "yes" if lo >= target else ("no" if hi < target else "inconclusive")
                    claim = dataclasses.replace(ROBUST_CLAIM, text=f"{ROBUST_CLAIM.text}: {who} {ctrl}")
                    key = "median_ric" if who == "RIC-ISMC" else "median_dob"
                    out.append(_row(claim, cfg, scenario, axis, metric, f"whole [0, {ens.scenario.duration:g}] s",
                                    unit="fraction of seeds", n=int(ok.size),
                                    failed=int(np.count_nonzero(~ens.finished)), **{key: p}, lo=lo, hi=hi,
                                    margin=target, verdict=verdict))  # fmt: skip
    return out


def evaluate_claims(
    tables: Mapping[tuple[str, str], EnsembleResult],
    sections: Sequence[Section],
    margin_rel: float = MARGIN_REL,
    vertices: Mapping[tuple[str, str], EnsembleResult] | None = None,
) -> list[dict[str, Any]]:
    """Every claim of every section (comparative, then absolute, then absolute at the vertices), as rows with
    :data:`CLAIM_COLUMNS` plus ``key`` (the claim's short name) and ``section``.

    Parameters
    ----------
    tables : (scenario, controller) -> ensemble, for every verdict scenario and controller of the sections.
    sections : the study's sections (configurations, sim and ballast scenarios).
    margin_rel : relative margin of the comparisons.
    vertices : (scenario, controller) -> vertex ensemble of a section's sim scenario; adds
        :func:`vertex_robust_rows` (none without).
    """
    rows: list[dict[str, Any]] = []
    for sec in sections:
        extra = vertex_robust_rows(vertices, sec) if vertices else []
        for r in (*paired_rows(tables, sec, margin_rel), *robust_rows(tables, sec), *extra):
            rows.append({**r, "section": sec.name})
    return rows


# ------------------------------------------------------------------------------------------------ vertices
VERTEX_CLAIM = dataclasses.replace(ROBUST_CLAIM, key="robust_vertices",
                                   text=f"{ROBUST_CLAIM.text}, at every vertex of the uncertainty box")  # fmt: skip


def vertex_configs(vertices: Mapping[tuple[str, str], EnsembleResult], section: Section) -> list[tuple[str, str, str]]:
    """(configuration, RIC-ISMC, DOB-SMC) of ``section`` whose two controllers have a vertex ensemble on its sim
    scenario, in the section's order."""
    return [(cfg, ric, dob) for cfg, (ric, dob) in section.configs.items()
            if (section.sim, ric) in vertices and (section.sim, dob) in vertices]  # fmt: skip


def _design_rows(ens: EnsembleResult) -> tuple[np.ndarray, int]:
    """(per run: its design row, number of rows) of a design ensemble."""
    if "design_row" not in ens.columns:
        raise ValueError(f"ensemble {ens.scenario.name} / {ens.controller} has no design (column design_row)")
    rows = np.asarray(ens.columns["design_row"][::2], dtype=np.int64)
    return rows, int(rows.max()) + 1 if rows.size else 0


def _vertex_labels(ens: EnsembleResult) -> list[str]:
    from .vertices import vertex_table

    return [str(r["label"]) for r in vertex_table(ens)]


def _vertex_tracking(ens: EnsembleResult, axis: str) -> tuple[np.ndarray, int]:
    """(per design row: every run of the row tracks (:func:`tracks`), the worst row): the worst row is the first
    with a run that did not finish, else the longest stop contact, else the largest steady-state error."""
    rows, n = _design_rows(ens)
    ok = tracks(ens, axis)
    stop = np.asarray(ens.column("stop_time", axis), dtype=np.float64)
    ss = np.asarray(ens.column("ss_error", axis), dtype=np.float64)
    per_row = np.ones(n, dtype=bool)
    keys = []
    for r in range(n):
        idx = np.flatnonzero(rows == r)
        per_row[r] = bool(ok[idx].all()) if idx.size else False
        nf = bool((~ens.finished[idx]).any()) if idx.size else True
        st = stop[idx][np.isfinite(stop[idx])]
        e = ss[idx]
        e = np.where(np.isnan(e), np.inf, e)
        keys.append((nf, float(st.max()) if st.size else math.inf, float(e.max()) if e.size else math.inf, -r))
    worst = max(range(n), key=lambda r: keys[r]) if n else -1
    return per_row, worst


def vertex_robust_rows(vertices: Mapping[tuple[str, str], EnsembleResult], section: Section) -> list[dict[str, Any]]:
    """Rows of the absolute claim judged at the vertices (key ``robust_vertices``): per configuration with vertex
    ensembles (:func:`vertex_configs`) and axis, the fraction of vertices on which every run tracks
    (:func:`tracks`), ``median_ric`` and ``median_dob`` (``diff`` = ``lo`` = ``hi`` their difference, exact);
    ``n`` the vertices, ``failed`` those where a run of either law did not finish; verdict ``yes`` only when
    the RIC-ISMC tracks on every vertex, else ``no``. Extra keys: ``design`` ("vertices"),
    ``worst_vertex_ric`` / ``_dob`` (the label of each law's worst vertex), ``n_track_ric`` / ``_dob``."""
    out = []
    metric = f"vertices that track (finished, no stop contact, every segment settled < {SETTLE_DEG:g} deg)"
    for cfg, ric, dob in vertex_configs(vertices, section):
        a, b = vertices[(section.sim, ric)], vertices[(section.sim, dob)]
        la, lb = _vertex_labels(a), _vertex_labels(b)
        ra, na = _design_rows(a)
        rb, nb = _design_rows(b)
        nf = np.zeros(max(na, nb), dtype=bool)
        for ens, rows in ((a, ra), (b, rb)):
            nf[np.unique(rows[~ens.finished])] = True
        seeds = sorted({int(s) for s in a.seeds})
        sc = a.scenario
        claim = dataclasses.replace(VERTEX_CLAIM, text=f"{VERTEX_CLAIM.text}: RIC-ISMC {ric} (DOB-SMC {dob} beside)")
        for axis in ("psi", "phi"):
            ta, wa = _vertex_tracking(a, axis)
            tb, wb = _vertex_tracking(b, axis)
            pa, pb = float(ta.mean()) if ta.size else math.nan, float(tb.mean()) if tb.size else math.nan
            window = (f"whole [0, {sc.duration:g}] s; {na} vertices of ±{100 * sc.uncertainty.level:g} % over "
                      f"{', '.join(a.params)}, noise seed {', '.join(map(str, seeds))}; worst vertex RIC-ISMC "
                      f"{la[wa] if wa >= 0 else '-'}, DOB-SMC {lb[wb] if wb >= 0 else '-'}")  # fmt: skip
            row = _row(claim, cfg, section.sim, axis, metric, window, unit="1", n=na, failed=int(nf.sum()),
                       median_ric=pa, median_dob=pb, diff=pa - pb, lo=pa - pb, hi=pa - pb, margin=0.0,
                       verdict="yes" if ta.size and bool(ta.all()) else "no")  # fmt: skip
            row.update({"design": "vertices", "worst_vertex_ric": la[wa] if wa >= 0 else "",
                        "worst_vertex_dob": lb[wb] if wb >= 0 else "", "n_track_ric": int(ta.sum()),
                        "n_track_dob": int(tb.sum())})  # fmt: skip
            out.append(row)
    return out


def _per_vertex(ens: EnsembleResult, metric: str, axis: str) -> tuple[np.ndarray, list[str]]:
    """(per vertex: the worst over its noise seeds, the vertex labels); a vertex with a run that did not finish
    is the worst value there is (+inf, or -inf where higher is better)."""
    from .vertices import vertex_table

    rows = vertex_table(ens)
    key = f"{metric}_{axis}" if metric != "stop_time" else metric
    worst = -math.inf if metric in _HIGHER_IS_BETTER else math.inf
    v = np.array([worst if r["not_finished"] else float(r[key]) for r in rows], dtype=np.float64)
    return v, [str(r["label"]) for r in rows]


def fair_rows(
    vertices: Mapping[tuple[str, str], EnsembleResult],
    tables: Mapping[tuple[str, str], EnsembleResult],
    section: Section,
    margin_rel: float = MARGIN_REL,
) -> list[dict[str, Any]]:
    """The fair verdicts of ``section``: per configuration with vertex ensembles (:func:`vertex_configs`), metric
    of :data:`FAIR_METRICS` and axis, the worst vertex of each law beside its median over the random draws.

    Parameters
    ----------
    vertices : (scenario, controller) -> vertex ensemble (``simulate_many(..., design="vertices")``).
    tables : (scenario, controller) -> random-draw ensemble; the section's sim scenario gives the medians.
    section : the section (its configurations and sim scenario).
    margin_rel : relative margin of both verdicts.

    Returns
    -------
    list of dict
        :data:`FAIR_COLUMNS`. ``worst_*`` is the worst vertex value (:func:`_per_vertex`: worst over the
        vertex's noise seeds; +-inf: a run of that vertex did not finish), ``vertex_*`` its label (signs in
        the order of the design's parameters); ``worst_verdict`` :func:`~ricsmc.report.verdicts.compare_worst`
        (``yes``: the RIC-ISMC's worst vertex is better by more than the margin, ``no``: the DOB-SMC's,
        ``tie``); ``median_*`` and ``median_verdict`` :func:`~ricsmc.report.verdicts.compare_paired` on the
        draws (a run that did not finish +inf, as the comparative claims; ``n_draws`` 0 and
        ``inconclusive`` without draws); ``agree`` ``yes`` / ``no`` (``inconclusive`` when the median verdict
        is); ``margin`` the worst verdict's absolute margin (one encoder count added for max |e|).
    """
    out = []
    for cfg, ric, dob in vertex_configs(vertices, section):
        va, vb = vertices[(section.sim, ric)], vertices[(section.sim, dob)]
        draws = (section.sim, ric) in tables and (section.sim, dob) in tables
        ea, eb = _pair(tables, section.sim, ric, dob) if draws else (None, None)
        iu = va.scenario.profile.input_unit
        for metric, per_axis in FAIR_METRICS:
            higher = metric in _HIGHER_IS_BETTER
            floor = _floor(eb if eb is not None else vb, metric)
            for axis in ("psi", "phi") if per_axis else ("both",):
                col = "psi" if axis == "both" else axis
                a, la = _per_vertex(va, metric, col)
                b, lb = _per_vertex(vb, metric, col)
                w = compare_worst(a, b, lower_is_better=not higher, margin_rel=margin_rel, margin_abs=floor)
                row: dict[str, Any] = {
                    "section": section.name, "configuration": cfg, "scenario": section.sim, "metric": metric,
                    "axis": axis, "unit": metric_unit(metric, iu), "better": "higher" if higher else "lower",
                    "n_vertices": int(a.size), "n_draws": 0, "worst_ric": w.worst_a, "vertex_ric": la[w.row_a],
                    "median_ric": math.nan, "worst_dob": w.worst_b, "vertex_dob": lb[w.row_b], "median_dob": math.nan,
                    "margin": w.margin, "worst_verdict": w.verdict, "median_verdict": "inconclusive",
                }  # fmt: skip
                if ea is not None and eb is not None:
                    sa, sb = _values(ea, metric, col), _values(eb, metric, col)  # +inf: did not finish
                    if higher:  # judge the badness -value: a lower badness is better, +inf stays the worst
                        sa, sb = np.where(np.isinf(sa), np.inf, -sa), np.where(np.isinf(sb), np.inf, -sb)
                    c = compare_paired(sa, sb, margin_rel=margin_rel, margin_abs=floor, nonfinite="worst")
                    sign = -1.0 if higher else 1.0
                    med_a, med_b = _oriented(c.median_a, sign, sa), _oriented(c.median_b, sign, sb)
                    row.update({"n_draws": c.n, "median_ric": med_a, "median_dob": med_b, "median_verdict": c.verdict})
                m = row["median_verdict"]
                row["agree"] = "inconclusive" if m == "inconclusive" else ("yes" if m == w.verdict else "no")
                row["sentence"] = _fair_sentence(row, ric, dob)
                out.append(row)
    return out


def _oriented(badness: float, sign: float, values: np.ndarray) -> float:
    """A median of badness back in the metric's orientation; +inf (runs that did not finish) stays +inf, NaN
    when no run has a value (every one NaN, e.g. a law without a sliding band)."""
    if np.isnan(values).all():
        return math.nan
    return badness if math.isinf(badness) and badness > 0 else sign * badness


def _show(v: float, unit: str) -> str:
    from .html import display_unit, display_value

    if math.isnan(v):
        return "no value"
    if math.isinf(v):
        return "a run that did not finish"
    du = display_unit(unit)
    return f"{float(display_value(v, unit)):.3g}{f' {du}' if du else ''}"


def _what(row: Mapping[str, Any]) -> str:
    name = _NAMES.get(str(row["metric"]), str(row["metric"]))
    if row["metric"] == "hf_rms":
        return f"{name} of {'u1' if row['axis'] == 'psi' else 'u2'}"
    return name if row["axis"] == "both" else f"{name} {row['axis']}"


_FAVOURS = {"yes": "favours the RIC-ISMC", "no": "favours the baseline", "tie": "finds no difference"}


def _fair_sentence(row: Mapping[str, Any], ric: str, dob: str) -> str:
    """The plain sentence of a fair-verdict row: who is the more robust one at the worst vertex, and whether
    the median over the draws says the same."""
    u = str(row["unit"])
    a = f"{_show(row['worst_ric'], u)} at vertex {row['vertex_ric']}"
    b = f"{_show(row['worst_dob'], u)} at vertex {row['vertex_dob']}"
    what = _what(row)
    w, m = str(row["worst_verdict"]), str(row["median_verdict"])
    if w == "yes":
        text = f"At the worst vertex the RIC-ISMC {ric} is the more robust one on {what}: {a}, against {b} for {dob}."
    elif w == "no":
        text = f"At the worst vertex the baseline {dob} is the more robust one on {what}: {b}, against {a} for {ric}."
    elif math.isinf(float(row["worst_ric"])) and math.isinf(float(row["worst_dob"])):
        text = f"At the worst vertex neither law holds on {what}: both have a vertex whose run did not finish."
    elif not (math.isfinite(float(row["worst_ric"])) and math.isfinite(float(row["worst_dob"]))):
        text = f"At the worst vertex neither law can be judged on {what} ({ric} {a}, {dob} {b})."
    else:
        text = (f"At the worst vertex neither law is the more robust one on {what} ({ric} {a}, {dob} {b}; within "
                f"the margin ±{_show(float(row['margin']), u)}).")  # fmt: skip
    med = f"{_show(row['median_ric'], u)} vs {_show(row['median_dob'], u)}"
    n = int(row["n_draws"])
    if n == 0:
        return text + " There are no random draws to compare with."
    if m == "inconclusive":
        return text + f" The median over the {n} random draws ({med}) is inconclusive."
    if m == w:
        return text + f" The median over the {n} random draws ({med}) agrees: it {_FAVOURS[m]}."
    return text + (f" The median over the {n} random draws ({med}) says otherwise: it {_FAVOURS[m]}, so the "
                   f"median verdict does not hold at the worst vertex.")  # fmt: skip


def fair_summary(rows: Sequence[Mapping[str, Any]], ric: str, dob: str) -> list[str]:
    """Plain sentences over the fair verdicts of one configuration: on which metrics the baseline is the more
    robust one at the worst vertex, on which the RIC-ISMC, and where the median over the draws disagrees."""
    by = {v: [_what(r) for r in rows if r["worst_verdict"] == v] for v in ("yes", "no", "tie")}
    out = []
    if by["no"]:
        out.append(f"The baseline {dob} is the more robust one at the worst vertex on {_join(by['no'])}.")
    if by["yes"]:
        out.append(f"The RIC-ISMC {ric} is the more robust one at the worst vertex on {_join(by['yes'])}.")
    if by["tie"]:
        out.append(f"Neither is the more robust one at the worst vertex on {_join(by['tie'])}.")
    differ = [_what(r) for r in rows if r["agree"] == "no"]
    if differ:
        out.append(f"The median over the random draws gives another verdict than the worst vertex on "
                   f"{_join(differ)}.")  # fmt: skip
    elif rows and all(r["agree"] == "yes" for r in rows):
        out.append("The median over the random draws agrees with the worst vertex on every metric.")
    return out


def _join(items: Sequence[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]
