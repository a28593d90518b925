"""One reader per stage output (issue 14 item 6): one message for a missing upstream file,
one truth table for "synthetic", no statistics silently replaced."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from pipeline.config import load_config
from pipeline.errors import DataError, InputError
from pipeline.io.products import is_synthetic, synthetic_flag
from pipeline.report import Reporter
from pipeline.stages import decide, fit_stats, indices, optimize, record
from tests.conftest import write_config
from tests.verification.test_verify_sounding import _cfg, _drift_sounding, _rep, _write_stats


@pytest.mark.parametrize(
    ("stage", "missing", "writer"),
    [
        (fit_stats, "trajectories.nc", "build-db"),
        (indices, "trajectories.nc", "build-db"),
        (optimize, "error_stats.nc", "fit-stats"),
        (decide, "decisions.csv", "optimize"),
        (record, "decisions.csv", "optimize"),
    ],
)
def test_one_message_for_a_missing_upstream_file(tmp_path, stage, missing, writer):
    cfg = load_config(write_config(tmp_path / "c.toml"))
    with pytest.raises(InputError) as err:
        stage.run(cfg, Reporter(-1))
    path = cfg.out_dir / missing
    assert str(err.value) == f"{path}: not found; run `balloon-pipeline {writer}` first"


def test_one_truth_table_for_synthetic(tmp_path):
    for value in ("1", "true", " Yes ", "synthetic", 1, np.int8(1), b"1", 1.0, [0, 1]):
        assert synthetic_flag(value), value
    for value in ("0", "false", "", "no", "None", 0, np.int8(0), b"0", np.nan, 0.0):
        assert not synthetic_flag(value), value
    cfg = load_config(write_config(tmp_path / "c.toml", data={"synthetic": False}))
    assert not is_synthetic(cfg, {"synthetic": 0}, {})
    assert is_synthetic(cfg, {}, xr.Dataset(attrs={"synthetic": "true"}))
    real_cfg_synthetic = load_config(write_config(tmp_path / "d.toml", data={"synthetic": True}))
    assert is_synthetic(real_cfg_synthetic)


def test_statistics_without_means_are_an_error_not_zeros(tmp_path):
    """verify-sounding used to put zero means where error_stats.nc had none."""
    path = _drift_sounding(tmp_path / "drift.cdf", u_obs=6.0, v=-3.0)
    out = tmp_path / "out"
    _write_stats(out, std_low=0.2, std_high=0.2)
    with xr.open_dataset(out / "error_stats.nc") as st:
        st = st.load()
    st.drop_vars(["mean_east"]).to_netcdf(out / "error_stats.nc")
    with pytest.raises(DataError, match="error_stats.nc: missing variable"):
        from pipeline.stages import verify_sounding

        verify_sounding.run(_cfg(out), _rep(), sounding=str(path), wind="sounding")


def test_recordings_show_a_no_data_update(tmp_path):
    """Issue 14 item 1: a no-data update (no P_opt, its trajectory not flown) is recorded as
    such in the day and campaign decision logs, not as a stop."""
    from pipeline.recording.common import recording_content
    from tests.recording.test_recording import DAYS, write_outputs

    cfg = load_config(write_outputs(tmp_path))
    out = cfg.out_dir
    dec = pd.read_csv(out / "decisions.csv", dtype={"reason": object})
    first = (dec["day"].str.startswith(DAYS[0].isoformat())) & (dec["lead_h"] == 30)
    dec.loc[first, ["p_opt", "decision", "reason"]] = [np.nan, "no-data", "forecast init x missing"]
    dec.to_csv(out / "decisions.csv", index=False)
    with xr.open_dataset(out / "optimize.nc") as opt:
        opt = opt.load()
    opt["lat_pred"][0, 0] = np.nan
    opt["lon_pred"][0, 0] = np.nan
    opt.to_netcdf(out / "optimize.nc")
    paths = record.run(cfg, Reporter(-1))
    day, campaign = (
        " ".join(" ".join(map(str, rows)) for rows in recording_content(path).values())
        for path in (paths[0], paths[-1])
    )
    assert "| fc-30 | 01-13 18:00 | yes | - | 0.600 | **NO-DATA** |" in day
    assert "forecast init x missing" in day
    assert "fc-30: no-data  P_opt=-" in campaign and "(forecast init x missing)" in campaign


@pytest.mark.parametrize("order", ["sorted", "reversed"])
def test_trajectories_come_in_day_order(tmp_path, order):
    """open_trajectories gives the days in order, each with its own trajectories, whether the
    file holds them in order (read as they are) or not (sorted)."""
    from pipeline.io.products import open_trajectories

    cfg = load_config(write_config(tmp_path / "c.toml"))
    days = np.array(["2005-01-01T06", "2005-01-02T06", "2005-01-03T06"], dtype="datetime64[ns]")
    lat = 40.0 + np.arange(3)[:, None, None] + np.zeros((3, 2, 4))  # day k at 40 + k deg
    pick = slice(None) if order == "sorted" else slice(None, None, -1)
    ds = xr.Dataset(
        {
            "lat": (("day", "source", "altitude"), lat[pick]),
            "lon": (("day", "source", "altitude"), lat[pick] - 30.0),
            "t_h": ("altitude", np.array([0.0, 100.0, 200.0, 300.0])),
        },
        coords={"day": days[pick], "source": ["fc-06", "actual"], "altitude": [0.0, 1, 2, 3]},
    )
    cfg.out_dir.mkdir(parents=True, exist_ok=True)
    ds.to_netcdf(cfg.out_dir / "trajectories.nc")
    db = open_trajectories(cfg)
    np.testing.assert_array_equal(db.day, days)
    np.testing.assert_array_equal(db.lat_deg[:, 0, 0], [40.0, 41.0, 42.0])
    np.testing.assert_array_equal(db.lon_deg[:, 1, 3], [10.0, 11.0, 12.0])
    assert db.t_h_s.shape == (3, 2, 4) and db.t_h_s[2, 1, 3] == 300.0
