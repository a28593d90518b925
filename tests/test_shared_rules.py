"""One rule per concept (issue 18): the time axis, the coverage rule, the flight window, the
balloon checked at load, each config section's own checks, the product attributes."""

from __future__ import annotations

import re

import numpy as np
import pytest

from pipeline.balloon.ascent import flight_duration_s, reference_profile, scale_factor
from pipeline.config import Fetch, Stats, Target, Zone, load_config
from pipeline.coverage import analyses_cover, gridded_times_needed, run_covers
from pipeline.days import altitude_grid, slowest_flight_s
from pipeline.errors import ConfigError
from pipeline.outputs import (
    CF_CONVENTIONS,
    data_label,
    lead_source,
    product_attrs,
    synthetic_label,
)
from pipeline.timeaxis import iso, iso_utc, launch_label, step_seconds, to_datetime64, to_seconds

from .conftest import write_config

LAUNCH = np.datetime64("2007-01-15T06:00", "ns")
LAUNCH_S = 1_168_840_800.0
"""2007-01-15 06:00 UTC in seconds since 1970 (13528 days and 6 hours)."""
HOUR = 3600.0


# ----------------------------------------------------------------------------- time axis


def test_time_axis_round_trips_and_formats():
    assert to_seconds(LAUNCH) == LAUNCH_S == 13528 * 86400 + 6 * HOUR
    assert to_datetime64(LAUNCH_S + 0.5) == LAUNCH + np.timedelta64(500, "ms")
    assert step_seconds(np.array([3, 66], dtype="timedelta64[h]")).tolist() == [10800.0, 237600.0]
    assert iso(LAUNCH_S + 59.6) == "2007-01-15T06:01:00"  # rounded to the second
    assert iso(LAUNCH + np.timedelta64(59, "s"), "m") == "2007-01-15T06:00"  # truncated
    assert [launch_label(LAUNCH, w) for w in (False, True)] == ["2007-01-15", "2007-01-15T06"]
    assert iso_utc([LAUNCH_S, LAUNCH_S - 18 * HOUR]).tolist() == [
        "2007-01-15T06:00:00Z",
        "2007-01-14T12:00:00Z",
    ]


# ----------------------------------------------------------------------------- coverage rule


def test_analyses_cover_refuses_a_gap_longer_than_one_and_a_half_steps():
    hourly = LAUNCH_S + HOUR * np.arange(-6.0, 4.0)
    lo, hi = np.array([LAUNCH_S]), np.array([LAUNCH_S + 3 * HOUR])
    assert analyses_cover(hourly, lo, hi).tolist() == [True]
    assert analyses_cover(hourly, lo, hi + HOUR).tolist() == [False]  # beyond the last
    gap = np.delete(hourly, [7, 8])  # 07 and 08 UTC missing: a 3 h gap in the flight
    assert analyses_cover(gap, lo, hi).tolist() == [False]
    steps = np.array([0.0, 3.0, 6.0, 9.0]) * HOUR
    init = LAUNCH_S - 6 * HOUR
    assert run_covers(steps, init, lo, hi).tolist() == [True]
    assert run_covers(steps, init, lo, hi + 0.5 * HOUR).tolist() == [False]


def test_gridded_times_needed_by_hand():
    """Launch 06 UTC, flight 3 h, sounding 6 h before, hourly analyses; runs at 00 and 12 UTC
    every 3 h: fc-06 is 00 UTC's (steps 6, 9 h), fc-18 the day before's 12 UTC (18, 21 h)."""
    analyses, inits, steps_s = gridded_times_needed(
        np.array([LAUNCH_S]), 3 * HOUR, 6, HOUR, (6, 18), (0, 12), 3 * HOUR
    )
    assert analyses.tolist() == (LAUNCH + np.arange(-6, 4) * np.timedelta64(1, "h")).tolist()
    assert inits.tolist() == [
        np.datetime64("2007-01-14T12:00", "ns").tolist(),
        np.datetime64("2007-01-15T00:00", "ns").tolist(),
    ]
    assert (steps_s / HOUR).tolist() == [6.0, 9.0, 18.0, 21.0]


# ----------------------------------------------------------------------------- flight window


def test_flight_duration_is_the_reference_top_time_over_k_rounded_up():
    t_h_hat = np.array([np.nan, 100.0, 3600.2])
    assert flight_duration_s(t_h_hat) == 3601.0
    assert flight_duration_s(t_h_hat, 0.5) == 7201.0


def test_slowest_flight_is_the_free_lift_min_ascent(tmp_path):
    cfg = load_config(write_config(tmp_path / "c.toml"))
    b = cfg.balloon
    t_h = reference_profile(b, altitude_grid(cfg.stats)).t_h_s
    k = float(scale_factor(b.free_lift_min, b.reference_free_lift, b))
    assert k < 1.0
    assert slowest_flight_s(cfg) == np.ceil(np.nanmax(t_h) / k) > np.nanmax(t_h)


# ----------------------------------------------------------------------------- config at load


def test_a_balloon_without_net_lift_is_refused_at_load(tmp_path):
    """tau_bar = 8 > sigma (about 7.2 for helium): L = mu (sigma / tau - 1) - 1 < 0 (Eq. 9)."""
    path = write_config(tmp_path / "c.toml", balloon={"gas_temperature_ratio": 8.0})
    message = (
        f"{path.resolve()}: balloon: free lift 0.06 gives no net lift "
        "(L = mu (sigma/tau - 1) - 1 <= 0 with gas_temperature_ratio 8.0)"
    )
    with pytest.raises(ConfigError, match=re.escape(message) + "$"):
        load_config(path)


def test_a_thermal_balloon_that_cannot_lift_off_is_refused_at_load(tmp_path):
    """A 10 m3 envelope is full on the ground: it vents the gas that would lift 3.3 t."""
    path = write_config(tmp_path / "c.toml", balloon={"model": "thermal", "volume_max_m3": 10.0})
    with pytest.raises(
        ConfigError, match=r"c\.toml: balloon: free lift 0\.12 does not lift the balloon off"
    ):
        load_config(path)


def test_each_section_checks_its_own_fields():
    where = "c.toml"
    inside, crossing = Zone(0.0, 1.0, 0.0, 1.0), Zone(0.5, 2.0, 0.5, 2.0)
    assert inside.overlaps(crossing) and not inside.overlaps(Zone(1.0, 2.0, 0.0, 1.0))
    with pytest.raises(ConfigError, match=r"^c\.toml: target\.zones\[1\]: expected a rectangle"):
        Target(19000.0, 21000.0, (inside, crossing)).validate(where)
    with pytest.raises(ConfigError, match=r"^c\.toml: target\.zones\[0\]\.lon_min: expected <"):
        Zone(0.0, 1.0, 2.0, 1.0).validate(where, "target.zones[0]")
    with pytest.raises(
        ConfigError,
        match=r"^c\.toml: stats\.altitude_top_m: expected >= target\.altitude_max_m \(21000\.0\)",
    ):
        Stats(altitude_top_m=20000.0).validate(where, Target(19000.0, 21000.0, (inside,)))
    with pytest.raises(ConfigError, match=r"^c\.toml: fetch\.gfs_resolution_deg: expected 0\.25"):
        Fetch(gfs_resolution_deg=0.3).validate(where)


# ----------------------------------------------------------------------------- product labels


def test_product_attributes_and_labels():
    class Cfg:
        sha256 = "ab" * 32

    attrs = product_attrs(Cfg(), title="t", history="h", source="s", synthetic=1, extra=2.0)
    assert list(attrs) == [
        "Conventions",
        "title",
        "history",
        "source",
        "config_sha256",
        "synthetic",
        "extra",
    ]
    assert attrs["Conventions"] == CF_CONVENTIONS == "CF-1.8"
    assert attrs["config_sha256"] == "ab" * 32
    assert synthetic_label(True) == " (SYNTHETIC world)" and synthetic_label(False) == ""
    assert data_label(True) == "SYNTHETIC world, not real data" and data_label(False) == "real data"
    assert lead_source(6) == "fc-06" and lead_source(66.0) == "fc-66"
