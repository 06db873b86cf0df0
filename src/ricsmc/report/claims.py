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
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..sim.ensemble import EnsembleResult
from .inputs import Section
from .verdicts import compare_paired, fraction_true

__all__ = [
    "Claim", "PAIRED_CLAIMS", "ROBUST_CLAIM", "CLAIM_COLUMNS", "MARGIN_REL", "SETTLE_DEG", "ROBUST_TARGET",
    "evaluate_claims", "paired_rows", "robust_rows", "metric_unit", "encoder_count",
]  # fmt: skip

MARGIN_REL = 0.05  # margin of a comparison: 5 % of the DOB-SMC's median
SETTLE_DEG = 1.0  # deg: a segment is settled when its steady-state error is below this
ROBUST_TARGET = 0.8  # fraction of seeds that must track for the absolute claim
#: columns of claims.csv, in order
CLAIM_COLUMNS = ("claim", "configuration", "scenario", "axis", "metric", "unit", "window", "n", "failed",
                 "median_ric", "median_dob", "diff", "lo", "hi", "margin", "verdict")  # fmt: skip
_ANGLE_METRICS = ("max_abs_error", "ss_error", "rms_error")  # rad: one encoder count is added to their margin
_UNITS = {"iae": "rad*s", "max_abs_error": "rad", "ss_error": "rad", "rms_error": "rad", "overshoot": "%",
          "hf_rms": "MU", "control_tv": "MU/s", "settling_time": "s"}  # fmt: skip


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
) -> list[dict[str, Any]]:
    """Every claim of every section (comparative, then absolute), as rows with :data:`CLAIM_COLUMNS` plus
    ``key`` (the claim's short name) and ``section``.

    Parameters
    ----------
    tables : (scenario, controller) -> ensemble, for every verdict scenario and controller of the sections.
    sections : the study's sections (configurations, sim and ballast scenarios).
    margin_rel : relative margin of the comparisons.
    """
    rows: list[dict[str, Any]] = []
    for sec in sections:
        for r in (*paired_rows(tables, sec, margin_rel), *robust_rows(tables, sec)):
            rows.append({**r, "section": sec.name})
    return rows
