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
    assert (out["gear"].accuracy_n, out["gear"].precision_n) == pytest.approx(accuracy_precision(labels[:3], preds[:3]))
    assert out["shaft"].accuracy_n == pytest.approx(0.05 * 35)
    assert str(out["shaft"]) == f"{0.05 * 35:.3g} ± {out['shaft'].precision_n:.3g}"
    with pytest.raises(ValueError, match="groups"):
        accuracy_precision_by_group(labels, preds, groups[:2])
