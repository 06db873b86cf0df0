"""The objective: the cost J(c) of a candidate (module docstring of :mod:`ricsmc.tune`), its median and
per-row forms, the robust aggregators and the reference's normalisers."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._config import ConfigError
from ..metrics import METRIC_KEYS
from ._settings import _HF, _IAE, _SLIDE, _SS, _STOP, AXES, OBJECTIVES, SETTLE_LIMIT, Targets, TuneSettings


def _metrics(rows: np.ndarray) -> np.ndarray:
    """(n, 2, K) metrics of evaluation rows (n, 2 K + 1): the metrics of both axes, then the ok flag."""
    k = len(METRIC_KEYS)
    return rows[:, : 2 * k].reshape(-1, 2, k)


def aggregate(costs: Sequence[float] | np.ndarray, objective: str, quantile: float = 0.9,
              cvar_alpha: float = 0.2) -> float:  # fmt: skip
    """The robust objective over per-row costs: ``max``; ``quantile``: the empirical q-quantile (the smallest
    cost with at least a fraction q of the rows at or below it, an order statistic: no interpolation, q = 1 is
    the max); ``cvar``: the mean of the worst fraction alpha of the rows (alpha n rows, the boundary row
    weighted by the fractional part; alpha n < 1 gives the max, alpha = 1 the mean); ``median`` the median."""
    c = np.asarray(costs, dtype=np.float64).ravel()
    if c.size == 0:
        raise ConfigError("tune: an objective over no rows")
    if np.any(np.isnan(c)):
        return math.inf
    if objective == "max":
        return float(np.max(c))
    if objective == "median":
        return float(np.median(c))
    if objective == "quantile":
        if not 0.0 < quantile <= 1.0:
            raise ConfigError(f"tune: quantile must be in (0, 1], got {quantile}")
        return float(np.quantile(c, quantile, method="inverted_cdf"))
    if objective == "cvar":
        if not 0.0 < cvar_alpha <= 1.0:
            raise ConfigError(f"tune: cvar_alpha must be in (0, 1], got {cvar_alpha}")
        k = cvar_alpha * c.size
        if abs(k - round(k)) < 1e-9:
            k = float(round(k))
        worst = np.sort(c)[::-1]
        w = np.clip(k - np.arange(c.size), 0.0, 1.0)
        used = w > 0.0
        return float(np.sum(w[used] * worst[used]) / k)
    raise ConfigError(f"tune: objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")


def row_costs(m: np.ndarray, ok: np.ndarray, iae0: np.ndarray, hf0: np.ndarray, st: TuneSettings) -> np.ndarray:
    """(n,) per-row costs c_r (module docstring) of metrics ``m`` (n, 2, K) with finished flags ``ok`` (n,),
    normalised by ``iae0``, ``hf0`` (n, 2): the reference on the same rows.

    A row that did not finish (or has no finite IAE and hf) costs w_fail more than the larger of its own finite
    terms and the costliest finished row, so a failure is never cheaper than any finished run; with no finished
    row at all every row costs inf (as the median cost of a candidate whose medians are not finite)."""
    with np.errstate(all="ignore"):
        iae, hf = m[:, :, _IAE], m[:, :, _HF]
        failed = (np.asarray(ok) < 0.5) | ~np.all(np.isfinite(iae) & np.isfinite(hf), axis=1)
        ri, rh = iae / iae0, hf / hf0
        terms = ri + st.w_hf * rh + st.w_hf_cap * np.maximum(0.0, rh - st.hf_cap)
        c = np.sum(np.where(np.isfinite(terms), terms, 0.0), axis=1)
        stop = (m[:, 0, _STOP] > 0.0).astype(np.float64)
        short = np.maximum(0.0, st.slide_target_value - m[:, :, _SLIDE])
        c += st.w_stop * stop + st.w_slide * np.sum(np.where(np.isfinite(short), short, 0.0), axis=1)
        c += st.w_settle * np.sum(~(m[:, :, _SS] <= SETTLE_LIMIT), axis=1)
        if st.targets is not None:
            c += st.w_target * st.targets.penalty(iae, hf, m[:, :, _SLIDE], stop)
    if np.any(failed):
        worst_finished = float(np.max(c[~failed])) if np.any(~failed) else math.inf
        c = np.where(failed, st.w_fail + np.maximum(c, worst_finished), c)
    return c


def _row_normalisers(rows: np.ndarray, ref_name: str, what: str) -> tuple[np.ndarray, np.ndarray]:
    """(n, 2) IAE and hf of the reference per row; a row where the reference has no finite, positive value takes
    the reference's median over the rows that have one."""
    k = len(METRIC_KEYS)
    m = rows[:, : 2 * k].reshape(-1, 2, k)
    out = []
    for idx, name in ((_IAE, "IAE"), (_HF, "hf")):
        v = m[:, :, idx].copy()
        for i, axis in enumerate(AXES):
            good = np.isfinite(v[:, i]) & (v[:, i] > 0)
            if not np.any(good):
                raise ConfigError(f"tune: the reference configuration {ref_name!r} has no finite, positive {name} of "
                                  f"{axis} on any row of {what} (did every run fail?)")  # fmt: skip
            v[~good, i] = np.median(v[good, i])
        out.append(v)
    return out[0], out[1]


def medians(rows: np.ndarray, slide_target: float) -> tuple[np.ndarray, np.ndarray, float, float, float, float]:
    """The median objective's terms of one scenario's rows: median IAE and hf per axis, failed runs, the fraction
    of seeds with stop contact, the sliding shortfall of the medians and the unsettled fraction per axis."""
    m = _metrics(rows)
    with np.errstate(all="ignore"):
        iae = np.nanmedian(m[:, :, _IAE], axis=0)
        hf = np.nanmedian(m[:, :, _HF], axis=0)
        stop = float(np.mean(m[:, 0, _STOP] > 0.0))  # fraction of seeds with stop contact
        slide = m[:, :, _SLIDE]
        slide_short = float(np.sum(np.maximum(0.0, slide_target - np.nanmedian(slide, axis=0)))) if np.any(
            np.isfinite(slide)) else 0.0  # fmt: skip
        unsettled = float(np.sum(np.mean(~(m[:, :, _SS] <= SETTLE_LIMIT), axis=0)))
    fail = float(np.sum(rows[:, -1] < 0.5))
    return iae, hf, fail, stop, slide_short, unsettled


def target_hinge(rows: np.ndarray, targets: Targets) -> float:
    """The target hinges on the medians (median objective; the stop term: the fraction of rows with contact)."""
    m = _metrics(rows)
    with np.errstate(all="ignore"):
        med = [np.nanmedian(m[:, :, idx], axis=0)[None, :] if np.any(np.isfinite(m[:, :, idx])) else
               np.full((1, 2), np.nan) for idx in (_IAE, _HF, _SLIDE)]  # fmt: skip
    stop = np.array([np.mean(m[:, 0, _STOP] > 0.0)])
    return float(targets.penalty(med[0], med[1], med[2], stop)[0])


@dataclass(frozen=True, eq=False)
class Cost:
    """J(c) of a candidate from its evaluation rows per scenario, normalised by the reference: per row (the
    robust objectives, :func:`_row_normalisers`) or by the reference's medians (the median objective)."""

    st: TuneSettings
    norms: tuple[tuple[np.ndarray, np.ndarray], ...]  # per scenario: (IAE0, hf0)

    @classmethod
    def of_reference(cls, st: TuneSettings, ref_name: str, ref_rows: Sequence[np.ndarray]) -> Cost:
        """The cost normalised by the reference's rows ``ref_rows`` (per scenario); a reference without finite,
        positive IAE and hf is refused."""
        if st.robust:
            return cls(st, tuple(_row_normalisers(r, ref_name, name)
                                 for r, name in zip(ref_rows, st.scenarios, strict=True)))  # fmt: skip
        ref = [medians(r, st.slide_target_value) for r in ref_rows]
        for (iae0, hf0, *_), name in zip(ref, st.scenarios, strict=True):
            if not (np.all(np.isfinite(iae0)) and np.all(iae0 > 0) and np.all(np.isfinite(hf0))
                    and np.all(hf0 > 0)):  # fmt: skip
                raise ConfigError(f"tune: the reference configuration {ref_name!r} has no finite, positive IAE "
                                  f"and hf metrics on {name} (did every run fail?)")  # fmt: skip
        return cls(st, tuple((iae0, hf0) for iae0, hf0, *_ in ref))

    def __call__(self, per_scenario: Sequence[np.ndarray]) -> float:
        st = self.st
        j = 0.0
        if st.robust:
            for rows, (iae0, hf0) in zip(per_scenario, self.norms, strict=True):
                c = row_costs(_metrics(rows), rows[:, -1], iae0, hf0, st)
                j += aggregate(c, st.objective, st.quantile, st.cvar_alpha)
            return j
        for rows, (iae0, hf0) in zip(per_scenario, self.norms, strict=True):
            iae, hf, fail, stop, slide_short, unsettled = medians(rows, st.slide_target_value)
            if not (np.all(np.isfinite(iae)) and np.all(np.isfinite(hf))):
                return math.inf
            j += float(np.sum(iae / iae0) + st.w_hf * np.sum(hf / hf0))
            j += st.w_hf_cap * float(np.sum(np.maximum(0.0, hf / hf0 - st.hf_cap)))
            j += st.w_fail * fail + st.w_stop * stop
            j += st.w_slide * slide_short + st.w_settle * unsettled
            if st.targets is not None:
                j += st.w_target * target_hinge(rows, st.targets)
        return j
