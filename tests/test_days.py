"""Blocks of dates: the unit of work of build-db and optimize."""

import numpy as np

from pipeline.days import date_blocks, on_dates

DAY0 = np.datetime64("2005-01-01", "D")


def test_date_blocks_keep_a_dates_hours_together_and_bound_the_launches():
    dates = DAY0 + np.arange(10)
    window = (dates[:, None] + np.arange(24) * np.timedelta64(1, "h")).ravel()
    blocks = date_blocks([window, window[:48]], max_dates=32, max_launches=72)
    # 288 launches over 10 dates: 28.8 a date, at most 72 a block -> 2 dates, 5 blocks
    assert [b.size for b in blocks] == [2, 2, 2, 2, 2]
    np.testing.assert_array_equal(np.concatenate(blocks), dates)
    parts = [on_dates(window, b) for b in blocks]
    assert [p.size for p in parts] == [48] * 5
    np.testing.assert_array_equal(np.concatenate(parts), window)


def test_one_launch_a_date_makes_blocks_of_max_dates():
    days = (DAY0 + np.arange(70)).astype("datetime64[ns]") + np.timedelta64(6, "h")
    blocks = date_blocks([days], max_dates=32, max_launches=72)
    assert [b.size for b in blocks] == [24, 23, 23]
    assert date_blocks([days[:0]], 32, 72) == []
