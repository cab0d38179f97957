"""The project's statistics against published values and exact small cases."""

import pytest

from robossl.stats import (
    binomial_interval,
    fisher_p,
    paired_p,
    rate_difference_interval,
    sign_test,
    wilson_interval,
)


def test_binomial_intervals_match_their_definitions():
    assert binomial_interval(5, 10) == pytest.approx((0.1871, 0.8129), abs=1e-4)
    assert binomial_interval(0, 10)[0] == 0.0 and binomial_interval(10, 10)[1] == 1.0
    assert binomial_interval(0, 0) == (0.0, 1.0)
    low, high = wilson_interval(5, 10)
    assert low > binomial_interval(5, 10)[0] and high < binomial_interval(5, 10)[1]


def test_rate_difference_interval_is_newcombes_method_10():
    # Newcombe (1998), Statistics in Medicine 17, Table II, example (a): 56/70 - 48/80
    assert rate_difference_interval(56, 70, 48, 80) == pytest.approx((0.0524, 0.3339), abs=1e-4)


def test_paired_tests_count_only_the_pairs_that_differ():
    a, b = [1.0] * 6 + [5.0], [2.0] * 6 + [5.0]
    test = sign_test(a, b)
    assert (test.pairs, test.a_lower, test.b_lower, test.ties) == (7, 6, 0, 1)
    assert test.p == pytest.approx(2 / 64)
    assert paired_p(a, b, "less") == pytest.approx(1 / 64)
    assert paired_p(a, b, "greater") == pytest.approx(1.0)
    assert paired_p([1.0, 2.0], [1.0, 2.0]) == 1.0
    assert paired_p(a, b, "less", "wilcoxon") < 0.05
    with pytest.raises(ValueError, match="paired"):
        sign_test([1.0], [1.0, 2.0])


def test_fisher_exact_p():
    assert fisher_p(3, 10, 8, 10) == pytest.approx(0.0698, abs=1e-4)
    assert fisher_p(5, 10, 5, 10) == pytest.approx(1.0)
