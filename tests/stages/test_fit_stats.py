"""`fit-stats` and its kernels (Morani et al. 2009, Sec. II.B): a world where each forecast is
the analysis plus a uniform wind offset per day gives e = -offset exactly, so the fitted std is
the sample std of the offsets; normality tests against scipy; out-of-sample ellipse coverage."""

from __future__ import annotations

import io
import warnings

import numpy as np
import pytest
import scipy.stats as st
import xarray as xr

from pipeline.config import load_config
from pipeline.constants import R_EARTH_M
from pipeline.days import all_days, altitude_grid, campaign_days, history_days, source_names
from pipeline.errors import InputError
from pipeline.report import Reporter
from pipeline.stages import fit_stats
from pipeline.stats.calibration import block_folds, coverage_cross_validated
from pipeline.stats.gaussian import fit_gaussian, normality_tests
from pipeline.stats.velocity import east_radius_m
from tests.conftest import run_main
from tests.conftest import write_config as write_test_config

LAT0, LON0 = 39.93, 9.70
OFFSET_STD_M_S = {"sounding": 2.0, "fc-18": 3.0, "fc-06": 1.5}

ZONE = {"lat_min": 39.6, "lat_max": 40.4, "lon_min": 10.6, "lon_max": 11.6}


def write_config(
    tmp_path,
    *,
    history=("2005-01-01", "2005-02-19"),
    campaign=("2005-03-01", "2005-03-05"),
    zones=(ZONE,),
    step=250.0,
):
    """A tiny pipeline config in tmp_path (leads 18 and 6 h, output in tmp_path/out)."""
    return write_test_config(
        tmp_path / "config.toml",
        site={"lat": LAT0, "lon": LON0},
        schedule={
            "forecast_leads_h": [18, 6],
            "history_start": history[0],
            "history_end": history[1],
            "campaign_start": campaign[0],
            "campaign_end": campaign[1],
        },
        data={"synthetic": False},
        target={"zones": list(zones)},
        stats={"altitude_step_m": step, "altitude_top_m": 25000.0, "delta": 0.1, "min_count": 5},
        output={"dir": "out"},
    )


def write_trajectories(cfg, lat, lon, t_h, *, days=None, sources=None, attrs=None):
    """OUT/trajectories.nc as DESIGN 4.4 (t_h 1-D over altitude or 3-D like lat)."""
    days = all_days(cfg) if days is None else days
    sources = source_names(cfg.schedule) if sources is None else sources
    alt = altitude_grid(cfg.stats)
    dims = ("day", "source", "altitude")
    t_dims = dims if np.ndim(t_h) == 3 else ("altitude",)
    ds = xr.Dataset(
        {
            "lat": (dims, lat, {"units": "degrees_north"}),
            "lon": (dims, lon, {"units": "degrees_east"}),
            "t_h": (t_dims, t_h, {"units": "s"}),
        },
        coords={"day": days, "source": sources, "altitude": ("altitude", alt, {"units": "m"})},
        attrs=attrs or {},
    )
    cfg.out_dir.mkdir(parents=True, exist_ok=True)
    path = cfg.out_dir / "trajectories.nc"
    ds.to_netcdf(path)
    return path


def offset_world(cfg, component: str, seed: int = 1):
    """Uniform winds: actual (U_d, V_d) per day, each source = actual + offset per day.

    Returns lat, lon (day, source, altitude), t_h (altitude,) and the offsets (day, source).
    East world: V = 0, lat fixed. North world: U = 10 m/s for every source, lon identical.
    Campaign days get offsets of 50 m/s, which must not enter the fit.
    """
    rng = np.random.default_rng(seed)
    days, sources = all_days(cfg), source_names(cfg.schedule)
    alt = altitude_grid(cfg.stats)
    t_h = alt / 5.0  # a 5 m/s climb
    offsets = np.zeros((days.size, len(sources)))
    for j, s in enumerate(sources[:-1]):
        offsets[:, j] = rng.normal(0.0, OFFSET_STD_M_S[s], days.size)
    offsets[np.isin(days, campaign_days(cfg)), :-1] = 50.0
    base = 20.0 + rng.normal(0.0, 5.0, days.size)[:, None]
    wind = (base + offsets)[..., None]  # (day, source, 1)
    t = t_h[None, None, :]
    if component == "east":
        lat = np.full(wind.shape[:2] + t_h.shape, LAT0)
        lon = LON0 + np.rad2deg(wind * t / east_radius_m(LAT0))
    else:
        lat = LAT0 + np.rad2deg(wind * t / R_EARTH_M)
        lon = np.broadcast_to(LON0 + np.rad2deg(10.0 * t / east_radius_m(LAT0)), lat.shape)
    return lat, np.array(lon), t_h, offsets


def quiet():
    return Reporter(0, stream=io.StringIO())


# ----------------------------------------------------------------------------- kernels


def test_fit_matches_numpy_nan_aware():
    rng = np.random.default_rng(3)
    x = rng.normal(2.0, 3.0, (50, 4, 6))
    x[rng.random(x.shape) < 0.2] = np.nan
    x[:, 0, 0] = np.nan
    x[1:, 1, 1] = np.nan
    fit = fit_gaussian(x)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        np.testing.assert_allclose(fit.mean, np.nanmean(x, axis=0), rtol=1e-12)
        np.testing.assert_allclose(fit.std, np.nanstd(x, axis=0, ddof=1), rtol=1e-12)
    np.testing.assert_array_equal(fit.n, np.isfinite(x).sum(axis=0))
    assert np.isnan(fit.mean[0, 0]) and np.isnan(fit.std[1, 1]) and fit.mean[1, 1] == x[0, 1, 1]


def test_normality_statistics_match_scipy_and_pvalues_match_monte_carlo():
    rng = np.random.default_rng(7)
    x = np.stack([rng.normal(size=60), rng.exponential(size=60), rng.normal(size=60)], axis=1)
    x[45:, 2] = np.nan  # 45 samples in the last column
    tests = normality_tests(x)
    for c in range(3):
        v = x[np.isfinite(x[:, c]), c]
        z = (v - v.mean()) / v.std(ddof=1)
        assert tests.lilliefors_d[c] == pytest.approx(st.kstest(z, "norm").statistic, rel=1e-12)
        a2 = st.anderson(v, method="interpolate").statistic
        assert tests.anderson_a2_star[c] == pytest.approx(
            a2 * (1 + 0.75 / v.size + 2.25 / v.size**2), rel=1e-12
        )
        mc_ks = st.goodness_of_fit(st.norm, v, statistic="ks", n_mc_samples=3000, rng=c).pvalue
        mc_ad = st.goodness_of_fit(st.norm, v, statistic="ad", n_mc_samples=3000, rng=c).pvalue
        assert tests.lilliefors_p[c] == pytest.approx(mc_ks, abs=0.035)
        assert tests.anderson_p[c] == pytest.approx(mc_ad, abs=0.035)
    assert tests.anderson_p[1] < 0.01 and tests.lilliefors_p[1] < 0.05  # exponential rejected


def test_normality_needs_enough_samples_and_spread():
    x = np.full((20, 3), np.nan)
    x[:4, 0] = [1.0, 2.0, 3.0, 5.0]  # n = 4: neither test
    x[:6, 1] = [1.0, 2.0, 3.0, 5.0, 4.0, 2.5]  # n = 6: Lilliefors only
    x[:, 2] = 1.0  # no spread
    t = normality_tests(x)
    assert np.isnan(t.lilliefors_p[0]) and np.isnan(t.anderson_p[0])
    assert np.isfinite(t.lilliefors_p[1]) and np.isnan(t.anderson_p[1])
    assert np.isnan(t.lilliefors_p[2]) and np.isnan(t.anderson_p[2])


def test_gaussian_rejection_rate_is_nominal_and_fast():
    import time

    x = np.random.default_rng(9).normal(size=(180, 8, 100, 2))
    t0 = time.perf_counter()
    t = normality_tests(x, fit=fit_gaussian(x))
    assert time.perf_counter() - t0 < 2.0
    assert 0.035 < np.mean(t.lilliefors_p < 0.05) < 0.075
    assert 0.035 < np.mean(t.anderson_p < 0.05) < 0.075


def test_cross_validated_coverage_of_gaussian_and_heavy_tailed_errors():
    rng = np.random.default_rng(13)
    n = 3000
    e_east = rng.normal(1.0, 4.0, (n, 2))
    e_north = rng.normal(-0.5, 1.5, (n, 2))
    e_east[:, 1] = 4.0 * rng.standard_t(3, n)  # heavy tails: the 99.73 % ellipse undercovers
    e_north[:, 1] = 1.5 * rng.standard_t(3, n)
    cov = coverage_cross_validated(e_east, e_north, bias_corrected=True)
    np.testing.assert_array_equal(cov.tested, [n, n])
    frac = cov.fraction  # (column, level) with levels 0.5, 0.9, 0.9973
    assert (np.abs(frac[0] - [0.5, 0.9, 0.9973]) < [0.03, 0.018, 0.003]).all(), frac[0]
    assert frac[1, 2] < 0.99
    plain = coverage_cross_validated(e_east, e_north).fraction  # centred on the prediction
    assert plain[0, 1] < frac[0, 1]
    np.testing.assert_array_equal(block_folds(10, 5), [0, 0, 1, 1, 2, 2, 3, 3, 4, 4])


# ----------------------------------------------------------------------------- the stage


@pytest.mark.parametrize("component", ["east", "north"])
def test_uniform_offset_world_recovers_offsets(tmp_path, component):
    cfg = load_config(write_config(tmp_path))
    lat, lon, t_h, offsets = offset_world(cfg, component)
    write_trajectories(cfg, lat, lon, t_h, attrs={"synthetic": 1})
    out = fit_stats.run(cfg, quiet())
    assert out == [cfg.out_dir / "error_stats.nc"]
    ds = xr.open_dataset(out[0])
    other = "north" if component == "east" else "east"
    sources = list(ds["source"].values)
    assert sources == ["sounding", "fc-18", "fc-06"]
    hist = np.isin(ds["day"].values, history_days(cfg))
    assert hist.sum() == 50 and ds.attrs["synthetic"] == 1
    e = ds[f"e_{component}"].values
    # exact up to the rounding of positions near 40 deg (1e-14 deg over 50 s at 250 m)
    np.testing.assert_allclose(
        e, np.broadcast_to(-offsets[:, :3, None], e.shape), rtol=1e-9, atol=1e-9
    )
    np.testing.assert_array_equal(ds[f"e_{other}"].values, 0.0)
    for j, _s in enumerate(sources):
        du = offsets[hist, j]
        np.testing.assert_allclose(ds[f"std_{component}"].values[j], du.std(ddof=1), rtol=1e-6)
        np.testing.assert_allclose(ds[f"mean_{component}"].values[j], -du.mean(), rtol=1e-6)
    np.testing.assert_array_equal(ds["n"].values, 50)
    for name in ("lilliefors_p_east", "anderson_p_north", "coverage", "coverage_campaign"):
        assert name in ds
    assert ds["coverage"].dims == ("centre", "source", "altitude", "level")
    # the campaign offsets (50 m/s) are far outside every history ellipse
    assert (ds["coverage_campaign"].values == 0).all()
    np.testing.assert_array_equal(ds["coverage_campaign_n"].values, 5)
    ds.close()


def test_three_d_t_h_and_nan_above_ceiling(tmp_path, capsys):
    cfg = load_config(write_config(tmp_path))
    lat, lon, t_h, offsets = offset_world(cfg, "east", seed=4)
    t3 = np.broadcast_to(t_h, lat.shape).copy()
    lat[3, -1, -8:] = np.nan  # the actual ascent of day 3 stopped below the top
    lon[3, -1, -8:] = np.nan
    write_trajectories(cfg, lat, lon, t3)
    fit_stats.run(cfg, Reporter(0, stream=io.StringIO()))
    text = capsys.readouterr().out
    with xr.open_dataset(cfg.out_dir / "error_stats.nc") as ds:
        np.testing.assert_array_equal(ds["n"].values[:, -8:], 49)
        np.testing.assert_array_equal(ds["n"].values[:, :-8], 50)
        du = np.delete(offsets[:50, 1], 3)
        assert ds["std_east"].values[1, -1] == pytest.approx(du.std(ddof=1), rel=1e-6)
        assert ds.attrs["synthetic"] == 0
    assert "std_east / std_north" in text and "fc-18" in text and "99.73%" in text
    assert "SYNTHETIC" not in text


def test_missing_or_bad_trajectories(tmp_path):
    cfg = load_config(write_config(tmp_path))
    with pytest.raises(InputError, match="build-db"):
        fit_stats.run(cfg, quiet())
    lat, lon, t_h, _ = offset_world(cfg, "east")
    write_trajectories(cfg, lat, lon, t_h, sources=["sounding", "fc-18", "fc-06", "analysis"])
    with pytest.raises(InputError, match="actual"):
        fit_stats.run(cfg, quiet())


def test_cli_end_to_end(tmp_path):
    path = write_config(tmp_path)
    cfg = load_config(path)
    missing = run_main("fit-stats", "--config", str(path))
    assert missing.returncode == 2
    assert "trajectories.nc" in missing.stderr and "build-db" in missing.stderr
    assert len(missing.stderr.strip().splitlines()) == 1
    lat, lon, t_h, offsets = offset_world(cfg, "east", seed=8)
    write_trajectories(cfg, lat, lon, t_h, attrs={"synthetic": 1})
    done = run_main("fit-stats", "--config", str(path), "--out", str(tmp_path / "o2"))
    assert done.returncode == 2  # --out points elsewhere: no trajectories there
    done = run_main("fit-stats", "--config", str(path))
    assert done.returncode == 0, done.stderr
    assert "SYNTHETIC" in done.stdout and "wrote" in done.stderr
    with xr.open_dataset(cfg.out_dir / "error_stats.nc") as ds:
        assert ds["std_east"].values[2, 40] == pytest.approx(offsets[:50, 2].std(ddof=1), rel=1e-6)
    manifest = (cfg.out_dir / "manifest.json").read_text()
    assert '"fit-stats"' in manifest and "trajectories.nc" in manifest
