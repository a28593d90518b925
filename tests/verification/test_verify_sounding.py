"""verify-sounding: the integrator along a given altitude-time profile, the ARM acceptance
(own winds reproduce the GPS track), Eq. (1) errors and Eq. (12) ellipse coverage through the
stage, the glob summary, the recording, and bad input (exit 2)."""

from __future__ import annotations

import dataclasses
import io
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from pipeline.atmosphere.sounding_field import ProfileField
from pipeline.config import load_config
from pipeline.constants import R_EARTH_M
from pipeline.io.soundings import Profile, Track, great_circle_m, open_sounding, path_length_m
from pipeline.report import Reporter
from pipeline.stages import verify_sounding as vs
from pipeline.verification.sounding import predict_track
from tests.conftest import VERIFY_CSV_COLUMNS
from tests.io.test_soundings import ARM_FILE, write_arm

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "default.toml"
K_9973 = np.sqrt(-2.0 * np.log(1.0 - 0.9973))  # 3.4393


def _cfg(out: Path):
    """The default config writing under ``out``, with gridded data that are not there (the
    soundings alone: the tests do not depend on whether `make run` wrote data/)."""
    cfg = load_config(CONFIG).with_out(out)
    missing = str(out / "no-gridded-data" / "*.nc")
    return dataclasses.replace(
        cfg, data=dataclasses.replace(cfg.data, analysis=missing, forecast=missing)
    )


def _rep() -> Reporter:
    return Reporter(0, stream=io.StringIO())


def _seconds(time) -> np.ndarray:
    return (time - np.datetime64(0, "ns")) / np.timedelta64(1, "s")


# ----------------------------------------------------------------------------- integrator


def _track(t_s, alt_m, lat0=34.0, lon0=-87.0, t0="2025-06-19T05:30"):
    time = np.datetime64(t0, "ns") + (np.asarray(t_s) * 1e9).astype("timedelta64[ns]")
    n = len(t_s)
    return Track(time=time, lat=np.full(n, lat0), lon=np.full(n, lon0), altitude_m=alt_m)


def test_predict_track_linear_shear_and_sphere():
    """u = a z with z = w t gives an east drift a w t^2 / 2 (the midpoint scheme is exact for
    a wind linear in altitude); v = const moves the latitude by v t / R_n exactly."""
    a, w, v = 2e-3, 5.0, -3.0
    z = np.linspace(0.0, 30_000.0, 31)
    prof = Profile(z, 1e5 * np.exp(-z / 7000), a * z, np.full(z.shape, v), 288 - 0.0065 * z)
    t = np.arange(0.0, 5000.0, 1.0)
    lat, lon = predict_track(ProfileField(prof), _track(t, w * t))
    lat_exact = 34.0 + np.rad2deg(v * t / R_EARTH_M)
    np.testing.assert_allclose(lat, lat_exact, rtol=0, atol=1e-10)
    phi = np.deg2rad(lat_exact)
    dlon_dt = a * w * t / (R_EARTH_M * np.cos(phi))  # trapezoid of a smooth integrand
    lon_exact = -87.0 + np.rad2deg(
        np.concatenate([[0], np.cumsum(0.5 * (dlon_dt[1:] + dlon_dt[:-1]))])
    )
    east_err_m = np.deg2rad(lon - lon_exact) * R_EARTH_M * np.cos(phi)
    assert np.abs(east_err_m).max() < 0.05  # of a 125 km drift
    assert a * w * t[-1] ** 2 / 2 == pytest.approx(
        np.deg2rad(lon[-1] + 87.0) * R_EARTH_M * np.cos(np.deg2rad(34.0)), rel=2e-3
    )
    # above the profile's top: NaN from there on (a step is judged at its mid-altitude, so
    # the sample whose step straddles the top is still given)
    lat2, _ = predict_track(ProfileField(prof), _track(t, 7.0 * t))
    top = np.searchsorted(7.0 * t, 30_000.0, side="right")
    assert np.isfinite(lat2[: top + 1]).all() and np.isnan(lat2[top + 1 :]).all()


# ----------------------------------------------------------------------------- acceptance


def test_arm_own_winds_reproduce_gps_track(real_samples):
    """Issue 9 acceptance: the sonde's own winds along its own altitude-time profile land
    within max(1 % of the path flown so far, 0.5 km) of its GPS position at every altitude."""
    s = open_sounding(real_samples / ARM_FILE)
    tr = s.track
    lat, lon = predict_track(ProfileField(s.profile), tr)
    error_m = great_circle_m(lat, lon, tr.lat, tr.lon)
    path_m = path_length_m(tr.lat, tr.lon)
    assert np.isfinite(error_m).all()
    assert np.all(error_m <= np.maximum(0.01 * path_m, 500.0))
    at = {h: int(np.searchsorted(tr.altitude_m, h)) for h in (10_000.0, 20_000.0)}
    z_max = tr.altitude_m[error_m.argmax()]
    i10, i20 = at[10_000.0], at[20_000.0]
    beyond = path_m > 1000.0
    print(
        f"\nARM {s.stem}: max error {error_m.max():.1f} m at {z_max:.0f} m; "
        f"at 10 km {error_m[i10]:.1f} m (path {path_m[i10] / 1e3:.2f} km); "
        f"at 20 km {error_m[i20]:.1f} m (path {path_m[i20] / 1e3:.2f} km); "
        f"total path {path_m[-1] / 1e3:.2f} km; max error/path beyond 1 km of path "
        f"{100 * np.max(error_m[beyond] / path_m[beyond]):.3f} %"
    )
    # far tighter than the bound: the winds and the GPS positions are mutually consistent
    assert error_m.max() < 100.0


def test_stage_on_real_arm(real_samples, tmp_path, capsys):
    written = vs.run(_cfg(tmp_path), _rep(), sounding=str(real_samples / ARM_FILE), wind="sounding")
    csv = tmp_path / "verify" / "bnfsondewnpnM1.b1.20250619.053000.csv"
    assert (
        csv in written
        and (tmp_path / "recordings" / "verify-bnfsondewnpnM1.b1.20250619.053000.rrd") in written
    )
    tab = pd.read_csv(csv)
    for col in VERIFY_CSV_COLUMNS:
        assert col in tab
    assert tab["altitude_m"].iloc[0] == 500.0 and tab["altitude_m"].iloc[-1] == 28250.0
    assert (tab["error_m"] <= np.maximum(0.01 * tab["path_m"], 500.0)).all()
    row = tab[tab["altitude_m"] == 20_000.0].iloc[0]
    assert 40e3 < row["path_m"] < 44e3 and 3000 < row["t_s"] < 4000
    assert "max error 0.05 km over a 54.5 km path" in capsys.readouterr().out


# ----------------------------------------------------------------------------- Eq. 1 and 12


def _drift_sounding(
    path: Path,
    u_obs: float,
    v: float,
    n: int = 1501,
    lat0=34.0,
    lon0=-87.0,
    base_time=1_750_291_200,
    u_profile: float = 5.0,
) -> Path:
    """An ARM-style file whose GPS track drifts exactly with (u_obs, v) on the sphere while its
    reported wind is (u_profile, v): a known velocity error u_obs - u_profile."""
    t = np.arange(n, dtype=float)
    alt = 300.0 + 10.0 * t
    phi0 = np.deg2rad(lat0)
    phi = phi0 + v * t / R_EARTH_M
    lon = lon0 + np.rad2deg(u_obs / v * (np.arcsinh(np.tan(phi)) - np.arcsinh(np.tan(phi0))))
    return write_arm(
        path,
        t,
        np.rad2deg(phi),
        lon,
        alt,
        np.full(n, u_profile),
        np.full(n, v),
        base_time=base_time,
    )


def _write_stats(out: Path, std_low: float, std_high: float, split_m: float = 8000.0):
    alt = np.arange(250.0, 25_001.0, 250.0)
    std = np.where(alt < split_m, std_low, std_high)
    shape = (2, len(alt))
    ds = xr.Dataset(
        {
            "std_east": (("source", "altitude"), np.broadcast_to(std, shape).copy()),
            "std_north": (("source", "altitude"), np.broadcast_to(std, shape).copy()),
            "mean_east": (("source", "altitude"), np.zeros(shape)),
            "mean_north": (("source", "altitude"), np.zeros(shape)),
        },
        coords={"source": ["sounding", "fc-06"], "altitude": alt},
    )
    out.mkdir(parents=True, exist_ok=True)
    ds.to_netcdf(out / "error_stats.nc")


def test_velocity_error_and_ellipse_through_the_stage(tmp_path):
    """Track drifts at u + 1 m/s: e_east = 1 (Eq. 1), e_north = 0; with std 0.2 m/s the real
    position is outside the 3.4393-sigma ellipse (5 sigma), with std 0.5 inside (2 sigma)."""
    path = _drift_sounding(tmp_path / "drift.cdf", u_obs=6.0, v=-3.0)
    _write_stats(tmp_path / "out", std_low=0.2, std_high=0.5)
    vs.run(_cfg(tmp_path / "out"), _rep(), sounding=str(path), wind="sounding")
    tab = pd.read_csv(tmp_path / "out" / "verify" / "drift.csv")
    assert tab["altitude_m"].iloc[0] == 500.0 and tab["altitude_m"].iloc[-1] == 15_250.0
    # positions are float32 as in real ARM files (0.4 m steps): errors within 1 m / t_h
    assert np.all(np.abs(tab["e_east"] - 1.0) * tab["t_s"] < 1.0)
    assert np.all(np.abs(tab["e_north"]) * tab["t_s"] < 1.0)
    assert np.all(np.abs(tab["error_m"] - tab["t_s"]) < 1.0)  # 1 m/s for t_h seconds
    np.testing.assert_allclose(tab["t_s"], (tab["altitude_m"] - 300.0) / 10.0, atol=1e-6)
    # float32 rounding of the 1 Hz fixes lengthens the path a little (zig-zag)
    np.testing.assert_allclose(tab["path_m"], np.hypot(6.0, 3.0) * tab["t_s"], rtol=3e-3)
    low = tab["altitude_m"] < 8000.0
    assert not tab.loc[low, "inside_ellipse"].any() and tab.loc[~low, "inside_ellipse"].all()
    np.testing.assert_allclose(
        tab["ellipse_east_m"], K_9973 * np.where(low, 0.2, 0.5) * tab["t_s"], atol=1e-5
    )


def test_glob_summary_and_skips(tmp_path, capsys, real_samples):
    folder = tmp_path / "in"
    folder.mkdir()
    _drift_sounding(folder / "a.cdf", u_obs=6.0, v=-3.0)
    _drift_sounding(folder / "b.cdf", u_obs=5.0, v=-3.0, base_time=1_750_377_600)
    (folder / "c.cdf").write_bytes((real_samples / "soundings/jan20_sounding.txt").read_bytes())
    _write_stats(tmp_path / "out", std_low=0.2, std_high=0.5)
    rep = _rep()
    written = vs.run(_cfg(tmp_path / "out"), rep, sounding=str(folder / "*.cdf"), wind="sounding")
    assert "c.cdf: wyoming sounding has no positions" in rep.stream.getvalue()
    summary = pd.read_csv(tmp_path / "out" / "verify" / "summary.csv")
    assert tmp_path / "out" / "verify" / "summary.csv" in written
    assert tmp_path / "out" / "verify" / "summary.nc" in written
    # the default config's gridded data are not there: the season has the sounding source
    assert "season summary without analysis" in rep.stream.getvalue()
    summary = summary[summary["source"] == "sounding"]
    assert (summary["n"] == 2).all() and (summary["n_cut"] == 0).all()
    # b (perfect winds) is always inside; a is outside below 8 km, inside above
    low = summary["altitude_m"] < 8000.0
    np.testing.assert_allclose(summary.loc[low, "inside_99.73"], 0.5)
    np.testing.assert_allclose(summary.loc[~low, "inside_99.73"], 1.0)
    # e_east is 1 m/s (a) and 0 (b): bias 0.5, std 1/sqrt(2); position error e t_h
    np.testing.assert_allclose(summary["e_east_bias"], 0.5, atol=0.5 / 20.0)
    np.testing.assert_allclose(summary["e_east_std"], np.sqrt(0.5), atol=0.05)
    t_h = (summary["altitude_m"] - 300.0) / 10.0
    np.testing.assert_allclose(summary["dx_east_bias_m"], 0.5 * t_h, atol=1.0)
    out = capsys.readouterr().out
    assert "season summary over 2 soundings" in out and "inside" not in out.split("\n")[0][:8]


def test_recording_has_tracks_and_ellipses(tmp_path):
    from rerun.chunk import RrdReader

    path = _drift_sounding(tmp_path / "drift.cdf", u_obs=6.0, v=-3.0)
    _write_stats(tmp_path / "out", std_low=0.2, std_high=0.5)
    vs.run(_cfg(tmp_path / "out"), _rep(), sounding=str(path), wind="sounding")
    rrd = tmp_path / "out" / "recordings" / "verify-drift.rrd"
    reader = RrdReader(rrd)
    for entity in (
        "/map/observed",
        "/map/predicted",
        "/map/ellipses",
        "/world/ellipses",
        "/metrics/error_km",
    ):
        chunks = reader.stream().filter(content=entity).to_chunks()
        assert sum(c.num_rows for c in chunks) > 0, entity


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "args, message",
    [
        (["--sounding", "/nonexistent/*.cdf"], "no file matches the glob"),
        (["--sounding", "/nonexistent/x.cdf"], "no such file"),
        (["--sounding", "WYOMING", "--wind", "sounding"], "has no positions"),
        (["--sounding", "WYOMING", "--wind", "sounding", "--lead", "6"], "--lead applies to"),
        (["--sounding", "ARM", "--lead", "7"], "expected one of the configured"),
    ],
)
def test_bad_input_exit_2(cli, tmp_path, real_samples, args, message):
    files = {
        "WYOMING": str(real_samples / "soundings/jan20_sounding.txt"),
        "ARM": str(real_samples / ARM_FILE),
    }
    args = [files.get(a, a) for a in args]
    proc = cli("verify-sounding", "--config", str(CONFIG), "--out", str(tmp_path), *args)
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and proc.stderr.startswith("error: ")
    assert len(proc.stderr.strip().splitlines()) == 1


# ----------------------------------------------------------------------------- gridded


@pytest.mark.parametrize("pack, tol_m", [(False, 0.05), (True, 25.0)])
def test_sounding_equals_uniform_gridded_field(tmp_path, real_samples, pack, tol_m):
    """Issue 9 acceptance: the Wyoming jan20 profile as a wind source gives the same
    trajectory (trajectory.integrate_ascents on the stats grid, as build-db uses it) as the
    same profile written as a horizontally uniform ERA5 file and read back as an
    AnalysisField. Packed int16 quantises u, v (~1e-3 m/s) and z (~0.3 m): hence 25 m."""
    from pipeline.atmosphere.standard import geopotential_altitude_m
    from pipeline.atmosphere.wind_field import AnalysisField
    from pipeline.io.readers import open_analysis
    from pipeline.io.writers import write_era5_analysis
    from pipeline.trajectory import integrate_ascents

    p = open_sounding(real_samples / "soundings/jan20_sounding.txt").profile
    times = np.array(["2007-01-17T00", "2007-01-17T12"], dtype="datetime64[ns]")
    lat = np.arange(30.0, 50.1, 1.0)
    lon = np.arange(-5.0, 25.1, 1.0)
    shape = (len(times), len(p.altitude_m), len(lat), len(lon))

    def column(values):
        return (
            ("time", "level", "lat", "lon"),
            np.broadcast_to(np.asarray(values)[None, :, None, None], shape).astype("f4"),
        )

    ds = xr.Dataset(
        {
            "u": column(p.u),
            "v": column(p.v),
            "t": column(p.temperature_k),
            "zg": column(geopotential_altitude_m(p.altitude_m)),
        },
        coords={"time": times, "level": p.pressure_pa, "lat": lat, "lon": lon},
    )
    write_era5_analysis(ds, tmp_path / "era5.nc", pack=pack)
    gridded = AnalysisField.from_dataset(open_analysis(tmp_path / "era5.nc"), times[0], times[1])

    z = np.arange(500.0, 16_001.0, 250.0)
    t_h = (z - 345.0) / 5.0  # 5 m/s from the lowest level
    launch = (np.datetime64("2007-01-17T06", "ns") - np.datetime64(0, "ns")) / np.timedelta64(
        1, "s"
    )
    args = (np.array([launch]), np.array([40.0]), np.array([9.7]), z, t_h)
    a = integrate_ascents(ProfileField(p), *args, launch_altitude_m=345.0)
    b = integrate_ascents(gridded, *args, launch_altitude_m=345.0)
    assert np.isfinite(a.lat).all() and np.isfinite(b.lat).all()
    drift_m = great_circle_m(40.0, 9.7, a.lat[0, -1], a.lon[0, -1])
    assert drift_m > 50_000.0  # a real test: the jet carries it far
    assert great_circle_m(a.lat, a.lon, b.lat, b.lon).max() < tol_m
