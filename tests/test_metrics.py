import math

import numpy as np
import pytest

from gripforce.metrics import accuracy_precision, accuracy_precision_by_group


def test_hand_computed():
    # d = l - p = [0.1, 0.0, -0.2]; mean = -1/30; deviations 2/15, 1/30, -1/6
    a, p = accuracy_precision([0.5, 0.4, 0.3], [0.4, 0.4, 0.5])
    assert a == pytest.approx(-35 / 30)
    expected_std = math.sqrt(((2 / 15) ** 2 + (1 / 30) ** 2 + (1 / 6) ** 2) / 2)
    assert p == pytest.approx(expected_std * 35)
    assert p == pytest.approx(5.3463, abs=1e-4)


def test_scale_and_sign():
    a, p = accuracy_precision([0.2, 0.2], [0.1, 0.1], scale=10.0)
    assert a == pytest.approx(1.0) and p == pytest.approx(0.0)  # predicting low is a positive A


def test_single_pair_has_no_precision():
    a, p = accuracy_precision([0.5], [0.25])
    assert a == pytest.approx(8.75) and math.isnan(p)


def test_bad_input():
    with pytest.raises(ValueError, match="equal length"):
        accuracy_precision([0.1, 0.2], [0.1])
    with pytest.raises(ValueError, match="at least one"):
        accuracy_precision([], [])
    with pytest.raises(ValueError, match="finite"):
        accuracy_precision([np.nan], [0.1])


def test_by_group():
    labels = [0.5, 0.4, 0.3, 0.9, 0.8]
    preds = [0.4, 0.4, 0.5, 0.9, 0.7]
    groups = ["gear", "gear", "gear", "shaft", "shaft"]
    out = accuracy_precision_by_group(labels, preds, groups)
    assert list(out) == ["gear", "shaft"]
    assert out["gear"].n == 3
    assert (out["gear"].accuracy_n, out["gear"].precision_n) == pytest.approx(
        accuracy_precision(labels[:3], preds[:3])
    )
    assert out["shaft"].accuracy_n == pytest.approx(0.05 * 35)
    assert str(out["shaft"]) == f"{0.05 * 35:.3g} ± {out['shaft'].precision_n:.3g}"
    with pytest.raises(ValueError, match="groups"):
        accuracy_precision_by_group(labels, preds, groups[:2])


def test_coverage_counts_inside_below_and_below_the_safe_force():
    from gripforce.metrics import coverage_by_group, interval_half_width

    labels = [10.0, 12.0, 7.0, 20.0, 5.0, 9.5]
    lower = [9.0, 9.0, 9.0, 9.0, 8.0, 8.0]
    upper = [11.0, 11.0, 11.0, 11.0, 12.0, 12.0]
    got = coverage_by_group(labels, lower, upper, margin_n=1.5, groups=["a", "a", "a", "a", "b", "b"])
    # a: 10 inside; 12 and 20 above; 7 below the lower bound and below 9 - 1.5 = 7.5
    assert (
        got["a"].n == 4 and got["a"].inside == 0.25 and got["a"].below == 0.25 and got["a"].below_safe == 0.25
    )
    # b: 5 below 8 and below 6.5; 9.5 inside
    assert got["b"].inside == 0.5 and got["b"].below == 0.5 and got["b"].below_safe == 0.5
    assert got["all"].n == 6 and got["all"].inside == 2 / 6
    assert list(got) == ["a", "b", "all"]
    assert interval_half_width([3.0, 0.0], 4.0, 2.0).tolist() == [10.0, 8.0]  # 2 sqrt(3² + 4²), 2 x 4
    with pytest.raises(ValueError, match="one, non-zero length"):
        coverage_by_group([1.0], [0.0, 0.0], [2.0], 0.0, ["a"])
