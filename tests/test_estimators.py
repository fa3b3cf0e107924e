"""The estimators of what a catalog has not seen and the two-sample statistics of state
distributions, against cases worked by hand, closed forms and simulated samples."""

import naive
import numpy as np
import pytest
from scipy.stats import chi2

from mspackings.workflows._estimators import (chao1, chi_square, coverage, fit_exponential,
                                              good_turing_unseen, outcome_counts,
                                              resample_counts, sampling_level, total_variation,
                                              wilson_interval)

from tolerances import ROUNDING


def test_estimators_on_cases_worked_by_hand():
    z = 1.959963984540054
    assert wilson_interval(5, 10) == pytest.approx(naive.wilson_interval(5, 10, z), rel=ROUNDING)
    assert good_turing_unseen([1, 1, 2, 6], 10) == 0.2
    assert coverage([1, 1, 2, 6]) == pytest.approx(1 - 2 / 10)
    assert chao1([1, 1, 1, 2, 5])[0] == 6.5  # 5 + 3*2 / (2*2)
    assert chao1([1, 1, 3])[0] == 4.0  # 3 + 2*1 / (2*1)
    est, lo, hi = chao1([3, 4, 5])
    assert est == lo == hi == 3.0
    est, lo, hi = chao1([1] * 6 + [2] * 2 + [9])
    assert lo < est < hi and lo >= 9
    a, se, b = fit_exponential([3, 4, 5, 6], np.exp(1.2 * np.array([3, 4, 5, 6]) + 0.3))
    assert a == pytest.approx(1.2) and b == pytest.approx(0.3)
    assert se == pytest.approx(0, abs=ROUNDING)


def test_good_turing_tracks_the_unseen_mass_and_chao1_is_biased_low():
    k = np.arange(1, 3001)
    p = k ** -1.5
    p /= p.sum()
    gt, true, c1 = [], [], []
    for seed in range(30):
        counts = np.random.default_rng(seed).multinomial(4000, p)
        seen = counts > 0
        gt.append(good_turing_unseen(counts[seen], 4000))
        true.append(p[~seen].sum())
        c1.append(chao1(counts[seen])[0])
    assert np.mean(gt) == pytest.approx(np.mean(true), rel=0.1)  # sampling error of 30 runs
    assert max(c1) < len(k)  # far below the 3000 states present: a lower bound


def test_distribution_chi_square_by_hand_and_pooling():
    a = np.array([0] * 50 + [1] * 50)
    b = np.array([0] * 70 + [1] * 30)
    # by hand: column totals 120, 80 over 200 trials; expected 60 and 40 in each row
    stat = 2 * ((50 - 60) ** 2 / 60 + (50 - 40) ** 2 / 40)
    got = chi_square(a, b)
    assert got[0] == pytest.approx(stat) and got[1] == 1
    assert got[2] == pytest.approx(chi2.sf(stat, 1))
    assert chi_square(a, a.copy()) == (0.0, 1, 1.0)
    # outcomes expected fewer than 5 times are pooled into one bin: 3 bins, 2 degrees of freedom
    rare_a = np.concatenate([a, [7, 8, -1]])
    rare_b = np.concatenate([b, [9, -2]])
    assert chi_square(rare_a, rare_b)[1] == 2


def test_outcome_counts_and_total_variation_by_hand():
    assert outcome_counts(np.array([3, -1, 3, 0, -2, 3])) == {0: 1, 3: 3}
    assert total_variation({0: 1, 3: 3}, {0: 1, 3: 3}) == 0.0
    assert total_variation({0: 2}, {1: 5}) == 1.0  # disjoint supports
    # P_a = (1/2, 1/2, 0), P_b = (1/4, 1/4, 1/2): half of 1/4 + 1/4 + 1/2
    assert total_variation({0: 1, 1: 1}, {0: 1, 1: 1, 2: 2}) == pytest.approx(0.5, rel=ROUNDING)


def test_resamples_keep_the_size_and_the_sampling_level_falls_as_one_over_root_n():
    rng = np.random.default_rng(3)
    counts = {0: 500, 1: 300, 2: 200}
    draw = resample_counts(rng, counts)
    assert set(draw) == set(counts) and sum(draw.values()) == 1000
    small = sampling_level(np.random.default_rng(0), counts)
    large = sampling_level(np.random.default_rng(0), {k: 100 * v for k, v in counts.items()})
    # the TV of two samples of n is O(1/sqrt(n)): a hundred times the trials, a tenth the level
    assert 0.0 < large < small and small / large == pytest.approx(10.0, rel=0.3)
    assert sampling_level(np.random.default_rng(5), counts) == \
        sampling_level(np.random.default_rng(5), counts)  # seeded: reproducible
