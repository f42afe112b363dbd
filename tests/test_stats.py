"""The study's statistics: the paired signed-rank test is scipy's exact Wilcoxon test, computed faster."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats as scipy_stats

from sim2real.analysis.stats import paired_signed_rank

#: paired rewards in whole tenths (the resolution of a mean of 10 whole test rewards): ties and zeros are common
TENTHS = st.lists(st.tuples(st.integers(0, 40), st.integers(0, 40)), min_size=0, max_size=10)


@settings(max_examples=60, deadline=None)
@given(pairs=TENTHS)
def test_the_signed_rank_test_is_scipys_exact_wilcoxon_bit_for_bit(pairs: list[tuple[int, int]]) -> None:
    first = np.array([a for a, _ in pairs], dtype=float) / 10.0
    second = np.array([b for _, b in pairs], dtype=float) / 10.0
    test = paired_signed_rank(first, second, resolution=0.1)
    units = np.round((first - second) / 0.1).astype(int)
    nonzero = units[units != 0]
    assert (test.seeds, test.zero_differences, test.pairs) == (len(pairs), len(pairs) - nonzero.size, nonzero.size)
    if nonzero.size < 2:
        assert np.isnan(test.p_value) and np.isnan(test.statistic)
        return
    exact = scipy_stats.PermutationMethod(n_resamples=np.inf)
    reference = scipy_stats.wilcoxon(nonzero, zero_method="wilcox", alternative="greater", method=exact)
    assert test.statistic == float(reference.statistic)
    assert test.p_value == float(reference.pvalue)


def test_a_clear_difference_is_significant_and_its_mirror_is_not() -> None:
    first, second = np.array([5.0, 6.1, 7.2, 8.3, 6.4, 7.5, 5.6]), np.zeros(7)
    assert paired_signed_rank(first, second, resolution=0.1).p_value == 1 / 2**7  # only all-positive is as large
    assert paired_signed_rank(second, first, resolution=0.1).p_value == 1.0
