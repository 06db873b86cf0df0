"""Verdicts computed from data: paired comparisons over seeds with a bootstrap interval and a stated margin.

A claim "controller A has a lower metric than controller B" is judged on runs paired by seed (the same
uncertainty draw, wind and noise for both). With d_i = m_A,i - m_B,i the statistic is the median of d and
its percentile bootstrap interval at ``level`` (seeded, so a report is reproducible). The margin is relative
to the scale of B: margin = margin_rel * median(|m_B|) (plus ``margin_abs``). Then

* ``yes``          the whole interval lies below -margin (A lower by more than the margin),
* ``no``           the whole interval lies above +margin (A higher by more than the margin),
* ``tie``          the whole interval lies within [-margin, +margin],
* ``inconclusive`` otherwise (the interval straddles a margin: more seeds would be needed).

A single seed gives a degenerate interval [d, d]; the verdict is then only as good as that one run, and the
report says n = 1. Non-finite pairs (a diverged run's NaN metric) are not dropped silently: by default
(``nonfinite="inconclusive"``) they are counted and make the verdict ``inconclusive``. With
``nonfinite="worst"`` a non-finite value (NaN or +-inf: a run that failed, a step that never settled) counts
as +inf, worse than any finite value: the pair's difference is +inf or -inf, or 0 when both failed, and the
pair stays in the median and the bootstrap (the margin uses the finite values of B). A median or an interval
end may then be infinite; the bootstrap quantiles are then taken without interpolation (inverted CDF), so an
end is a resampled median, never a blend of an infinite and a finite one.

A claim judged at the *worst case* of a design (the vertices of the uncertainty box) compares one number per
controller, the worst value over the design's rows (:func:`compare_worst`): the largest value, or the
smallest where a higher value is better; a non-finite value (a row whose run did not finish, a NaN metric) is
the worst of all. With the margin ``margin_rel * |worst_B| + margin_abs`` (0 when B's worst is not finite):
``yes`` when A's worst is better than B's by more than the margin, ``no`` when worse by more, else ``tie``
(two non-finite worsts tie). There is no interval: the design is fixed and every row ran, so the worst value
is not a sample statistic (it is only as good as the noise seeds each row ran with).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["Comparison", "WorstComparison", "compare_paired", "compare_worst", "fraction_true", "median_interval",
           "VERDICTS"]  # fmt: skip

VERDICTS = ("yes", "no", "tie", "inconclusive")


@dataclass(frozen=True)
class Comparison:
    """The outcome of one paired comparison (see the module docstring)."""

    n: int  # pairs used
    n_nonfinite: int  # pairs with a non-finite value
    median_a: float
    median_b: float
    diff: float  # median of the paired differences a - b
    lo: float  # bootstrap interval of that median
    hi: float
    margin: float  # absolute margin
    level: float
    verdict: str

    def as_dict(self) -> dict[str, float | int | str]:
        return asdict(self)

    def text(self, unit: str = "", scale: float = 1.0) -> str:
        """'median A vs B, difference [lo, hi] (n runs, margin m): verdict' with values times ``scale``."""
        u = f" {unit}" if unit else ""
        return (
            f"{self.median_a * scale:.4g} vs {self.median_b * scale:.4g}{u}; median difference {self.diff * scale:+.3g}"
            f" [{self.lo * scale:+.3g}, {self.hi * scale:+.3g}]{u} ({100 * self.level:.0f} % bootstrap, n = {self.n}, "
            f"margin ±{self.margin * scale:.3g}{u})"
        )


def compare_paired(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    *,
    margin_rel: float = 0.05,
    margin_abs: float = 0.0,
    level: float = 0.95,
    n_boot: int = 4000,
    seed: int = 0,
    nonfinite: str = "inconclusive",
) -> Comparison:
    """Paired comparison "a lower than b" of metric values per seed (see the module docstring).

    Parameters
    ----------
    a, b : values of the metric for controllers A and B, index i = the same seed.
    margin_rel : margin as a fraction of median(|b|), >= 0.
    margin_abs : an absolute margin added to it (same unit as the metric), >= 0.
    level : two-sided confidence level of the percentile bootstrap, in (0, 1).
    n_boot : bootstrap resamples, >= 100.
    seed : seed of the resampling.
    nonfinite : ``"inconclusive"`` (drop non-finite pairs, count them, verdict inconclusive) or ``"worst"``
        (a non-finite value counts as +inf; see the module docstring).
    """
    a = np.asarray(a, dtype=np.float64).ravel()
    b = np.asarray(b, dtype=np.float64).ravel()
    if a.shape != b.shape:
        raise ValueError(f"a and b must pair up one to one, got {a.size} and {b.size} values")
    if a.size == 0:
        raise ValueError("a and b must hold at least one pair")
    if not (margin_rel >= 0.0 and margin_abs >= 0.0):
        raise ValueError(f"margin_rel and margin_abs must be >= 0, got {margin_rel}, {margin_abs}")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level}")
    if n_boot < 100:
        raise ValueError(f"n_boot must be >= 100, got {n_boot}")
    if nonfinite not in ("inconclusive", "worst"):
        raise ValueError(f"nonfinite must be 'inconclusive' or 'worst', got {nonfinite!r}")
    ok = np.isfinite(a) & np.isfinite(b)
    if nonfinite == "worst" and not ok.all():
        return _compare_worst(a, b, margin_rel, margin_abs, level, n_boot, seed)
    bad = int(a.size - np.count_nonzero(ok))
    a, b = a[ok], b[ok]
    nan = float("nan")
    if a.size == 0:
        return Comparison(0, bad, nan, nan, nan, nan, nan, nan, level, "inconclusive")
    d = a - b
    margin = margin_rel * float(np.median(np.abs(b))) + margin_abs
    med = float(np.median(d))
    lo, hi = _boot_interval(d, med, level, n_boot, seed)
    verdict = "inconclusive" if bad else _verdict(lo, hi, margin)
    return Comparison(int(d.size), bad, float(np.median(a)), float(np.median(b)), med, lo, hi, margin, level, verdict)


def median_interval(values: Sequence[float] | np.ndarray, *, level: float = 0.95, n_boot: int = 4000,
                    seed: int = 0) -> tuple[float, float, float]:  # fmt: skip
    """Median of the finite ``values`` and its percentile bootstrap interval at ``level`` (seeded, as
    :func:`compare_paired`); (NaN, NaN, NaN) without a finite value, a degenerate interval for one."""
    x = np.asarray(values, dtype=np.float64).ravel()
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan, math.nan
    med = float(np.median(x))
    if x.size == 1:
        return med, med, med
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level}")
    rng = np.random.default_rng(seed)
    boot = np.median(x[rng.integers(0, x.size, size=(n_boot, x.size))], axis=1)
    alpha = (1.0 - level) / 2.0
    lo, hi = (float(v) for v in np.quantile(boot, [alpha, 1.0 - alpha]))
    return med, lo, hi


def _boot_interval(d: np.ndarray, med: float, level: float, n_boot: int, seed: int,
                   method: str = "linear") -> tuple[float, float]:  # fmt: skip
    """Percentile bootstrap interval of the median of ``d`` at ``level`` (seeded); (med, med) for one value."""
    if d.size == 1:
        return med, med
    rng = np.random.default_rng(seed)
    boot = np.median(d[rng.integers(0, d.size, size=(n_boot, d.size))], axis=1)
    alpha = (1.0 - level) / 2.0
    lo, hi = np.quantile(boot, [alpha, 1.0 - alpha], method=method)  # type: ignore[call-overload]
    return float(lo), float(hi)


def _verdict(lo: float, hi: float, margin: float) -> str:
    """yes: the interval of RIC - DOB lies below -margin; no: above +margin; tie: within; else inconclusive."""
    if hi < -margin:
        return "yes"
    if lo > margin:
        return "no"
    if -margin <= lo and hi <= margin:
        return "tie"
    return "inconclusive"


_BIG = 1e300  # stand-in for +inf inside the arithmetic (differences of two failures are then 0, not NaN)


def _compare_worst(
    a: np.ndarray, b: np.ndarray, margin_rel: float, margin_abs: float, level: float, n_boot: int, seed: int
) -> Comparison:
    """:func:`compare_paired` with ``nonfinite="worst"`` when some value is not finite (module docstring)."""
    fa, fb = ~np.isfinite(a), ~np.isfinite(b)
    bad = int(np.count_nonzero(fa | fb))
    a2, b2 = np.where(fa, _BIG, a), np.where(fb, _BIG, b)
    d = a2 - b2  # BIG - BIG = 0: both failed, neither is better on that seed

    def back(v: float) -> float:  # every value derived from a BIG is >= BIG / 2 in magnitude
        return math.copysign(math.inf, v) if abs(v) > 1e299 else float(v)

    finite_b = np.abs(b[~fb])
    margin = margin_rel * (float(np.median(finite_b)) if finite_b.size else 0.0) + margin_abs
    med = back(float(np.median(d)))
    lo, hi = (back(v) for v in _boot_interval(d, med, level, n_boot, seed, method="inverted_cdf"))
    verdict = _verdict(lo, hi, margin)
    return Comparison(int(d.size), bad, back(float(np.median(a2))), back(float(np.median(b2))), med, lo, hi, margin,
                      level, verdict)  # fmt: skip


@dataclass(frozen=True)
class WorstComparison:
    """The outcome of :func:`compare_worst`: the worst value of each side (in the metric's own orientation,
    non-finite kept), the row it sits on, the absolute margin and the verdict (``yes``: A's worst is better)."""

    n_a: int  # rows of A
    n_b: int
    worst_a: float
    worst_b: float
    row_a: int  # index of A's worst row (-1 without rows); ties: the lowest index
    row_b: int
    margin: float
    lower_is_better: bool
    verdict: str  # yes, no or tie

    def as_dict(self) -> dict[str, float | int | str | bool]:
        return asdict(self)


def _worst(values: np.ndarray, lower_is_better: bool) -> tuple[float, int, float]:
    """(worst value, its index, its badness): badness = value (or -value), +inf for a non-finite value."""
    if values.size == 0:
        return math.nan, -1, math.inf
    bad = np.where(np.isfinite(values), values if lower_is_better else -values, np.inf)
    i = int(np.argmax(bad))  # the first of equal maxima: the lowest index
    return float(values[i]), i, float(bad[i])


def compare_worst(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    *,
    lower_is_better: bool = True,
    margin_rel: float = 0.05,
    margin_abs: float = 0.0,
) -> WorstComparison:
    """Worst-case comparison "A's worst row is better than B's" of a metric over the rows of a design (see
    the module docstring).

    Parameters
    ----------
    a, b : the metric per design row (e.g. per vertex, each the worst over its noise seeds) for controllers A
        and B; NaN or +-inf marks a row without a usable value (a run that did not finish), the worst of all.
        The two need not have the same rows: each side's worst is taken over its own.
    lower_is_better : True for errors, stop time, chattering; False for e.g. the in-band fraction.
    margin_rel : margin as a fraction of |worst of B|, >= 0.
    margin_abs : an absolute margin added to it (same unit as the metric), >= 0.
    """
    a = np.asarray(a, dtype=np.float64).ravel()
    b = np.asarray(b, dtype=np.float64).ravel()
    if a.size == 0 or b.size == 0:
        raise ValueError(f"a and b must hold at least one row each, got {a.size} and {b.size}")
    if not (margin_rel >= 0.0 and margin_abs >= 0.0):
        raise ValueError(f"margin_rel and margin_abs must be >= 0, got {margin_rel}, {margin_abs}")
    wa, ia, ba = _worst(a, lower_is_better)
    wb, ib, bb = _worst(b, lower_is_better)
    margin = (margin_rel * abs(wb) if math.isfinite(bb) else 0.0) + margin_abs
    if math.isinf(ba) and math.isinf(bb):
        verdict = "tie"
    elif ba < bb - margin:
        verdict = "yes"
    elif ba > bb + margin:
        verdict = "no"
    else:
        verdict = "tie"
    return WorstComparison(int(a.size), int(b.size), wa, wb, ia, ib, float(margin), bool(lower_is_better), verdict)


def fraction_true(flags: Sequence[bool] | np.ndarray) -> tuple[float, float, float]:
    """Fraction of True and its Wilson score interval at 95 % (for absolute claims over seeds)."""
    x = np.asarray(flags, dtype=bool)
    n = x.size
    if n == 0:
        return math.nan, math.nan, math.nan
    p = float(x.mean())
    z = 1.959963984540054
    den = 1 + z * z / n
    c = (p + z * z / (2 * n)) / den
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return p, max(0.0, c - h), min(1.0, c + h)
