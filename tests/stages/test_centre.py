"""One ellipse centre everywhere (issue 14 item 4): ``[stats] centre`` sets the centre of
P_good, f_opt, the recordings' ellipses, the campaign coverage and verify-sounding alike, and
fit-stats writes why (the out-of-sample coverage of both centres) into its attributes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from pipeline.config import load_config
from pipeline.constants import R_EARTH_M
from pipeline.io.products import read_decisions, read_error_stats
from pipeline.recording.day.flight import ellipse_rings
from pipeline.report import Reporter
from pipeline.stages import fit_stats, record
from pipeline.stages import verify_sounding as vs
from pipeline.stats.calibration import coverage_error
from pipeline.stats.velocity import east_radius_m
from tests.recording.test_recording import DAYS, write_outputs
from tests.stages.test_fit_stats import offset_world, write_config, write_trajectories
from tests.verification.test_verify_sounding import _cfg, _drift_sounding, _rep, _write_stats


def test_coverage_error_pools_sources_and_altitudes():
    levels = np.array([0.5, 0.9])
    frac = np.array(  # (centre, source, altitude, level)
        [
            [[[0.4, 0.8], [0.6, 1.0]], [[0.5, 0.9], [0.5, 0.9]]],
            [[[0.5, 0.9], [0.5, 0.9]], [[0.5, 0.9], [0.0, 0.0]]],
        ]
    )
    tested = np.array([[10, 30], [20, 0]])
    err = coverage_error(frac, tested, levels, np.array([True, True]))
    # centre 0 pooled: (4 + 18 + 10) / 60 = 0.5333, (8 + 30 + 18) / 60 = 0.9333
    np.testing.assert_allclose(err, [(0.5333333 - 0.5 + 0.9333333 - 0.9) / 2, 0.0], atol=1e-6)
    only_low = coverage_error(frac, tested, levels, np.array([True, False]))
    np.testing.assert_allclose(only_low, [1 / 30, 0.0], atol=1e-12)  # (0.4667, 0.8667)


def test_fit_stats_writes_the_centre_and_why(tmp_path):
    """Biased forecasts (actual = prediction + 4 m/s + noise): the bias-corrected ellipses
    cover much closer to nominal out of sample than the prediction-centred ones (east errors
    only, so neither is exactly nominal: k(p) is the 2-D factor); attrs say so."""
    cfg = load_config(write_config(tmp_path))
    lat, lon, t_h, _ = offset_world(cfg, "east")
    bias = np.rad2deg(4.0 * t_h / east_radius_m(lat[:, :3]))
    lon[:, :3] -= bias  # every prediction 4 m/s too slow eastward
    write_trajectories(cfg, lat, lon, t_h)
    ds = xr.open_dataset(fit_stats.run(cfg, Reporter(-1))[0])
    a = ds.attrs
    assert a["centre"] == "bias_corrected"
    assert a["centre_coverage_error_prediction"] > a["centre_coverage_error_bias_corrected"] + 0.1
    assert "closer to nominal: bias_corrected" in a["centre_reason"]
    assert "default is bias_corrected" in a["centre_reason"]
    assert "bias_corrected" in ds["coverage_campaign"].attrs["comment"]


@pytest.mark.parametrize("centre", ["bias_corrected", "prediction"])
def test_day_recording_ellipses_use_the_configured_centre(tmp_path, centre):
    """The ellipse drawn for a lead is centred where P_good centres its Gaussian: the
    prediction shifted by mean_e t_h / R (bias_corrected) or the prediction itself."""
    cfg = load_config(write_outputs(tmp_path))
    cfg = dataclasses.replace(cfg, stats=dataclasses.replace(cfg.stats, centre=centre))
    out = cfg.out_dir
    with xr.open_dataset(out / "error_stats.nc") as st:
        st = st.load()
    st["mean_east"][:] = 1.5  # m/s
    st.to_netcdf(out / "error_stats.nc")
    decisions = read_decisions(out / "decisions.csv")
    stats = read_error_stats(out / "error_stats.nc", record.lead_sources(decisions))
    with xr.open_dataset(out / "optimize.nc") as opt:
        data = record.day_data(cfg, DAYS[0], decisions, opt, stats)
    rings, ring_alt = ellipse_rings(data)
    i = int(np.argmin(np.abs(data.altitude_m - ring_alt[2][0])))
    ring = rings[2][0]  # fc-06, first ring altitude: (n, 2) lat, lon
    centre_lon = 0.5 * (ring[:, 1].max() + ring[:, 1].min())
    lat_p, lon_p, t_h = data.lat_pred_deg[2, i], data.lon_pred_deg[2, i], data.t_h_s[2, i]
    shift = np.rad2deg(1.5 * t_h / (R_EARTH_M * np.cos(np.radians(lat_p))))
    want = lon_p + (shift if centre == "bias_corrected" else 0.0)
    assert centre_lon == pytest.approx(want, abs=1e-6)


@pytest.mark.parametrize(("centre", "inside"), [("bias_corrected", True), ("prediction", False)])
def test_verify_sounding_ellipse_centre(tmp_path, centre, inside):
    """A track 1 m/s faster than its winds, statistics with mean e_east 1 m/s and std 0.2:
    centred on the bias-corrected prediction the real balloon is inside at every altitude,
    centred on the prediction it is 5 sigma off (outside)."""
    path = _drift_sounding(tmp_path / "drift.cdf", u_obs=6.0, v=-3.0)
    out = tmp_path / "out"
    _write_stats(out, std_low=0.2, std_high=0.2)
    with xr.open_dataset(out / "error_stats.nc") as st:
        st = st.load()
    st["mean_east"][:] = 1.0
    st.to_netcdf(out / "error_stats.nc")
    cfg = _cfg(out)
    cfg = dataclasses.replace(cfg, stats=dataclasses.replace(cfg.stats, centre=centre))
    vs.run(cfg, _rep(), sounding=str(path), wind="sounding")
    tab = pd.read_csv(out / "verify" / "drift.csv")
    assert (tab["inside_ellipse"] == inside).all()
