"""Reliability indices (Morani et al. 2009, Sec. II.A; Table 2): a hand-computed 12-day table."""

import math

import numpy as np
import pytest

from pipeline.stats.indices import (
    decision_thresholds,
    forecast_lead_h,
    hoeffding_accuracy,
    reliability_indices,
)

SOURCES = ["sounding", "fc-18", "fc-06"]
ACTUAL = np.array([1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 1, 0], bool)
PRED = np.array(
    [
        [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],  # sounding: never predicts success
        [1, 1, 1, 1, 0, 0, 0, 1, 0, 0, 1, 1],  # fc-18: tp 0-3,10; fp 7,11; fn 4; tn 5,6,8,9
        [1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 1, 1],  # fc-06: tp 6; fp 11; fn none; tn 5
    ],
    bool,
)
LN20 = math.log(2 / 0.1)


def test_hand_computed_table():
    r = reliability_indices(PRED, ACTUAL, delta=0.1, min_count=5)
    np.testing.assert_array_equal(r.n, [12, 12, 12])
    np.testing.assert_array_equal(r.tp, [0, 5, 6])
    np.testing.assert_array_equal(r.fp, [0, 2, 1])
    np.testing.assert_array_equal(r.fn, [6, 1, 0])
    np.testing.assert_array_equal(r.tn, [6, 4, 5])
    assert r.i1[1] == pytest.approx(5 / 7) and r.i1[2] == pytest.approx(6 / 7)
    assert r.i2[0] == pytest.approx(1.0)
    assert r.i2[1] == pytest.approx(1 / 6) and r.i2[2] == 0.0
    assert r.accuracy_i1[1] == pytest.approx(math.sqrt(LN20 / 14))
    assert r.accuracy_i2[1] == pytest.approx(math.sqrt(LN20 / 12))
    assert r.accuracy[1] == pytest.approx(math.sqrt(LN20 / 24))
    assert r.i1_reason[1] == "" and r.i2_reason == ("", "", "")


def test_no_predicted_success_leaves_i1_undefined():
    r = reliability_indices(PRED, ACTUAL, min_count=5)
    assert np.isnan(r.i1[0]) and np.isnan(r.accuracy_i1[0])
    assert r.i1_reason[0].startswith("undefined (n=0)")
    # too few conditioning cases is undefined too, and says how many there were
    r8 = reliability_indices(PRED, ACTUAL, min_count=8)
    assert np.isnan(r8.i1[1]) and r8.i1_reason[1].startswith("undefined (n=7)")
    assert np.isnan(r8.i2[1]) and "6 actual successes < min_count 8" in r8.i2_reason[1]


def test_invalid_days_are_not_counted():
    valid = np.ones_like(PRED)
    valid[2, 0] = False  # fc-06 missing on day 0 (a tp)
    r = reliability_indices(PRED, ACTUAL, valid)
    assert (r.n[2], r.tp[2], r.fp[2], r.fn[2], r.tn[2]) == (11, 5, 1, 0, 5)
    assert r.i1[2] == pytest.approx(5 / 6)


def test_hoeffding_paper_figure():
    # the paper: more than 170 trajectories give 10 % accuracy with probability > 90 %
    assert hoeffding_accuracy(170, 0.1) < 0.1 < hoeffding_accuracy(149, 0.1)
    assert np.isnan(hoeffding_accuracy(0, 0.1))


def test_thresholds_per_lead_sorted():
    r = reliability_indices(PRED, ACTUAL)
    rows = decision_thresholds(SOURCES, r)
    assert [(lead, j) for lead, _, j in rows] == [(18, 1), (6, 2)]
    assert rows[0][1] == pytest.approx(5 / 7)
    assert forecast_lead_h("fc-66") == 66 and forecast_lead_h("sounding") is None
