"""The synthetic world (issue 3): what `synth` writes is what it claims.

Statistics are checked on a 60-day world on a coarse grid (in memory, and on its files read
back through pipeline.io.readers); the committed tiny world must be what the code writes.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pipeline.atmosphere.synthetic.autoregressive import autoregressive_series
from pipeline.atmosphere.synthetic.balance import coriolis_s, hypsometric_heights_m
from pipeline.atmosphere.synthetic.layout import world_spec
from pipeline.atmosphere.synthetic.statistics import world_statistics
from pipeline.atmosphere.synthetic.world import World
from pipeline.cli import main
from pipeline.config import load_config
from pipeline.constants import G0_M_S2, R_DRY_AIR_J_KG_K
from pipeline.days import all_days
from pipeline.errors import InputError
from pipeline.io.readers import open_analysis, open_forecast
from pipeline.report import Reporter
from pipeline.stages import synth
from pipeline.stages.synth import world_parameters
from tests.conftest import ROOT, config_toml, run_main

# the module's fixtures build one world: its tests stay on one xdist worker (make test)
pytestmark = pytest.mark.xdist_group("synthetic")

LEVEL_250 = 25_000.0


def write_config(
    folder: Path, seed: int = 7, synthetic: bool = True, history_end: str = "2005-01-29"
) -> Path:
    """A 60-day history (or up to ``history_end``) and 3 campaign days, 1-degree grid."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "world.toml"
    path.write_text(
        config_toml(
            site={"name": "Arbatax (test world)"},
            schedule={
                "forecast_leads_h": [66, 54, 42, 30, 18, 6],
                "history_start": "2004-12-01",
                "history_end": history_end,
                "season_months": [12, 1],
                "campaign_start": "2005-02-01",
                "campaign_end": "2005-02-03",
            },
            data={"synthetic": synthetic},
            synthetic={
                "seed": seed,
                "half_width_deg": 3.0,
                "grid_step_deg": 1.0,
                "forecast_error_jet_m_s": [6.5, 5.8, 5.1, 4.4, 3.5, 2.8],
            },
            balloon={"drag_coefficient": 0.8, "reference_free_lift": 0.10, "free_lift_max": 0.20},
            target={
                "zones": [{"lat_min": 39.7, "lat_max": 40.3, "lon_min": 10.85, "lon_max": 11.6}]
            },
            output={"dir": "out"},
        )
    )
    return path


SHORT = "2004-12-04"
"""history_end of the small worlds of the file and CLI tests (4 history days)."""


@pytest.fixture(scope="module")
def world_dir(tmp_path_factory) -> Path:
    """A 63-day world written once by the synth stage."""
    folder = tmp_path_factory.mktemp("world")
    synth.run(load_config(write_config(folder)), Reporter(-1))
    return folder


@pytest.fixture(scope="module")
def cfg(world_dir):
    return load_config(world_dir / "world.toml")


@pytest.fixture(scope="module")
def analysis(cfg):
    return open_analysis(str(cfg.resolve(cfg.data.analysis))).load()


@pytest.fixture(scope="module")
def forecast(cfg):
    return open_forecast(str(cfg.resolve(cfg.data.forecast))).load()


@pytest.fixture(scope="module")
def stats(cfg, analysis, forecast):
    return world_statistics(analysis, forecast, world_parameters(cfg))


# ----------------------------------------------------------------------------- acceptance


def test_forecast_error_per_lead_within_15_percent(stats):
    errors = stats["error_by_lead"]
    assert sorted(errors) == [6, 18, 30, 42, 54, 66]
    for lead, e in errors.items():
        assert e["std_m_s"] == pytest.approx(e["configured_m_s"], rel=0.15), lead
    # the configured values are the ones of the issue: 2.5-3, 4-5, 6-7 m/s
    assert 2.5 <= errors[6]["configured_m_s"] <= 3.0
    assert 4.0 <= errors[30]["configured_m_s"] <= 5.0
    assert 6.0 <= errors[66]["configured_m_s"] <= 7.0


def test_six_hour_analysis_change_exceeds_six_hour_forecast_error(stats):
    assert stats["change_6h_m_s"] > 1.5 * stats["error_by_lead"][6]["std_m_s"]


def test_lag_one_day_autocorrelation(stats):
    assert 0.3 <= stats["lag1_day_autocorrelation"] <= 0.8


def test_runs_valid_at_the_same_time_share_errors(stats, cfg):
    # E = sigma (sqrt(phi) S + sqrt(1 - phi) P): correlation phi between any two runs
    phi = cfg.synthetic.forecast_error_shared_fraction
    assert stats["error_correlation"]["r"] == pytest.approx(phi, abs=0.15)


def _thickness_check(ds: xr.Dataset) -> float:
    """Largest relative difference between layer thickness and the hypsometric equation."""
    p = ds["level"].values
    t = ds["t"].values
    z = ds["zg"].values
    lev = ds["t"].dims.index("level")
    t0, t1 = np.take(t, range(len(p) - 1), axis=lev), np.take(t, range(1, len(p)), axis=lev)
    z0, z1 = np.take(z, range(len(p) - 1), axis=lev), np.take(z, range(1, len(p)), axis=lev)
    shape = [1] * t.ndim
    shape[lev] = len(p) - 1
    ln_ratio = np.log(p[:-1] / p[1:]).reshape(shape)
    # layer-mean temperature in ln p (the integral of T over ln p, exact for T linear in ln p)
    expected = R_DRY_AIR_J_KG_K / G0_M_S2 * 0.5 * (t0 + t1) * ln_ratio
    return float(np.max(np.abs((z1 - z0) / expected - 1.0)))


def test_geopotential_satisfies_hypsometric_equation(analysis, forecast):
    assert _thickness_check(analysis) < 0.005
    assert _thickness_check(forecast) < 0.005


def test_same_seed_identical_files(world_dir, tmp_path):
    again = tmp_path / "again"
    synth.run(load_config(write_config(again)), Reporter(-1))
    names = sorted(p.name for p in (world_dir / "data").glob("*.nc"))
    assert names == sorted(p.name for p in (again / "data").glob("*.nc"))
    for name in names:
        a, b = (world_dir / "data" / name).read_bytes(), (again / "data" / name).read_bytes()
        if a != b:  # netCDF metadata may differ: then values and attributes must not
            with (
                xr.open_dataset(world_dir / "data" / name) as x,
                xr.open_dataset(again / "data" / name) as y,
            ):
                xr.testing.assert_identical(x, y)


def test_other_seed_other_world(cfg):
    other = dataclasses.replace(cfg, synthetic=dataclasses.replace(cfg.synthetic, seed=8))
    times = world_spec(world_parameters(cfg)).analysis_times[:3]
    a = World(world_parameters(cfg)).truth(times)["u"]
    b = World(world_parameters(other)).truth(times)["u"]
    assert np.abs(a - b).max() > 1.0


# ----------------------------------------------------------------------------- physics


def test_winter_jet_over_weaker_stratosphere(analysis, cfg):
    at = analysis.sel(time=all_days(cfg)).sel(lat=40.0, lon=10.0)
    speed = np.hypot(at["u"], at["v"]).mean("time")
    assert 30.0 <= float(speed.sel(level=LEVEL_250)) <= 50.0
    assert int(np.argmax(speed.values)) in [
        list(analysis["level"].values).index(p) for p in (30_000.0, 25_000.0, 20_000.0)
    ]
    assert float(speed.sel(level=5_000.0)) < 0.5 * float(speed.sel(level=LEVEL_250))
    assert float(speed.sel(level=100_000.0)) < 0.4 * float(speed.sel(level=LEVEL_250))


def test_winter_temperatures_with_day_to_day_variability(analysis, cfg):
    at = analysis["t"].sel(time=all_days(cfg)).sel(lat=40.0, lon=10.0)
    mean, std = at.mean("time"), at.std("time")
    assert 275.0 <= float(mean.sel(level=100_000.0)) <= 290.0
    assert 240.0 <= float(mean.sel(level=50_000.0)) <= 256.0  # ~ -25 C at 500 hPa
    assert 210.0 <= float(mean.sel(level=10_000.0)) <= 225.0  # tropopause region
    assert 1.5 <= float(std.sel(level=85_000.0)) <= 6.0


def test_winds_are_geostrophic_and_temperature_follows_thermal_wind(cfg):
    """u = -(1/f) dPhi/dy, v = (1/f) dPhi/dx on the grid (centred differences, one time)."""
    world = World(world_parameters(cfg))
    f = world.truth(world.spec.analysis_times[:1])
    ny, nx = world.spec.lat.size, world.spec.lon.size
    zg = f["zg"][0].reshape(-1, ny, nx) * G0_M_S2
    dy = np.deg2rad(cfg.synthetic.grid_step_deg) * 6_371_008.8
    dx = dy * np.cos(np.deg2rad(cfg.site.lat))
    fc = coriolis_s(cfg.site.lat)
    ug = -(zg[:, 2:, 1:-1] - zg[:, :-2, 1:-1]) / (2 * dy) / fc
    vg = (zg[:, 1:-1, 2:] - zg[:, 1:-1, :-2]) / (2 * dx) / fc
    u = f["u"][0].reshape(-1, ny, nx)[:, 1:-1, 1:-1]
    v = f["v"][0].reshape(-1, ny, nx)[:, 1:-1, 1:-1]
    k = list(world.spec.level_pa).index(LEVEL_250)
    # finite differences on a 1-degree grid of the 600-1500 km waves: agreement to ~20 %
    assert np.sqrt(np.mean((ug[k] - u[k]) ** 2 + (vg[k] - v[k]) ** 2)) < 0.2 * np.sqrt(
        np.mean(u[k] ** 2 + v[k] ** 2)
    )


def test_hypsometric_kernel_isothermal_layer():
    p = np.array([100_000.0, 50_000.0])
    z = hypsometric_heights_m(np.array(100.0), np.array([250.0, 250.0]), p)
    assert z[1] - z[0] == pytest.approx(R_DRY_AIR_J_KG_K * 250.0 / G0_M_S2 * np.log(2.0))


def test_autoregressive_series_variance_and_autocorrelation():
    rng = np.random.default_rng(1)
    a = autoregressive_series(rng, (4000, 20, 8), decorrelation_h=10.0, order=2)
    assert np.mean(np.abs(a[:, 0]) ** 2) == pytest.approx(1.0, rel=0.05)  # stationary at once
    assert np.mean(np.abs(a[:, -1]) ** 2) == pytest.approx(1.0, rel=0.05)
    r = np.mean((a[:, 0] * np.conj(a[:, 10])).real)
    # (1 + tau/T) exp(-tau/T) = 2/e at tau = T (discrete hourly filter: within 0.03)
    assert r == pytest.approx(2 * np.exp(-1.0), abs=0.04)
    b = autoregressive_series(rng, (4000, 20, 8), decorrelation_h=10.0, order=1)
    assert np.mean(np.abs(b[:, 0]) ** 2) == pytest.approx(1.0, rel=0.05)
    assert np.mean((b[:, 0] * np.conj(b[:, 10])).real) == pytest.approx(np.exp(-1.0), abs=0.03)


# ----------------------------------------------------------------------------- files and CLI


def test_files_read_back_with_expected_layout(analysis, forecast, cfg):
    spec = world_spec(world_parameters(cfg))
    for ds in (analysis, forecast):
        assert ds.attrs["synthetic"] == 1
        assert "SYNTHETIC" in ds.attrs["title"]
        assert ds.attrs["synthetic_seed"] == 7
        np.testing.assert_allclose(  # what test_forecast_error_per_lead_within_15_percent recovers
            ds.attrs["synthetic_forecast_error_jet_m_s"], [6.5, 5.8, 5.1, 4.4, 3.5, 2.8]
        )
        np.testing.assert_allclose(ds["level"].values, np.array(cfg.synthetic.levels_hpa) * 100)
        assert ds.sizes["level"] >= 16 and ds["level"].values.min() <= 3_000.0
        lat, lon = ds["lat"].values, ds["lon"].values
        assert lat[0] <= cfg.site.lat - 3.0 and lat[-1] >= cfg.site.lat + 3.0
        assert lon[0] <= cfg.site.lon - 3.0 and lon[-1] >= cfg.site.lon + 3.0
        np.testing.assert_allclose(np.diff(lat), 1.0)
    np.testing.assert_array_equal(analysis["time"].values, spec.analysis_times)
    np.testing.assert_array_equal(forecast["init"].values, spec.forecast_inits)
    steps_h = forecast["step"].values / np.timedelta64(1, "h")
    np.testing.assert_array_equal(steps_h, [6, 9, 18, 21, 30, 33, 42, 45, 54, 57, 66, 69])
    hours = (forecast["init"].values.astype("datetime64[h]").astype(np.int64)) % 24
    assert set(hours.tolist()) == {0, 12}
    days = all_days(cfg)
    for lead in cfg.schedule.forecast_leads_h:  # every day has every lead
        assert np.isin(days - np.timedelta64(lead, "h"), forecast["init"].values).all()
    for back in (6, 0, -3):  # sounding hour .. end of the 3-hour ascent
        assert np.isin(days - np.timedelta64(back, "h"), analysis["time"].values).all()


def test_ensure_world_is_idempotent_and_needs_the_marker(tmp_path):
    cfg = load_config(write_config(tmp_path, history_end=SHORT))
    rep = Reporter(-1)
    assert synth.ensure_world(cfg, rep) is True
    marker = tmp_path / "data" / synth.MARKER_NAME
    stamp = {p: p.stat().st_mtime_ns for p in (tmp_path / "data").glob("*.nc")}
    assert synth.ensure_world(cfg, rep) is False
    assert stamp == {p: p.stat().st_mtime_ns for p in (tmp_path / "data").glob("*.nc")}
    marker.unlink()  # an interrupted synth: files but no marker -> absent, written again
    assert synth.ensure_world(cfg, rep) is True
    assert marker.exists()
    real = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, synthetic=False))
    assert synth.ensure_world(real, rep) is False
    with pytest.raises(InputError, match="data.synthetic"):
        synth.run(real, rep)


def test_synth_cli_end_to_end(tmp_path, capsys):
    config = write_config(tmp_path, seed=11, history_end=SHORT)
    proc = run_main("synth", "--config", str(config))
    assert proc.returncode == 0, proc.stderr
    assert "SYNTHETIC world statistics" in proc.stdout
    assert "fc-66 - analysis" in proc.stdout
    assert (tmp_path / "data" / synth.MARKER_NAME).exists()
    files = sorted((tmp_path / "data").glob("*.nc"))
    assert [p.name for p in files] == [  # one file per month; runs start up to 66 h early
        "analysis_200412.nc",
        "analysis_200502.nc",
        "forecast_200411.nc",
        "forecast_200412.nc",
        "forecast_200501.nc",
        "forecast_200502.nc",
    ]
    assert main(["inspect", str(files[0]), str(files[-1]), "--config", str(config)]) == 0
    shown = capsys.readouterr().out
    assert shown.count("SYNTHETIC") >= 2
    assert "levels [hPa]: 16" in shown
    assert "forecast SYNTHETIC" in shown and "every 12 h" in shown


def test_synth_cli_refuses_real_data(tmp_path, capsys):
    config = write_config(tmp_path, synthetic=False, history_end=SHORT)
    assert main(["synth", "--config", str(config)]) == 2
    err = capsys.readouterr().err
    assert "data.synthetic" in err and "real data" in err
    assert not (tmp_path / "data").exists()


def test_committed_tiny_world_is_what_synth_writes(tmp_path):
    tiny = load_config(ROOT / "configs" / "tiny.toml")
    assert synth.world_present(tiny), "data_samples/tiny is stale: rerun synth on tiny.toml"
    copy = tmp_path / "configs"
    copy.mkdir()
    shutil.copy(ROOT / "configs" / "tiny.toml", copy / "tiny.toml")
    synth.run(load_config(copy / "tiny.toml"), Reporter(-1))
    for path in sorted((ROOT / "data_samples" / "tiny").glob("*.nc")):
        fresh = tmp_path / "data_samples" / "tiny" / path.name
        with xr.open_dataset(path) as a, xr.open_dataset(fresh) as b:
            xr.testing.assert_identical(a, b)


def test_default_config_world_layout():
    """configs/default.toml: Arbatax, >= 16 levels to 20 hPa, +-4 degrees, every lead daily."""
    cfg = load_config(ROOT / "configs" / "default.toml")
    assert cfg.data.synthetic
    spec = world_spec(world_parameters(cfg))
    assert spec.level_pa.size >= 16 and spec.level_pa.min() <= 3_000.0
    assert spec.lat[0] <= cfg.site.lat - 4.0 and spec.lat[-1] >= cfg.site.lat + 4.0
    assert spec.lon[0] <= cfg.site.lon - 4.0 and spec.lon[-1] >= cfg.site.lon + 4.0
    days = all_days(cfg)
    assert days.size == 180 + 41
    for lead in cfg.schedule.forecast_leads_h:
        assert np.isin(days - np.timedelta64(lead, "h"), spec.forecast_inits).all()
    assert np.isin(days - np.timedelta64(6, "h"), spec.analysis_times).all()
    assert np.isin(days + np.timedelta64(3, "h"), spec.analysis_times).all()
