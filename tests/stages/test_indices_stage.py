"""`indices` stage (Morani et al. 2009, Table 1 and 2): success tagging of straight-line
trajectories built to match a hand-computed 12-day table, one actual success found only
between grid altitudes, a source with no predicted success, and both stages via the CLI."""

from __future__ import annotations

import io
import math

import numpy as np
import pandas as pd
import pytest

from pipeline.config import load_config
from pipeline.days import all_days, altitude_grid, history_days, source_names
from pipeline.errors import InputError
from pipeline.report import Reporter
from pipeline.stages import indices
from tests.conftest import run_main
from tests.stages.test_fit_stats import write_config, write_trajectories

# the 12-day table of tests/stats/test_stats_indices.py: rows sounding, fc-18, fc-06; then actual
PRED = np.array(
    [
        [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
        [1, 1, 1, 1, 0, 0, 0, 1, 0, 0, 1, 1],
        [1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 1, 1],
    ],
    bool,
)
ACTUAL = np.array([1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 1, 0], bool)
LAT0, LON0 = 39.93, 9.70  # the launch base of write_config


def success_track(alt):
    """Reaches lon 11.0 at 20 km on lat 40: inside the zone at every band altitude."""
    return np.full_like(alt, 40.0), LON0 + (11.0 - LON0) * alt / 20000.0


def failure_track(alt):
    """Drifts north: lat > 40.4 everywhere in 19-21 km."""
    return 40.0 + 0.9 * alt / 20000.0, LON0 + (11.0 - LON0) * alt / 20000.0


def crossing_track(alt):
    """lon 10.5 at 19 km and 11.7 at 20 km: outside at every grid point, inside in between."""
    return np.full_like(alt, 40.0), 10.5 + 1.2 * (alt - 19000.0) / 1000.0


def table_world(cfg, *, missing_fc06_day=None):
    """lat, lon (day, source, altitude) following PRED/ACTUAL on history days; campaign days
    have every prediction succeed and the actual fail (they must not be counted)."""
    days, sources = all_days(cfg), source_names(cfg.schedule)
    alt = altitude_grid(cfg.stats)
    hist = np.isin(days, history_days(cfg))
    outcome = np.zeros((days.size, len(sources)), bool)
    outcome[hist, :3] = PRED.T
    outcome[hist, 3] = ACTUAL
    outcome[~hist, :3] = True
    lat = np.empty((days.size, len(sources), alt.size))
    lon = np.empty_like(lat)
    for d in range(days.size):
        for s in range(len(sources)):
            lat[d, s], lon[d, s] = (success_track if outcome[d, s] else failure_track)(alt)
    lat[0, 3], lon[0, 3] = crossing_track(alt)  # day 0: actual success only between grid points
    if missing_fc06_day is not None:
        lat[missing_fc06_day, 2] = lon[missing_fc06_day, 2] = np.nan
    return lat, lon, alt / 5.0


@pytest.fixture
def cfg(tmp_path):
    path = write_config(
        tmp_path,
        history=("2005-01-01", "2005-01-12"),
        campaign=("2005-02-01", "2005-02-03"),
        step=1000.0,
    )
    return load_config(path)


def test_crossing_track_is_outside_at_every_grid_point():
    alt = np.arange(1000.0, 25001.0, 1000.0)
    lat, lon = crossing_track(alt)
    assert not ((lon >= 10.6) & (lon <= 11.6)).any()


def test_tables_match_hand_counts(cfg, capsys):
    lat, lon, t_h = table_world(cfg, missing_fc06_day=0)
    write_trajectories(cfg, lat, lon, t_h, attrs={"synthetic": 1})
    written = indices.run(cfg, Reporter(0, stream=io.StringIO()))
    assert written == [cfg.out_dir / "indices.csv", cfg.out_dir / "thresholds.csv"]
    table = pd.read_csv(written[0]).set_index("source")
    assert list(table.columns[:8]) == ["n", "tp", "fp", "fn", "tn", "I1", "I2", "accuracy"]
    assert list(table.index) == ["sounding", "fc-18", "fc-06"]
    counts = table[["n", "tp", "fp", "fn", "tn"]].to_numpy().tolist()
    assert counts == [[12, 0, 0, 6, 6], [12, 5, 2, 1, 4], [11, 5, 1, 0, 5]]
    assert table.loc["fc-18", "I1"] == pytest.approx(5 / 7, abs=1e-6)
    assert table.loc["fc-18", "I2"] == pytest.approx(1 / 6, abs=1e-6)
    assert table.loc["fc-06", "I1"] == pytest.approx(5 / 6, abs=1e-6)
    assert table.loc["fc-18", "accuracy_I1"] == pytest.approx(
        math.sqrt(math.log(20) / 14), abs=1e-6
    )
    assert table.loc["fc-18", "accuracy"] == pytest.approx(math.sqrt(math.log(20) / 24), abs=1e-6)
    assert table.loc["sounding", "I2"] == pytest.approx(1.0)
    # no predicted success: I1 is an empty field with the reason beside it
    assert math.isnan(table.loc["sounding", "I1"])
    assert table.loc["sounding", "I1_status"].startswith("undefined (n=0)")
    assert table.loc["fc-18", "I1_status"] == "ok" and (table["synthetic"] == 1).all()
    raw = written[0].read_text().splitlines()[1].split(",")
    assert raw[0] == "sounding" and raw[6] == ""
    thr = pd.read_csv(written[1])
    assert thr["lead_h"].tolist() == [18, 6]
    np.testing.assert_allclose(thr["threshold"], [5 / 7, 5 / 6], atol=1e-6)
    text = capsys.readouterr().out
    assert "Table 1" in text and "Table 2" in text and "SYNTHETIC" in text
    assert "undefined (n=0)" in text and "Forecast data (fc-18)" in text
    assert "71.4%" in text and "-18 h" in text


def test_trajectories_that_left_the_data_are_unknown_not_failures(cfg):
    """Issue 14 item 2: an actual trajectory that left the data at 15 km (day 5, a failure
    track) is unknown and leaves every 2x2 table; a prediction that left the data above
    20.5 km after having been in the zone (fc-18, day 1) is still a success."""
    lat, lon, t_h = table_world(cfg, missing_fc06_day=0)
    alt = altitude_grid(cfg.stats)
    lat[5, 3, alt >= 15000.0] = lon[5, 3, alt >= 15000.0] = np.nan
    lat[1, 1, alt >= 20500.0] = lon[1, 1, alt >= 20500.0] = np.nan
    write_trajectories(cfg, lat, lon, t_h, attrs={"synthetic": 1})
    written = indices.run(cfg, Reporter(-1))
    table = pd.read_csv(written[0]).set_index("source")
    counts = table[["n", "tp", "fp", "fn", "tn"]].to_numpy().tolist()
    assert counts == [[11, 0, 0, 6, 5], [11, 5, 2, 1, 3], [10, 5, 1, 0, 4]]
    assert table["n_unknown"].tolist() == [1, 1, 2]


def test_undefined_threshold_when_a_lead_never_predicts_success(cfg):
    lat, lon, t_h = table_world(cfg)
    hist = np.isin(all_days(cfg), history_days(cfg))
    lat[hist, 2], lon[hist, 2] = failure_track(altitude_grid(cfg.stats))
    write_trajectories(cfg, lat, lon, t_h)
    indices.run(cfg, Reporter(-1))
    thr = pd.read_csv(cfg.out_dir / "thresholds.csv").set_index("lead_h")
    assert math.isnan(thr.loc[6, "threshold"]) and thr.loc[6, "status"].startswith("undefined")
    assert thr.loc[18, "threshold"] == pytest.approx(5 / 7, abs=1e-6)


def test_missing_trajectories_is_an_input_error(cfg):
    with pytest.raises(InputError, match="build-db"):
        indices.run(cfg, Reporter(-1))


def test_both_stages_via_cli(cfg):
    path = str(cfg.path)
    missing = run_main("indices", "--config", path)
    assert missing.returncode == 2 and "build-db" in missing.stderr
    lat, lon, t_h = table_world(cfg)
    write_trajectories(cfg, lat, lon, t_h)
    for command in ("fit-stats", "indices"):
        done = run_main(command, "--config", path)
        assert done.returncode == 0, done.stderr
    assert "Table 1" in done.stdout and "Sounding data" in done.stdout
    for name in ("error_stats.nc", "indices.csv", "thresholds.csv", "manifest.json"):
        assert (cfg.out_dir / name).exists()
    table = pd.read_csv(cfg.out_dir / "indices.csv").set_index("source")
    assert table.loc["fc-06", "tp"] == 6 and table.loc["fc-06", "fp"] == 1
