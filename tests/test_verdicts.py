"""The verdict logic on constructed rows (ricsmc.report.verdicts). Oracle: the documented decision rule applied
to data whose answer is known by construction."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ricsmc.report.verdicts import compare_paired, fraction_true

RNG = np.random.default_rng(42)
B = 1.0 + 0.1 * RNG.standard_normal(200)


def test_clear_win():
    """A = 0.8 B per seed (20 % lower, margin 5 %): yes, with the interval around -0.2 median(B)."""
    c = compare_paired(0.8 * B, B)
    assert c.verdict == "yes"
    assert c.hi < -c.margin and c.lo <= c.diff <= c.hi
    assert c.diff == pytest.approx(-0.2 * np.median(B), rel=0.05)


def test_clear_loss():
    """A = 1.3 B per seed: no."""
    assert compare_paired(1.3 * B, B).verdict == "no"


def test_tie_within_the_margin():
    """A = B + noise of 1 % of B, zero mean, margin 5 %: tie (the interval lies inside +-margin)."""
    a = B + 0.01 * RNG.standard_normal(B.size)
    c = compare_paired(a, B)
    assert c.verdict == "tie" and -c.margin <= c.lo and c.hi <= c.margin


def test_straddling_a_margin_is_inconclusive():
    """A = B - 5 % of B +- 10 % noise over 40 seeds: the interval crosses -margin: inconclusive."""
    b = B[:40]
    a = 0.95 * b + 0.1 * RNG.standard_normal(b.size)
    c = compare_paired(a, b)
    assert c.lo < -c.margin < c.hi
    assert c.verdict == "inconclusive"


def test_a_near_tie_on_one_seed_is_not_a_win():
    """The report's old failure: 0.6988 vs 0.6968 rad on one seed was called a difference. With a 5 % margin the
    2e-3 difference is a tie; n = 1 gives a degenerate interval."""
    c = compare_paired([0.6968], [0.6988])
    assert c.n == 1 and c.lo == c.hi == pytest.approx(-0.002)
    assert c.verdict == "tie"


def test_nonfinite_pairs_make_it_inconclusive_and_are_counted():
    """A diverged run's NaN metric is counted, not silently dropped."""
    a = 0.5 * B.copy()
    a[3] = math.nan
    c = compare_paired(a, B)
    assert c.n_nonfinite == 1 and c.n == B.size - 1 and c.verdict == "inconclusive"


def test_bootstrap_is_seeded_and_the_interval_covers_the_truth():
    """Determinism (same seed, same interval) and coverage: over 100 synthetic data sets with a known median
    difference of -0.1 the 95 % interval covers it in at least 85 of them (percentile bootstrap of a median)."""
    assert compare_paired(0.9 * B, B, seed=3) == compare_paired(0.9 * B, B, seed=3)
    rng = np.random.default_rng(7)
    hits = 0
    for s in range(100):
        b = 1.0 + rng.standard_normal(60)
        a = b - 0.1 + 0.2 * rng.standard_normal(60)
        c = compare_paired(a, b, n_boot=500, seed=s)
        hits += c.lo <= -0.1 <= c.hi
    assert hits >= 85


def test_bad_arguments_name_the_problem():
    with pytest.raises(ValueError, match="pair up"):
        compare_paired([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="level must be in"):
        compare_paired([1.0], [1.0], level=1.5)


def test_wilson_interval():
    """Oracle: closed form: 9 of 10 true gives p = 0.9 and the Wilson 95 % interval [0.596, 0.982]."""
    p, lo, hi = fraction_true([True] * 9 + [False])
    assert p == 0.9 and lo == pytest.approx(0.5958, abs=1e-3) and hi == pytest.approx(0.9821, abs=1e-3)


@pytest.mark.parametrize("n", [1, 2, 7, 10, 32, 40, 129])
def test_wilson_interval_is_the_closed_form_at_every_count(n):
    """Oracle: the closed-form Wilson score interval at 95 % (Wilson 1927), written out here: z = 1.959963984540054
    (the 0.975 quantile of the normal), centre (p + z^2/2n) / (1 + z^2/n), half-width
    z sqrt(p (1 - p)/n + z^2/4n^2) / (1 + z^2/n), clipped to [0, 1]; for every k of 0..n to 1e-12, and the
    fraction exactly k/n. No flags give NaN."""
    z = 1.959963984540054
    for k in range(n + 1):
        p, lo, hi = fraction_true([True] * k + [False] * (n - k))
        q = k / n
        den = 1 + z * z / n
        centre = (q + z * z / (2 * n)) / den
        half = z * math.sqrt(q * (1 - q) / n + z * z / (4 * n * n)) / den
        assert p == q
        assert lo == pytest.approx(max(0.0, centre - half), abs=1e-12), (k, n)
        assert hi == pytest.approx(min(1.0, centre + half), abs=1e-12), (k, n)
    assert all(math.isnan(v) for v in fraction_true([]))


def test_worst_mode_counts_a_failed_run_as_plus_infinity():
    """Oracle: the documented rule of nonfinite="worst" on single pairs (a failure is +inf, two failures tie) and
    on a set where every finite pair favours A but most of A's runs failed (median +inf: no)."""
    nan, inf = math.nan, math.inf
    assert compare_paired([nan], [1.0], nonfinite="worst").verdict == "no"
    won = compare_paired([1.0], [inf], nonfinite="worst")
    assert won.verdict == "yes" and won.diff == -inf and won.median_b == inf and won.n_nonfinite == 1
    both = compare_paired([nan], [nan], nonfinite="worst")
    assert both.diff == 0.0 and both.verdict == "tie" and both.n == 1
    a = 0.5 * B.copy()
    a[: int(0.8 * B.size)] = nan
    c = compare_paired(a, B, nonfinite="worst")
    assert c.verdict == "no" and c.lo == inf and c.n == B.size and c.n_nonfinite == int(0.8 * B.size)
    assert c.margin == pytest.approx(0.05 * np.median(B))  # from B's finite values
    # finite data: the same result as the default mode
    assert compare_paired(0.8 * B, B, nonfinite="worst") == compare_paired(0.8 * B, B)
    with pytest.raises(ValueError, match="nonfinite must be"):
        compare_paired([1.0], [1.0], nonfinite="drop")
