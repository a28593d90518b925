"""Launch windows (DESIGN 4.8): the planning climatology on a world whose wind turns with the
hour of day, the per-hour procedure against the one-hour run, leads per hour, bad windows."""

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from pipeline.atmosphere.wind_field import to_seconds
from pipeline.compute import map_blocks
from pipeline.config import load_config
from pipeline.constants import R_EARTH_M
from pipeline.days import launch_hour
from pipeline.io.writers import write_era5_analysis
from pipeline.optimization.climatology import (
    ClimatologyPlan,
    best_free_lift,
    day_success,
    fly_dates,
    season_start,
    summarise,
    wilson_interval,
)
from pipeline.report import Reporter
from pipeline.stages import build_db, fit_stats, indices, optimize, synth, verify_decisions
from tests.atmosphere.test_wind_field import analysis_world
from tests.conftest import write_config

SITE_LAT, SITE_LON = 40.0, 10.0
ZONE_KM = (12.0, 40.0)
"""The zone's east edges from the site, at 40 N. [km]"""
ZONE = np.array(
    [
        [
            39.5,
            40.5,
            *(
                SITE_LON
                + np.degrees(np.array(ZONE_KM) * 1e3 / (R_EARTH_M * np.cos(np.radians(SITE_LAT))))
            ),
        ]
    ]
)
H1_M, H2_M = 19_000.0, 21_000.0
RATES_M_S = np.array([4.0, 5.0, 6.0])
"""Constant rates of climb of the three free lifts."""
DAY0 = np.datetime64("2005-01-01", "D")
N_DAYS = 8
OMEGA = 2 * np.pi / 86_400.0


def speed_m_s(day_index):
    """Peak eastward wind of each day: 8 + 2 d m/s."""
    return 8.0 + 2.0 * np.asarray(day_index, dtype=float)


def world_u(t_s, z, la, lo):
    """Uniform eastward wind U_d cos(omega (t - 13 UTC)): east at 13 UTC, west at 01 UTC."""
    day = np.floor((t_s - to_seconds(np.datetime64(DAY0, "ns"))) / 86_400.0)
    return speed_m_s(day) * np.cos(OMEGA * (t_s - 13 * 3600.0))


def world_v(t_s, z, la, lo):
    return np.zeros_like(t_s)


def expected_drift_km(day_index, hour, t_s):
    """East drift [km] after t_s of flight launched at ``hour`` UTC (the cosine integrated)."""
    t0 = hour * 3600.0 - 13 * 3600.0
    return speed_m_s(day_index) / OMEGA * (np.sin(OMEGA * (t0 + t_s)) - np.sin(OMEGA * t0)) / 1e3


@pytest.fixture(scope="module")
def turning_world(tmp_path_factory):
    d = tmp_path_factory.mktemp("turning")
    times = np.datetime64(DAY0, "ns") + np.arange(N_DAYS * 24 + 3) * np.timedelta64(1, "h")
    lat, lon = np.arange(39.0, 41.01, 0.5), np.arange(8.0, 12.01, 0.5)
    ana = analysis_world(world_u, world_v, times=times, lat=lat, lon=lon)
    path = d / "analysis.nc"
    write_era5_analysis(ana, path, pack=False)
    return (path,)


def turning_plan(hours) -> ClimatologyPlan:
    alt = np.arange(250.0, H2_M + 1.0, 250.0)
    return ClimatologyPlan(
        hours=np.asarray(hours),
        free_lift=np.array([0.08, 0.12, 0.16]),
        altitude_m=alt,
        t_h_s=alt[None, :] / RATES_M_S[:, None],
        zones=ZONE,
        h1_m=H1_M,
        h2_m=H2_M,
        site_lat_deg=SITE_LAT,
        site_lon_deg=SITE_LON,
    )


def expected_success(hours):
    """(day, hour) 1/0 from the analytic drift at the band's grid altitudes, and a mask of
    cells within 1 km of a zone edge (left out of the comparison)."""
    band = np.arange(H1_M, H2_M + 1.0, 250.0)
    t = band[None, :] / RATES_M_S[:, None]  # (F, band)
    days = np.arange(N_DAYS)[:, None, None, None]
    drift = expected_drift_km(days, np.asarray(hours)[None, :, None, None], t[None, None])
    inside = (drift >= ZONE_KM[0]) & (drift <= ZONE_KM[1])
    near = (np.abs(drift - ZONE_KM[0]) < 1.0) | (np.abs(drift - ZONE_KM[1]) < 1.0)
    return inside.any(axis=(2, 3)).astype(float), near.any(axis=(2, 3))


def test_climatology_follows_the_hour_of_the_wind(turning_world):
    hours = np.arange(24)
    plan = turning_plan(hours)
    dates = DAY0 + np.arange(N_DAYS)
    block = fly_dates(dates, plan=plan, analysis_paths=turning_world)
    success = day_success(block.outcome)
    want, near = expected_success(hours)
    assert (block.reason == "").all()
    np.testing.assert_array_equal(success[~near], want[~near])
    assert near.mean() < 0.2  # the comparison covers most cells
    rate = success.mean(axis=0)
    assert rate[1:6].max() == 0.0  # westward around 01 UTC: no free lift reaches the zone
    assert int(hours[np.argmax(rate)]) == int(hours[np.argmax(want.mean(axis=0))])
    table = summarise(dates, hours, success, best_free_lift(block.outcome, plan.free_lift))
    assert table["n_days"].eq(N_DAYS).all()
    np.testing.assert_allclose(table["success_rate"], rate)


@pytest.mark.xdist_group("dask_cluster")
def test_climatology_through_a_dask_cluster_is_the_same(turning_world, local_cluster):
    plan = turning_plan([6, 12, 18])
    blocks = [DAY0 + np.arange(4), DAY0 + 4 + np.arange(4)]
    local = [fly_dates(b, plan=plan, analysis_paths=turning_world) for b in blocks]
    cfg = SimpleNamespace(compute=SimpleNamespace(scheduler=local_cluster.scheduler_address))
    remote = map_blocks(
        fly_dates, blocks, cfg, Reporter(verbosity=0), plan=plan, analysis_paths=turning_world
    )
    for a, b in zip(local, remote, strict=True):
        np.testing.assert_array_equal(a.outcome, b.outcome)


def test_wilson_interval_and_best_free_lift():
    lo, hi = wilson_interval(np.array([0, 5, 10]), np.array([10, 10, 10]))
    np.testing.assert_allclose(lo, [0.0, 0.236593, 0.722467], atol=1e-6)  # Wilson 95 %
    np.testing.assert_allclose(hi, [0.277533, 0.763407, 1.0], atol=1e-6)
    outcome = np.array([[0.0, 1.0, 1.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0]])
    np.testing.assert_allclose(best_free_lift(outcome, np.arange(5) * 0.01), [0.02, np.nan])
    np.testing.assert_array_equal(
        day_success(np.array([[0.0, np.nan], [1.0, np.nan]])), [np.nan, 1]
    )


def test_season_start_of_a_winter():
    dates = np.array(["2004-12-01", "2005-01-15", "2005-02-28", "2005-12-31"], "datetime64[D]")
    np.testing.assert_array_equal(
        season_start(dates, [12, 1, 2]),
        np.array(["2004-12-01", "2004-12-01", "2004-12-01", "2005-12-01"], "datetime64[D]"),
    )


@pytest.mark.parametrize(
    ("hours", "message"),
    [([4, 24], "launch_hours_utc[1]: expected an hour 0..23"), ([5, 5], "distinct hours")],
)
def test_bad_windows_are_one_line_and_exit_2(tmp_path, cli, hours, message):
    path = write_config(tmp_path / "c.toml", schedule={"launch_hours_utc": hours})
    proc = cli("climatology", "--config", str(path))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in proc.stderr


def test_a_window_the_leads_cannot_serve_is_refused(tmp_path, cli):
    path = write_config(
        tmp_path / "c.toml",
        schedule={"launch_hours_utc": [6, 9], "forecast_leads_h": [3, 2], "decision_lead_h": 3.0},
    )
    proc = cli("optimize", "--config", str(path))
    assert proc.returncode == 2 and "forecast leads can serve" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


WINDOW_RUNS = pytest.mark.xdist_group("window_runs")
"""The tests of :func:`window_runs` stay on one xdist worker: the fixture runs once."""


@pytest.fixture(scope="module")
def window_runs(tmp_path_factory):
    """One synthetic world for launches at 06 and 09 UTC; the stages run on it once with the
    window [6, 9] and once without a window (06 UTC only)."""
    d = tmp_path_factory.mktemp("window")
    data = {"analysis": str(d / "data/analysis_*.nc"), "forecast": str(d / "data/forecast_*.nc")}
    short = {"history_end": "2005-01-20", "campaign_end": "2007-01-16"}
    rep = Reporter(verbosity=0)
    out = {}
    for name, window in (("window", {"launch_hours_utc": [6, 9]}), ("one", {})):
        cfg = load_config(
            write_config(
                d / f"{name}.toml",
                schedule={**short, **window},
                data={**data, "synthetic": True},
                output={"dir": str(d / name)},
            )
        )
        if name == "window":
            synth.run(cfg, rep)
        for stage in (build_db, fit_stats, indices, optimize):
            stage.run(cfg, rep)
        out[name] = d / name
    return out


@WINDOW_RUNS
def test_the_window_hour_reproduces_the_one_hour_run(window_runs):
    one = pd.read_csv(window_runs["one"] / "decisions.csv")
    win = pd.read_csv(window_runs["window"] / "decisions.csv")
    at_6 = win[win["launch_hour_utc"] == 6].drop(columns=["launch_hour_utc", "run_lead_h"])
    pd.testing.assert_frame_equal(at_6.reset_index(drop=True), one)
    thr = pd.read_csv(window_runs["window"] / "thresholds.csv")
    thr_6 = thr[thr["launch_hour_utc"] == 6].drop(columns="launch_hour_utc")
    pd.testing.assert_frame_equal(
        thr_6.reset_index(drop=True), pd.read_csv(window_runs["one"] / "thresholds.csv")
    )


@WINDOW_RUNS
def test_verify_decisions_per_launch_hour_of_a_window(window_runs):
    """With a window the paper's indices are computed per launch hour from that hour's
    thresholds: the 06 UTC rows equal those of the one-hour run."""
    rep = Reporter(verbosity=-1)
    for name in ("window", "one"):
        cfg = load_config(window_runs[name].parent / f"{name}.toml")
        verify_decisions.run(cfg, rep)
    win = pd.read_csv(window_runs["window"] / "verify" / "indices_intervals.csv")
    one = pd.read_csv(window_runs["one"] / "verify" / "indices_intervals.csv")
    assert set(win["launch_hour_utc"]) == {6, 9}
    at_6 = win[win["launch_hour_utc"] == 6].drop(columns="launch_hour_utc")
    pd.testing.assert_frame_equal(at_6.reset_index(drop=True), one)
    assert (window_runs["window"] / "verify" / "report.html").stat().st_size > 0


@WINDOW_RUNS
def test_leads_per_hour_follow_the_usable_rule(window_runs):
    win = pd.read_csv(window_runs["window"] / "decisions.csv", parse_dates=["day"])
    assert set(launch_hour(win["day"].to_numpy("datetime64[ns]"))) == {6, 9}
    at_9 = win[(win["launch_hour_utc"] == 9) & (win["lead_h"] == 6)]
    assert (at_9["run_init"].str[11:16] == "00:00").all()  # the 00 UTC run ...
    assert (at_9["run_lead_h"] == 9).all()  # ... at lead 9
    assert at_9["usable"].all()  # issued at 06, due at 06: usable in time
    at_6 = win[(win["launch_hour_utc"] == 6) & (win["lead_h"] == 6)]
    assert (at_6["run_lead_h"] == 6).all() and not at_6["usable"].any()


def test_climatology_recording_marks_the_best_hour(tmp_path):
    from rerun.chunk import RrdReader

    from pipeline.recording.climatology import ClimatologyData, write_climatology_recording

    dates = np.array(["2004-12-01", "2004-12-09", "2005-01-03"], "datetime64[D]")
    success = np.array([[0.0, 1.0, np.nan], [0.0, 1.0, 1.0], [1.0, 0.0, 1.0]])
    data = ClimatologyData(
        "Base",
        dates,
        season_start(dates, [12, 1, 2]),
        np.array([5, 6, 7]),
        success,
        np.where(success == 1.0, 0.1, np.nan),
        (0.06, 0.2),
        True,
    )
    assert data.best_hour_index == 2  # 07 UTC: 2 of 2 known days (one unknown left out)
    np.testing.assert_allclose(data.rate_by_hour(), [1 / 3, 2 / 3, 1.0])
    path = write_climatology_recording(data, tmp_path / "c.rrd")
    entities = {str(c.entity_path) for c in RrdReader(path).stream().to_chunks()}
    assert {"/heat_map/cells", "/calendar/cells", "/best_free_lift/median"} <= entities
