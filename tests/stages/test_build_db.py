"""`build-db` on small analytic worlds written as ERA5/ECMWF files (pipeline.stages.build_db)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pipeline.atmosphere.wind_field import AnalysisField, to_seconds
from pipeline.balloon.ascent import reference_profile
from pipeline.config import load_config
from pipeline.days import altitude_grid
from pipeline.io.writers import write_era5_analysis, write_forecast
from pipeline.report import Reporter
from pipeline.stages import build_db
from pipeline.trajectory import integrate_ascents
from tests.conftest import analysis_world, config_toml, perfect_forecast

# the module's fixtures build one world: its tests stay on one xdist worker (make test)
pytestmark = pytest.mark.xdist_group("build_db")

FIRST_DAY = np.datetime64("2005-01-10", "ns")
N_DAYS = 6
LAT = np.arange(36.0, 44.01, 1.0)
LON = np.arange(5.0, 15.01, 1.0)


def _u(t, z, la, lo):
    jet = 30.0 * np.exp(-(((z - 11000.0) / 4000.0) ** 2))
    return 6.0 + jet * (1 + 0.2 * np.sin(np.radians(la * 30))) + 15.0 * np.sin(t / 40000.0)


def _v(t, z, la, lo):
    return 4.0 * np.cos(np.radians(lo * 40)) + 6.0 * np.cos(t / 30000.0)


def _config_text(
    data_dir: Path, out_dir: Path, history_end: str = "2005-01-13", window: tuple = ()
) -> str:
    return config_toml(
        schedule={
            "forecast_leads_h": [18, 6],
            "history_start": "2005-01-10",
            "history_end": history_end,
            "campaign_start": "2005-01-14",
            "campaign_end": "2005-01-15",
            **({"launch_hours_utc": list(window)} if window else {}),
        },
        data={"analysis": f"{data_dir}/analysis_*.nc", "forecast": f"{data_dir}/forecast_*.nc"},
        stats={"altitude_step_m": 500.0, "altitude_top_m": 25000.0},
        output={"dir": str(out_dir)},
    )


@pytest.fixture(scope="module")
def world(tmp_path_factory) -> Path:
    """Hourly analyses and a perfect forecast (hourly steps 0..27 h, inits 00/12 UTC)."""
    data = tmp_path_factory.mktemp("world")
    times = (
        FIRST_DAY - np.timedelta64(2, "D") + np.arange(24 * (N_DAYS + 3)) * np.timedelta64(1, "h")
    )
    ana = analysis_world(_u, _v, times=times, lat=LAT, lon=LON)
    attrs = {"synthetic": 1}
    write_era5_analysis(
        ana.isel(time=slice(0, 24 * 4)), data / "analysis_a.nc", pack=False, attrs=attrs
    )
    write_era5_analysis(
        ana.isel(time=slice(24 * 4, None)),
        data / "analysis_b.nc",
        naming="new",
        pack=False,
        lon_0_360=True,
        attrs=attrs,
    )
    inits = (
        FIRST_DAY
        - np.timedelta64(1, "D")
        + np.arange(0, 24 * (N_DAYS + 1), 12) * (np.timedelta64(1, "h"))
    )
    fc = perfect_forecast(ana, inits, np.arange(0, 28))
    for i, init in enumerate(inits):
        tag = str(init.astype("datetime64[h]")).replace("-", "").replace("T", "")
        write_forecast(
            fc.isel(init=slice(i, i + 1)),
            data / f"forecast_{tag}.nc",
            pack=False,
            style="cfgrib" if i % 2 else "init_time",
            attrs=attrs,
        )
    return data


def _cfg(tmp_path: Path, data: Path, **kw):
    tmp_path.mkdir(parents=True, exist_ok=True)
    path = tmp_path / "c.toml"
    path.write_text(_config_text(data, tmp_path / "out", **kw))
    return load_config(path)


def _open(cfg) -> xr.Dataset:
    with xr.open_dataset(cfg.out_dir / "trajectories.nc") as ds:
        return ds.load()


def _manifest(cfg) -> dict:
    return json.loads((cfg.out_dir / "manifest.json").read_text())["stages"]["build-db"]


def test_perfect_forecast_equals_actual_and_the_file_contract(tmp_path, world, capsys):
    cfg = _cfg(tmp_path, world)
    paths = build_db.run(cfg, Reporter())
    assert paths[0] == cfg.out_dir / "trajectories.nc"
    ds = _open(cfg)
    assert list(ds["source"].values) == ["sounding", "fc-18", "fc-06", "actual"]
    assert ds.sizes == {"day": N_DAYS, "source": 4, "altitude": 50}
    assert ds["day"].values[0] == FIRST_DAY + np.timedelta64(6, "h")
    for src in ("fc-18", "fc-06"):
        np.testing.assert_allclose(
            ds["lat"].sel(source=src), ds["lat"].sel(source="actual"), rtol=0, atol=1e-6
        )
        np.testing.assert_allclose(
            ds["lon"].sel(source=src), ds["lon"].sel(source="actual"), rtol=0, atol=1e-6
        )
    assert np.isfinite(ds["lon"]).all()
    # the sounding is the analysis 6 h before launch: not the actual trajectory
    gap = np.abs(ds["lon"].sel(source="sounding") - ds["lon"].sel(source="actual")).max()
    assert gap > 0.01
    assert ds["t_h"].dims == ("altitude",) and ds["t_h"].attrs["units"] == "s"
    assert ds["lat"].attrs["units"] == "degrees_north"
    for key in ("Conventions", "history", "source", "config_sha256"):
        assert ds.attrs[key]
    assert ds.attrs["config_sha256"] == cfg.sha256 and ds.attrs["synthetic"] == 1
    out = capsys.readouterr().out
    assert f"{N_DAYS} day(s) in the database" in out and "left the data: none" in out


def test_sounding_is_the_frozen_analysis_6_h_before(tmp_path, world):
    cfg = _cfg(tmp_path, world)
    build_db.run(cfg, Reporter(-1))
    ds = _open(cfg)
    day = ds["day"].values[2]
    alt = altitude_grid(cfg.stats)
    prof = reference_profile(cfg.balloon, alt)
    ana = analysis_world(
        _u,
        _v,
        times=day - np.timedelta64(6, "h") + np.arange(1) * (np.timedelta64(1, "h")),
        lat=LAT,
        lon=LON,
    )
    field = AnalysisField.from_dataset(
        ana, day, day + np.timedelta64(1, "h"), frozen_at=day - np.timedelta64(6, "h")
    )
    tr = integrate_ascents(
        field, [to_seconds(day)], [cfg.site.lat], [cfg.site.lon], alt, prof.t_h_s
    )
    np.testing.assert_allclose(ds["lon"].sel(source="sounding").values[2], tr.lon[0], atol=1e-5)


def test_missing_forecast_skips_that_day_and_lists_it(tmp_path, world):
    data = tmp_path / "world"
    shutil.copytree(world, data)
    (data / "forecast_2005011200.nc").unlink()  # fc-06 of 2005-01-12
    cfg = _cfg(tmp_path, data)
    build_db.run(cfg, Reporter(-1))
    ds = _open(cfg)
    assert ds.sizes["day"] == N_DAYS - 1
    assert np.datetime64("2005-01-12T06", "ns") not in ds["day"].values
    skipped = _manifest(cfg)["skipped"]
    assert list(skipped) == ["2005-01-12"]
    assert "forecast init 2005-01-12T00:00:00 (fc-06) missing" in skipped["2005-01-12"]
    window = _cfg(tmp_path / "window", data, window=(6,))  # a window names the launch hour
    build_db.run(window, Reporter(-1))
    assert list(_manifest(window)["skipped"]) == ["2005-01-12T06"]


def test_rerun_computes_only_new_days(tmp_path, world):
    cfg_short = _cfg(tmp_path, world, history_end="2005-01-11")
    build_db.run(cfg_short, Reporter(-1))
    assert _open(cfg_short).sizes["day"] == 4  # 2 history + 2 campaign days
    cfg = _cfg(tmp_path, world)  # two more history days
    build_db.run(cfg, Reporter(-1))
    entry = _manifest(cfg)
    assert (entry["days_computed"], entry["days_kept"], entry["days_built"]) == (2, 4, N_DAYS)
    merged = _open(cfg)
    fresh_cfg = _cfg(tmp_path / "fresh", world)
    build_db.run(fresh_cfg, Reporter(-1))
    fresh = _open(fresh_cfg)
    np.testing.assert_array_equal(merged["day"].values, fresh["day"].values)
    np.testing.assert_array_equal(merged["lon"].values, fresh["lon"].values)


@pytest.mark.slow
@pytest.mark.xdist_group("dask_cluster")
def test_local_cluster_gives_the_in_process_result(tmp_path, world, monkeypatch, local_cluster):
    monkeypatch.setattr(build_db, "BLOCK_DAYS", 2)  # three tasks over two workers
    cfg = _cfg(tmp_path, world)
    build_db.run(cfg, Reporter(-1))
    local = _open(cfg)
    cfg_d = _cfg(tmp_path / "d", world)
    build_db.run(cfg_d.with_scheduler(local_cluster.scheduler_address), Reporter(-1))
    remote = _open(cfg_d)
    np.testing.assert_array_equal(remote["lat"].values, local["lat"].values)
    np.testing.assert_array_equal(remote["lon"].values, local["lon"].values)
