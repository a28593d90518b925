"""verify-sounding on the gridded wind sources (``--wind analysis``, ``--wind forecast --lead``),
end to end on the tiny synthetic world (configs/tiny.toml, data_samples/tiny/).

The soundings are written as ARM sondewnpn netCDF files (the conventions of the real
bnfsondewnpnM1.b1.20250619.053000.cdf: base_time at midnight, time_offset in seconds since
midnight, float32 GPS lat/lon/alt, pres/tdry/u_wind/v_wind with bit-packed qc_ flags) whose
GPS track is a balloon launched from the site at 06 UTC and carried by the tiny world's
*analysis*: the truth of the synthetic world, so the analysis must reproduce the track and
the forecasts must miss it by more the longer their lead (Morani et al. 2009, Sec. V.A, Eq. 1,
Eq. 12).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
from pathlib import Path

import netCDF4
import numpy as np
import pandas as pd
import pytest
import xarray as xr

from pipeline.atmosphere.wind_field import AnalysisField
from pipeline.config import load_config
from pipeline.constants import R_EARTH_M
from pipeline.errors import DataError, InputError
from pipeline.io.readers import open_analysis
from pipeline.io.soundings import great_circle_m, open_sounding, path_length_m
from pipeline.report import Reporter
from pipeline.stages import verify_sounding as vs
from pipeline.trajectory import integrate_ascents
from pipeline.verification.sounding import predict_track
from tests.conftest import TINY_DATA, VERIFY_CSV_COLUMNS, run_main, tiny_config
from tests.io.test_soundings import QC_ATTRS

# the module's world runs build-db, fit-stats and 3 x verify-sounding (~40 s): its tests stay
# on one xdist worker (make test)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("verify_gridded")]

SITE_LAT, SITE_LON = 39.93, 9.70
DAYS = ("2005-02-01", "2005-02-02", "2005-02-03", "2005-02-04", "2005-02-05")
"""The tiny world's campaign days; launch 06 UTC."""
LAUNCH_ALTITUDE_M = 10.0
CLIMB_M_S = 5.0
TOP_M = 22_000.0
SAMPLE_S = 10.0
"""The sonde's altitude-time profile: 5 m/s from 10 m to 22 km, a fix every 10 s."""
GUST_EAST_M_S = 8.0
"""The 'gust' sounding (2005-02-03) flies the analysis plus this uniform eastward wind."""
GUST_STEM = "tnysondewnpnG1.b1.20050203.060000"
K_9973 = np.sqrt(-2.0 * np.log(1.0 - 0.9973))  # 3.4393, the 99.73 % ellipse of Eq. 12
COLUMNS = VERIFY_CSV_COLUMNS


def _stem(day: str, facility: str = "X1") -> str:
    return f"tnysondewnpn{facility}.b1.{day.replace('-', '')}.060000"


# ----------------------------------------------------------------------------- ARM writer


def _qc(nc, name: str, long_name: str, n: int) -> None:
    q = nc.createVariable(f"qc_{name}", "i4", ("time",))
    q.setncatts(
        {
            "long_name": f"Quality check results on field: {long_name}",
            "units": "1",
            **QC_ATTRS,
        }
    )
    q[:] = np.zeros(n, dtype=np.int32)


def write_arm_sonde(path: Path, time, lat, lon, alt_m, u, v, pres_pa, tdry_k) -> Path:
    """An ARM sondewnpn b1 file laid out like the real one (NETCDF3_CLASSIC, base_time at
    midnight, time_offset and time in seconds since midnight, float32 fields with
    missing_value -9999, qc_ bit flags). time: datetime64 per fix (UTC)."""
    time = np.asarray(time, dtype="datetime64[ns]")
    midnight = time[0].astype("datetime64[D]")
    since = f"seconds since {np.datetime_as_string(midnight)} 00:00:00 0:00"
    offset_s = (time - midnight.astype("datetime64[ns]")) / np.timedelta64(1, "s")
    n = time.size
    with netCDF4.Dataset(path, "w", format="NETCDF3_CLASSIC") as nc:
        nc.setncatts(
            {
                "Conventions": "ARM-1.2",
                "site_id": "tny",
                "platform_id": "sondewnpn",
                "facility_id": path.name[12:14],
                "data_level": "b1",
                "datastream": f"tnysondewnpn{path.name[12:14]}.b1",
                "sample_int": f"{SAMPLE_S:g} seconds",
                "comment": "SYNTHETIC sonde flown through the tiny world's analysis (a test)",
            }
        )
        nc.createDimension("time", None)
        bt = nc.createVariable("base_time", "i4")
        bt.setncatts(
            {
                "string": f"{np.datetime_as_string(midnight)} 00:00:00 0:00",
                "long_name": "Base time in Epoch",
                "units": "seconds since 1970-1-1 0:00:00 0:00",
                "ancillary_variables": "time_offset",
            }
        )
        bt.assignValue(int((midnight - np.datetime64(0, "D")) / np.timedelta64(1, "s")))
        for name, long_name in (
            ("time_offset", "Time offset from base_time"),
            ("time", "Time offset from midnight"),
        ):
            var = nc.createVariable(name, "f8", ("time",))
            var.setncatts({"long_name": long_name, "units": since})
            var[:] = offset_s
        fields = {
            "pres": ("Pressure", "hPa", "air_pressure", np.asarray(pres_pa) / 100.0),
            "tdry": (
                "Dry Bulb Temperature",
                "degC",
                "air_temperature",
                np.asarray(tdry_k) - 273.15,
            ),
            "u_wind": ("Eastward Wind Component", "m/s", "eastward_wind", u),
            "v_wind": ("Northward Wind Component", "m/s", "northward_wind", v),
            "lat": ("North latitude", "degree_N", "latitude", lat),
            "lon": ("East longitude", "degree_E", "longitude", lon),
            "alt": ("Altitude above mean sea level", "m", "altitude", alt_m),
        }
        for name, (long_name, units, standard_name, values) in fields.items():
            var = nc.createVariable(name, "f4", ("time",))
            var.setncatts(
                {
                    "long_name": long_name,
                    "units": units,
                    "missing_value": np.float32(-9999.0),
                    "standard_name": standard_name,
                }
            )
            if name in ("pres", "tdry", "u_wind", "v_wind"):
                var.ancillary_variables = f"qc_{name}"
                _qc(nc, name, long_name, n)
            var[:] = np.asarray(values, dtype=np.float64)
    return path


# ----------------------------------------------------------------------------- the truth


class _Gust:
    """The analysis plus a uniform eastward wind per run: what a sonde in a gust the analysis
    missed flies through (the ``wind`` method integrate_ascents steps with)."""

    def __init__(self, field, du_m_s: np.ndarray):
        self.field, self.du_m_s = field, np.asarray(du_m_s, dtype=np.float64)

    def wind(self, t_s, alt_m, lat_deg, lon_deg, run=None):
        u, v, inside = self.field.wind(t_s, alt_m, lat_deg, lon_deg, run=run)
        return u + self.du_m_s[run], v, inside


def fly_analysis(analysis, days, gust_east_m_s) -> list[dict]:
    """Sondes launched from the site at 06 UTC on ``days`` along the fixed altitude-time
    profile, carried by the analysis (followed in time) plus ``gust_east_m_s`` (one per
    day): positions from :func:`pipeline.trajectory.integrate_ascents` (all sondes at once)
    with 8 substeps per 10 s sample, a reference converged far below the float32 resolution
    of the file; and the analysis u, v, T, p sampled along each track (u plus the gust:
    what the sonde measures)."""
    t_s = np.arange(0.0, (TOP_M - LAUNCH_ALTITUDE_M) / CLIMB_M_S + 0.5 * SAMPLE_S, SAMPLE_S)
    alt_m = LAUNCH_ALTITUDE_M + CLIMB_M_S * t_s
    launch = np.array([f"{d}T06:00" for d in days], dtype="datetime64[ns]")
    launch_s = (launch - np.datetime64(0, "ns")) / np.timedelta64(1, "s")
    field = AnalysisField.from_dataset(analysis, launch, launch + np.timedelta64(2, "h"))
    runs = np.arange(len(days))
    tr = integrate_ascents(
        _Gust(field, gust_east_m_s),
        launch_s,
        np.full(len(days), SITE_LAT),
        np.full(len(days), SITE_LON),
        alt_m[1:],
        t_s[1:],
        run=runs,
        launch_altitude_m=LAUNCH_ALTITUDE_M,
        substeps=8,
    )
    lat = np.concatenate([np.full((len(days), 1), SITE_LAT), tr.lat], axis=1)
    lon = np.concatenate([np.full((len(days), 1), SITE_LON), tr.lon], axis=1)
    assert np.isfinite(lat).all(), "a truth track left the tiny world"
    s = field.sample(
        launch_s[:, None] + t_s, alt_m[None, :], lat, lon, run=np.repeat(runs, t_s.size)
    )
    return [
        {
            "t_s": t_s,
            "time": launch[i] + (t_s * 1e9).astype("timedelta64[ns]"),
            "lat": lat[i],
            "lon": lon[i],
            "alt_m": alt_m,
            "u": s.u[i] + gust_east_m_s[i],
            "v": s.v[i],
            "pres_pa": s.pressure_pa[i],
            "tdry_k": s.temperature_k[i],
        }
        for i in range(len(days))
    ]


def _tiny_config(folder: Path) -> Path:
    """configs/tiny.toml with the output in ``folder / "out"``."""
    return tiny_config(folder / "tiny.toml")


def _rep() -> Reporter:
    return Reporter(0, stream=io.StringIO())


def _run(*args: str) -> str:
    proc = run_main(*args)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """The tiny world's database and statistics, six sonde files (five days flown by the
    analysis, one with a gust) and verify-sounding's CSVs for the analysis and leads 66, 6."""
    folder = tmp_path_factory.mktemp("verify_gridded")
    config = _tiny_config(folder)
    _run("build-db", "--config", str(config))
    _run("fit-stats", "--config", str(config))
    out = folder / "out"
    analysis = open_analysis(str(TINY_DATA / "analysis_*.nc"))
    sondes = folder / "sondes"
    sondes.mkdir()
    flights = [(d, 0.0, "X1") for d in DAYS] + [("2005-02-03", GUST_EAST_M_S, "G1")]
    fixes = fly_analysis(analysis, [f[0] for f in flights], np.array([f[1] for f in flights]))
    truth = {}
    for (day, _, facility), fix in zip(flights, fixes, strict=True):
        stem = _stem(day, facility)
        truth[stem] = fix
        write_arm_sonde(
            sondes / f"{stem}.cdf",
            *(fix[k] for k in ("time", "lat", "lon", "alt_m", "u", "v", "pres_pa", "tdry_k")),
        )
    runs = {}
    cfg = load_config(config)
    for name, wind, lead in (
        ("analysis", "analysis", None),
        ("fc-66", "forecast", 66),
        ("fc-06", "forecast", 6),
    ):
        pattern = str(sondes / "*.cdf")
        if name == "fc-66":  # through the command line (the others in-process: faster)
            stdout = _run(
                "verify-sounding",
                "--config",
                str(config),
                "--sounding",
                pattern,
                "--wind",
                wind,
                "--lead",
                str(lead),
            )
        else:
            with contextlib.redirect_stdout(io.StringIO()) as buf:
                vs.run(cfg, _rep(), sounding=pattern, wind=wind, lead=lead)
            stdout = buf.getvalue()
        runs[name] = {
            "stdout": stdout,
            "tables": {stem: pd.read_csv(out / "verify" / f"{stem}.csv") for stem in truth},
            "summary": pd.read_csv(out / "verify" / "summary.csv"),
        }
    stats = xr.load_dataset(out / "error_stats.nc")
    return {
        "config": config,
        "out": out,
        "analysis": analysis,
        "sondes": sondes,
        "truth": truth,
        "runs": runs,
        "stats": stats,
    }


def _plain(tables: dict) -> dict:
    """The five soundings flown by the analysis alone (no gust)."""
    return {k: t for k, t in tables.items() if k != GUST_STEM}


def _at(table: pd.DataFrame, altitude_m: float) -> pd.Series:
    return table[np.isclose(table["altitude_m"], altitude_m)].iloc[0]


# ----------------------------------------------------------------------------- analysis


def test_analysis_reproduces_the_track(world):
    """Flown through the analysis that carried it, the prediction lands on the GPS track.

    What is left: the midpoint scheme at the file's 10 s steps against the 8-substep
    reference (second order; 0.15-0.28 m at most over these ascents, measured in float64),
    the float32 GPS fixes (half an ulp: 0.21 m in latitude near 40 N, 0.05 m in longitude,
    also in the launch point the prediction starts from) and the CSV's 1e-6 deg (0.06 m).
    Hence 1 m at every altitude, of paths of 125-145 km. The packed int16 analysis is the
    same file on both sides, so its quantisation cancels.
    """
    tables = _plain(world["runs"]["analysis"]["tables"])
    worst = {stem: t["error_m"].max() for stem, t in tables.items()}
    print(
        "\nanalysis: max error per sounding [m]", {k[-24:-7]: round(v, 3) for k, v in worst.items()}
    )
    for stem, t in tables.items():
        assert len(t) == int(TOP_M // 250.0), stem  # 250 m .. 22 km, every altitude predicted
        assert t["error_m"].notna().all() and t["error_m"].max() < 1.0, stem
        assert t["path_m"].iloc[-1] > 100e3  # a real test: the jet carries it > 100 km
        assert t["inside_ellipse"].isna().all()  # the analysis is the statistics' reference


def test_analysis_followed_in_time_matters(world):
    """The bound above has power: the same prediction with the analysis frozen at launch
    (not followed over the 73 min of flight) misses the track by kilometres at 20 km."""
    misses = []
    for day in DAYS:
        s = open_sounding(world["sondes"] / f"{_stem(day)}.cdf")
        t0 = s.track.time[0]
        frozen = AnalysisField.from_dataset(world["analysis"], t0, s.track.time[-1], frozen_at=t0)
        lat, lon = predict_track(frozen, s.track)
        i = int(np.searchsorted(s.track.altitude_m, 20_000.0))
        misses.append(great_circle_m(lat[i], lon[i], s.track.lat[i], s.track.lon[i]))
    print(f"\nanalysis frozen at launch: error at 20 km {np.round(np.array(misses) / 1e3, 2)} km")
    assert np.mean(misses) > 1000.0 and min(misses) > 500.0


# ----------------------------------------------------------------------------- forecasts


def test_forecast_error_grows_with_lead(world):
    """At 20 km the 66 h forecasts miss the real position by far more than the 6 h ones: the
    tiny world's forecast error std at the jet is 6.0 m/s at 66 h and 2.8 m/s at 6 h
    (.synthetic_world.json), so the ratio of the mean errors is near 2; we ask > 1.5 over the
    five campaign days, and that each run is the one initialised LL hours before 06 UTC."""
    err = {
        lead: np.array([_at(t, 20_000.0)["error_m"] for t in _plain(run["tables"]).values()])
        for lead, run in world["runs"].items()
    }
    print(
        "\nerror at 20 km [km] by day "
        + "; ".join(
            f"{k}: {np.round(v / 1e3, 2)} mean {v.mean() / 1e3:.2f}" for k, v in err.items()
        )
    )
    assert err["fc-66"].mean() > 1.5 * err["fc-06"].mean()
    assert err["fc-06"].mean() > 1000.0 * err["analysis"].mean()
    out = world["runs"]["fc-66"]["stdout"]
    assert f"{_stem('2005-02-02')}: forecast init 2005-01-30T12 (lead 66 h)" in out
    assert (
        f"{_stem('2005-02-02')}: forecast init 2005-02-02T00 (lead 6 h)"
        in (world["runs"]["fc-06"]["stdout"])
    )


def test_velocity_errors_follow_eq1(world):
    """e = (actual - predicted) / t_h (Eq. 1) with R_e = R_n cos(lat_pred), recomputed from the
    CSV's own positions; |e| t_h is the position error (to the flat-map approximation over
    tens of km); t_s is the sonde's own profile; and the gust sounding, whose real balloon was
    pushed 8 m/s east of the analysis, has e_east near +8 m/s (the sign: actual minus
    predicted), up to the analysis' own wind change over the displacement."""
    for run in world["runs"].values():
        for stem, t in run["tables"].items():
            t_h = t["t_s"].to_numpy()
            np.testing.assert_allclose(t_h, (t["altitude_m"] - LAUNCH_ALTITUDE_M) / CLIMB_M_S)
            e_east = (
                R_EARTH_M
                * np.cos(np.deg2rad(t["lat_pred"]))
                * np.deg2rad(t["lon_obs"] - t["lon_pred"])
                / t_h
            )
            e_north = R_EARTH_M * np.deg2rad(t["lat_obs"] - t["lat_pred"]) / t_h
            # the CSV's 1e-6 deg positions: 0.1 m over t_h
            assert np.all(np.abs(t["e_east"] - e_east) * t_h < 0.2), stem
            assert np.all(np.abs(t["e_north"] - e_north) * t_h < 0.2), stem
            np.testing.assert_allclose(
                t["error_m"], np.hypot(t["e_east"], t["e_north"]) * t_h, rtol=2e-3, atol=0.2
            )
    gust = world["runs"]["analysis"]["tables"][GUST_STEM]
    high = gust["altitude_m"] >= 5000.0
    print(
        f"\ngust sounding against the analysis: e_east {gust.loc[high, 'e_east'].min():.2f}"
        f"..{gust.loc[high, 'e_east'].max():.2f} m/s, error at 20 km "
        f"{_at(gust, 20_000.0)['error_m'] / 1e3:.1f} km"
    )
    assert np.all(np.abs(gust.loc[high, "e_east"] - GUST_EAST_M_S) < 1.5)
    assert np.all(np.abs(gust.loc[high, "e_north"]) < 1.5)


def test_ellipses_from_the_fitted_statistics(world):
    """With error_stats.nc present, every forecast row has inside_ellipse, from the std of
    the requested lead's source (fc-66 vs fc-06: they differ two-fold) at that altitude, and
    it is the Eq. (12) test (((e_east - mean)/std_east)^2 + ((e_north - mean)/std_north)^2
    <= k^2: the default centre is the bias-corrected prediction, as P_good's). The gust
    sounding leaves the 6 h ellipse."""
    stats = world["stats"]
    for source in ("fc-66", "fc-06"):
        st = stats.sel(source=source)
        for stem, t in world["runs"][source]["tables"].items():
            assert t["inside_ellipse"].notna().all(), (source, stem)
            for col in ("std_east", "std_north"):
                expected = st[col].interp(altitude=t["altitude_m"].to_numpy()).values
                np.testing.assert_allclose(t[col], expected, atol=2e-6)
            z = t["altitude_m"].to_numpy()
            m_e, m_n = (st[f"mean_{c}"].interp(altitude=z).values for c in ("east", "north"))
            q = ((t["e_east"] - m_e) / t["std_east"]) ** 2
            q += ((t["e_north"] - m_n) / t["std_north"]) ** 2
            decided = np.abs(q - K_9973**2) > 1e-3  # off the ellipse's rim
            assert (t["inside_ellipse"] == (q <= K_9973**2))[decided].all(), (source, stem)
            np.testing.assert_allclose(
                t["ellipse_east_m"], K_9973 * t["std_east"] * t["t_s"], rtol=1e-5
            )
    gust = world["runs"]["fc-06"]["tables"][GUST_STEM]
    assert not gust.loc[gust["altitude_m"] >= 5000.0, "inside_ellipse"].any()


def test_csv_columns_and_path_length(world):
    """The CSV has the issue's columns; path_m is monotone and is the length of the real
    track: the sum of the great-circle steps of the (float64) truth, and the integral of
    the wind speed over the ascent (each midpoint step moves |U| dt)."""
    for run in world["runs"].values():
        for stem, t in run["tables"].items():
            assert [c for c in COLUMNS if c not in t] == []
            assert np.all(np.diff(t["path_m"]) >= 0), stem
            fix = world["truth"][stem]
            path = path_length_m(fix["lat"], fix["lon"])
            expected = np.interp(t["altitude_m"], fix["alt_m"], path)
            np.testing.assert_allclose(t["path_m"], expected, rtol=1e-4, atol=1.0)
            speed = np.hypot(fix["u"], fix["v"])
            flown = np.concatenate(
                [[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(fix["t_s"]))]
            )
            integral = np.interp(t["altitude_m"], fix["alt_m"], flown)
            np.testing.assert_allclose(t["path_m"], integral, rtol=2e-3)


def test_glob_summary(world):
    """summary.csv holds, per source and altitude, the statistics of the per-sounding tables
    of that source (recomputed here from the CSVs of the runs that chose it); each sounding
    has its recording."""
    for stem in world["truth"]:
        assert (world["out"] / "recordings" / f"verify-{stem}.rrd").stat().st_size > 0
    for name, run in world["runs"].items():
        summary = run["summary"]
        assert list(summary["source"].unique()) == [
            "analysis",
            *(f"fc-{lead:02d}" for lead in (66, 54, 42, 30, 18, 6)),
            "sounding",
        ]
        mine = summary[summary["source"] == name].set_index("altitude_m")
        rows = pd.concat(run["tables"].values())
        by = rows.groupby("altitude_m")
        assert (mine["n"] == 6).all() and (mine["n_cut"] == 0).all()
        # the season steps on the altitude grid (5 substeps of 50 m, all soundings at once),
        # the CSVs sample by sample (10 s = 50 m): both midpoint schemes, within 0.5 m
        np.testing.assert_allclose(mine["error_mean_m"], by["error_m"].mean(), atol=0.5)
        t_h = by["t_s"].mean()
        np.testing.assert_allclose(mine["e_east_bias"] * t_h, by["e_east"].mean() * t_h, atol=0.5)
        np.testing.assert_allclose(mine["e_north_std"] * t_h, by["e_north"].std() * t_h, atol=0.5)
        if name == "analysis":
            assert (mine["n_ellipse"] == 0).all() and mine["inside_99.73"].isna().all()
            continue
        coverage = by["inside_ellipse"].mean()
        np.testing.assert_allclose(mine["inside_99.73"], coverage, atol=1e-6)
        assert (mine["n_ellipse"] == 6).all()
    # the gust sounding is outside the 6 h ellipse above 5 km, the others inside
    summary = world["runs"]["fc-06"]["summary"].set_index(["source", "altitude_m"])
    cov = summary.loc["fc-06", "inside_99.73"]
    print(
        f"\nfc-06 ellipse coverage at 20 km {cov[20_000.0]:.3f}; fc-66 "
        f"{summary.loc[('fc-66', 20_000.0), 'inside_99.73']:.3f}"
    )
    assert cov[20_000.0] <= 5 / 6


# ----------------------------------------------------------------------------- bad data


def _copy_shifted(world, folder: Path, day: str, shift: np.timedelta64, facility: str) -> Path:
    """One of the truth files with its times shifted (a sonde released at another time)."""
    fix = world["truth"][_stem("2005-02-02")]
    path = folder / f"{_stem(day, facility)}.cdf"
    keys = ("lat", "lon", "alt_m", "u", "v", "pres_pa", "tdry_k")
    return write_arm_sonde(path, fix["time"] + shift, *(fix[k] for k in keys))


@pytest.mark.parametrize(
    "day, shift_min, wind, lead, message",
    [
        # after the forecast data end: the run 6 h before is not in the data (the stage used
        # to fly the latest run it found, 24 days older, and failed on its steps)
        (
            "2005-03-01",
            27 * 1440,
            "forecast",
            6,
            r"forecast init 2005-03-01T00:00 \(fc-06 of 2005-03-01T06:00\) not in the data",
        ),
        # released 15 min early: the 00 UTC run's first step is 6 h
        (
            "2005-02-02",
            -15,
            "forecast",
            6,
            r"needs steps at or before 5\.75 h and at or after 6\.97222 h; the data's steps "
            r"are 6, 9, 18,",
        ),
        # released 08:30: the tiny world's analyses stop at 09 UTC until the next day's 00
        ("2005-02-02", 150, "analysis", None, r"do not cover it without a gap"),
    ],
)
def test_gridded_data_missing_is_a_clear_error(
    world, tmp_path, day, shift_min, wind, lead, message
):
    cfg = load_config(world["config"]).with_out(tmp_path / "out")
    path = _copy_shifted(world, tmp_path, day, np.timedelta64(shift_min, "m"), "X1")
    with pytest.raises(DataError, match=message) as err:
        vs.run(cfg, _rep(), sounding=str(path), wind=wind, lead=lead)
    assert str(err.value).startswith(f"{path}: flight ")


def test_glob_skips_a_sounding_without_data(world, tmp_path):
    """In glob mode a sounding the gridded data do not cover is skipped (warned, listed in
    the manifest) and the others are verified and summarised."""
    cfg = load_config(world["config"]).with_out(tmp_path / "out")
    _copy_shifted(world, tmp_path, "2005-02-02", np.timedelta64(0, "m"), "X1")
    late = _copy_shifted(world, tmp_path, "2005-03-01", np.timedelta64(27, "D"), "X1")
    rep = _rep()
    vs.run(cfg, rep, sounding=str(tmp_path / "*.cdf"), wind="forecast", lead=66)
    assert f"warning: {late}: flight" in rep.stream.getvalue()
    summary = pd.read_csv(tmp_path / "out" / "verify" / "summary.csv")
    assert (summary.loc[summary["source"] == "fc-66", "n"] == 1).all()
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert list(manifest["stages"]["verify-sounding"]["skipped"]) == [str(late)]
    # the one verified is the 2005-02-02 sounding of the world, same numbers
    table = pd.read_csv(tmp_path / "out" / "verify" / f"{_stem('2005-02-02')}.csv")
    expected = world["runs"]["fc-66"]["tables"][_stem("2005-02-02")]
    np.testing.assert_allclose(table["error_m"], expected["error_m"], rtol=1e-9)


def test_glob_with_nothing_verifiable_and_missing_data(world, tmp_path):
    """Every sounding skipped: exit 2 saying why; gridded data that cannot be opened: exit 2
    at once, not one skipped sounding per file."""
    cfg = load_config(world["config"]).with_out(tmp_path / "out")
    _copy_shifted(world, tmp_path, "2005-03-01", np.timedelta64(27, "D"), "X1")
    with pytest.raises(InputError, match=r"no sounding could be verified \(1 skipped: no GPS"):
        vs.run(cfg, _rep(), sounding=str(tmp_path / "*.cdf"), wind="forecast", lead=6)
    nowhere = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, analysis="nowhere/*.nc"))
    with pytest.raises(DataError, match="nowhere"):
        vs.run(nowhere, _rep(), sounding=str(tmp_path / "*.cdf"), wind="analysis")


# ----------------------------------------------------------------------------- season


def test_season_summary_with_a_sounding_leaving_the_region(world, tmp_path, capsys):
    """The season summary over the six sondes and a seventh launched 2.6 deg east of the
    site, near the tiny world's east edge (12.7 E): its predictions leave the data region, so
    it is cut there and counted (n + n_cut = 7), not dropped. Per source: the analysis
    reproduces the five plain sondes; the sonde's own profile reproduces all seven; the 66 h
    forecasts spread wider than the 6 h ones (the tiny world's error std at the jet is
    6.5 vs 2.8 m/s); the coverage of the Eq. (12) ellipses is reported per level."""
    out = tmp_path / "out"
    (out / "verify").mkdir(parents=True)
    (out / "error_stats.nc").write_bytes((world["out"] / "error_stats.nc").read_bytes())
    sondes = tmp_path / "sondes"
    sondes.mkdir()
    for stem in world["truth"]:
        (sondes / f"{stem}.cdf").write_bytes((world["sondes"] / f"{stem}.cdf").read_bytes())
    fix = world["truth"][_stem("2005-02-02")]
    keys = ("alt_m", "u", "v", "pres_pa", "tdry_k")
    drifter = _stem("2005-02-02", "E1")
    write_arm_sonde(
        sondes / f"{drifter}.cdf",
        fix["time"],
        fix["lat"],
        fix["lon"] + 2.6,
        *(fix[k] for k in keys),
    )
    cfg = load_config(world["config"]).with_out(out)
    written = vs.run(cfg, _rep(), sounding=str(sondes / "*.cdf"), wind="analysis")
    for name in ("verify/summary.csv", "verify/summary.nc", "recordings/verify-season.rrd"):
        assert out / name in written, name
    ds = xr.load_dataset(out / "verify" / "summary.nc")
    assert list(ds["level"].values) == [0.5, 0.9, 0.9973]
    summary = pd.read_csv(out / "verify" / "summary.csv").set_index(["source", "altitude_m"])
    an = summary.loc["analysis"]
    # every sonde reaches 22 km: each altitude counts it either verified or cut
    assert ((an["n"] + an["n_cut"]) == 7).all()
    assert an["n_cut"].iloc[0] == 0 and an.loc[20_000.0, "n_cut"] == 1
    first_cut = an.index[an["n_cut"] > 0][0]
    assert (an.loc[an.index >= first_cut, "n_cut"] == 1).all()  # cut once, stays cut
    for lead in ("fc-66", "fc-06"):
        assert summary.loc[(lead, 20_000.0), "n_cut"] == 1
    own = summary.loc["sounding"]
    assert (own["n"] == 7).all() and (own["n_cut"] == 0).all()
    assert own["e_east_std"].abs().max() < 0.01 and own["dx_north_bias_m"].abs().max() < 2.0
    assert (own["inside_99.73"] == 1.0).all()
    wide = {
        k: float(np.hypot(*summary.loc[(k, 20_000.0), ["e_east_std", "e_north_std"]]))
        for k in ("fc-66", "fc-06")
    }
    assert wide["fc-66"] > 1.3 * wide["fc-06"]
    stdout = capsys.readouterr().out
    assert "season summary over 7 soundings" in stdout
    assert "cut where the prediction left the data region" in stdout and "analysis 1" in stdout
    row = summary.loc[("fc-06", 20_000.0)]
    print(
        f"\nseason at 20 km: fc-66 e std {wide['fc-66']:.2f} m/s, fc-06 {wide['fc-06']:.2f} m/s; "
        f"fc-06 inside 50/90/99.73 %: {row['inside_50']:.2f}/{row['inside_90']:.2f}/"
        f"{row['inside_99.73']:.2f} of {int(row['n_ellipse'])}; analysis cut from "
        f"{first_cut:g} m"
    )
    from rerun.chunk import RrdReader

    reader = RrdReader(out / "recordings" / "verify-season.rrd")
    for entity in (
        "/velocity_std/curves/fc-06",
        "/coverage/curves/fc-66",
        "/count/curves/analysis",
    ):
        chunks = reader.stream().filter(content=entity).to_chunks()
        assert sum(c.num_rows for c in chunks) > 0, entity
