#!/usr/bin/python3
"""Checks stats.py on data small enough to work out by hand (ctest: stats).

  /usr/bin/python3 scripts/test_stats.py

The bootstrap cases are ones whose resampling distribution can be enumerated: the interval's
endpoints are then fixed values that 10000 seeded resamples reproduce exactly (each endpoint
sits well inside a block of equal resampled values, far from the block's edges).
"""
import os
import sys

import numpy as np
from scipy.stats import mannwhitneyu

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import stats  # noqa: E402


def flat(value):
    """A value, a (point, (low, high)) pair or an array as one list of floats; None stays."""
    if value is None:
        return None
    if isinstance(value, (tuple, list, np.ndarray)):
        out = []
        for v in value:
            inner = flat(v)
            out.extend([None] if inner is None else inner)
        return out
    return [float(value)]


def check(name, got, want):
    g, w = flat(got), flat(want)
    if g is None or w is None or None in g or None in w:
        ok = g == w
    else:
        ok = len(g) == len(w) and np.allclose(g, w)
    assert ok, f"{name}: got {got}, want {want}"


def test_iqm():
    # 8 runs: int(8/4) = 2 cut from each end, mean(3, 4, 5, 6) = 4.5.
    check("iqm 1..8", stats.iqm(range(1, 9)), 4.5)
    # 5 runs, unsorted: 1 cut from each end, mean(2, 3, 4) = 3.
    check("iqm of 5", stats.iqm([5, 1, 4, 2, 3]), 3.0)
    # 10 runs: int(10/4) = 2 cut from each end, mean(3..8) = 5.5.
    check("iqm 1..10", stats.iqm(range(1, 11)), 5.5)
    # An outlier does not move it: [0, 0, 0, 100] -> mean(0, 0) = 0 (the mean is 25).
    check("iqm outlier", stats.iqm([0, 0, 0, 100]), 0.0)
    # 3 runs: int(3/4) = 0 cut, the plain mean 2.
    check("iqm of 3", stats.iqm([1, 2, 3]), 2.0)


def test_iqm_ci():
    # [0, 0, 0, 1]: a resample of 4 holds k ones, k ~ Binomial(4, 1/4), and its IQM (the mean
    # of the middle two sorted) is 0 for k <= 1 (p = 81/256 + 108/256 = 0.738), 0.5 for k = 2
    # (54/256 = 0.211) and 1 for k >= 3 (13/256 = 0.051). 95%: the 2.5th percentile is 0 and the
    # 97.5th is 1 (0.738 + 0.211 = 0.949 < 0.975). 80%: the 90th percentile is 0.5.
    check("iqm_ci [0,0,0,1]", stats.iqm_ci([0, 0, 0, 1]), (0.0, (0.0, 1.0)))
    check("iqm_ci 80%", stats.iqm_ci([0, 0, 0, 1], confidence=0.8)[1], (0.0, 0.5))
    # Stratified: task a's runs are 0 and 0, task b's 10 and 10. Each resample keeps two runs of
    # each task, so it is always [0, 0, 10, 10], IQM mean(0, 10) = 5: the interval is [5, 5].
    check("iqm_ci stratified", stats.iqm_ci({"a": [0, 0], "b": [10, 10]}), (5.0, (5.0, 5.0)))
    # The same four runs pooled as one task: k tens ~ Binomial(4, 1/2); IQM 0 for k <= 1
    # (5/16 = 0.31), 5 for k = 2 (6/16), 10 for k >= 3 (5/16): the interval is [0, 10].
    check("iqm_ci pooled", stats.iqm_ci([0, 0, 10, 10]), (5.0, (0.0, 10.0)))
    # One run cannot be resampled into anything else: no interval.
    check("iqm_ci one run", stats.iqm_ci({"a": [3.0], "b": [1, 2]})[1], None)
    # Seeded: the same interval every time.
    data = [0.3, 1.2, 2.2, 2.9, 3.1, 4.8, 5.0]
    assert stats.iqm_ci(data) == stats.iqm_ci(data), "iqm_ci is not reproducible"


def test_probability_of_improvement():
    # [1, 2] over [0, 3]: pairs (1,0) yes, (1,3) no, (2,0) yes, (2,3) no: 2 of 4 = 0.5.
    check("P [1,2]>[0,3]", stats.probability_of_improvement([1, 2], [0, 3])[0], 0.5)
    # [1, 2, 3] over [2, 0]: (1,2) 0, (1,0) 1, (2,2) a tie 1/2, (2,0) 1, (3,2) 1, (3,0) 1:
    # 4.5 of 6 = 0.75.
    check("P with a tie", stats.probability_of_improvement([1, 2, 3], [2, 0])[0], 0.75)
    # Against scipy's Mann-Whitney U on other data: U / (n m).
    rng = np.random.default_rng(1)
    x, y = rng.integers(0, 5, 9).astype(float), rng.integers(0, 5, 6).astype(float)
    check("P = U/(nm)", stats.probability_of_improvement(x, y, reps=100)[0],
          mannwhitneyu(x, y).statistic / (9 * 6))
    # Always above: 1 with the interval [1, 1].
    check("P always", stats.probability_of_improvement([1, 1], [0, 0]), (1.0, (1.0, 1.0)))
    # [0, 1] over [0.5, 0.5]: a resample of X holds k ones, k ~ Binomial(2, 1/2), P = k/2:
    # 0 (1/4), 0.5 (1/2), 1 (1/4). Point 0.5, interval [0, 1].
    check("P resampled", stats.probability_of_improvement([0, 1], [0.5, 0.5]), (0.5, (0.0, 1.0)))
    # Two tasks: X above on a (1), below on b (0): the mean 0.5, and no resample changes it.
    check("P two tasks", stats.probability_of_improvement({"a": [1, 1], "b": [0, 0]},
                                                          {"a": [0, 0], "b": [1, 1]}),
          (0.5, (0.5, 0.5)))
    # Tasks that do not match are refused.
    try:
        stats.probability_of_improvement({"a": [1, 2]}, {"b": [1, 2]})
        raise AssertionError("mismatched tasks were accepted")
    except ValueError as e:
        assert "same tasks" in str(e), e


def test_performance_profile():
    # [1, 2, 3, 4] above tau 0: all (1); above 2: 3 and 4 (0.5); above 4: none (0).
    fractions, low, high = stats.performance_profile([1, 2, 3, 4], [0, 2, 4])
    check("profile", fractions, [1.0, 0.5, 0.0])
    # Bands: at tau 0 and 4 every resample gives 1 and 0. At tau 2 the count above is
    # Binomial(4, 1/2) / 4: 0 with p 1/16 = 0.0625 >= 0.025, and at most 0.75 with p 15/16 =
    # 0.9375 < 0.975: the band is [0, 1].
    check("profile low", low, [1.0, 0.0, 0.0])
    check("profile high", high, [1.0, 1.0, 0.0])
    # Two tasks weigh the same: at tau 2, a gives 0.5 and b ([5, 5]) 1: 0.75; b never varies,
    # so the band is [(0 + 1)/2, (1 + 1)/2] = [0.5, 1].
    fractions, low, high = stats.performance_profile({"a": [1, 2, 3, 4], "b": [5, 5]}, [0, 2, 4])
    check("profile two tasks", fractions, [1.0, 0.75, 0.5])
    check("profile two tasks low", low, [1.0, 0.5, 0.5])
    check("profile two tasks high", high, [1.0, 1.0, 0.5])
    # One run: no band.
    fractions, low, high = stats.performance_profile([2.0], [1, 3])
    check("profile one run", fractions, [1.0, 0.0])
    assert low is None and high is None
    check("tau grid", stats.tau_grid([3, 1, 2], points=5), [1, 1.5, 2, 2.5, 3])
    check("tau grid flat", stats.tau_grid([2, 2]), [2])


def test_bad_input():
    for bad, message in [([], "no scores for task"), ([1.0, float("nan")], "finite")]:
        try:
            stats.iqm_ci(bad)
            raise AssertionError(f"{bad} was accepted")
        except ValueError as e:
            assert message in str(e), e


def main():
    test_iqm()
    test_iqm_ci()
    test_probability_of_improvement()
    test_performance_profile()
    test_bad_input()
    print("stats: PASS")


if __name__ == "__main__":
    main()
