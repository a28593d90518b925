"""`fetch` against archives served on 127.0.0.1 by the tests (GFS GRIB2 + .idx, ECMWF open
data GRIB2 + .index, an ARCO-like zarr store): plan, crop, files the stages read, faults."""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pipeline.cli import main
from pipeline.config import load_config
from pipeline.coverage import forecast_inits_s
from pipeline.errors import ConfigError, DataError
from pipeline.fetch import ecmwf_open, era5, gfs, session
from pipeline.fetch.cds import cds_requests
from pipeline.fetch.needs import needs_of
from pipeline.report import Reporter
from tests.conftest import ROOT, assert_same_trajectories, tiny_config
from tests.fetch.fetch_servers import (
    SHIFT,
    serve,
    shared_zarr,
    tiny_analysis,
    tiny_forecast,
    write_archive,
)
from tests.paused_cli import CliProcess

DAYS = {  # a few of the tiny world's days (2005), shifted by 20 years into the archives' spans
    "history_start": dt.date(2025, 1, 10),
    "history_end": dt.date(2025, 1, 13),
    "campaign_start": dt.date(2025, 2, 1),
    "campaign_end": dt.date(2025, 2, 2),
}
LEADS_H = [42, 18, 6]
"""Three of the tiny world's six leads: what fetch checks does not depend on their number,
and each lead costs a run of GRIB messages to write and decode (about 1 ms each)."""
THREE_LEADS = {
    "schedule": {"forecast_leads_h": LEADS_H},
    "synthetic": {"forecast_error_jet_m_s": [5.1, 3.5, 2.8]},  # configs/tiny.toml's, per lead
}
GFS_LEVELS = [p for p in gfs.LEVELS_HPA if p >= 20]
ERA5_LEVELS = [p for p in era5.LEVELS_HPA if p >= 20]


def fetch_config(folder: Path, url: str, arco: Path | None = None, **sections) -> Path:
    """A config fetching the shifted tiny world from the test archives into ``folder``."""
    fetch = {
        "analysis": "arco",
        "forecast": "gfs",
        "half_width_deg": 4.0,
        "gfs_url": f"{url}/gfs",
        "ecmwf_url": f"{url}/ecmwf",
        "arco_url": str(arco or folder / "no.zarr"),
    } | sections.pop("fetch", {})
    return tiny_config(
        folder / "fetch.toml",
        schedule=DAYS | THREE_LEADS["schedule"] | sections.pop("schedule", {}),
        synthetic=THREE_LEADS["synthetic"] | sections.pop("synthetic", {}),
        data={
            "analysis": str(folder / "data/analysis_*.nc"),
            "forecast": str(folder / "data/forecast_*.nc"),
            "synthetic": False,
        },
        fetch=fetch,
        **sections,
    )


# the module's fixtures build one world: its tests stay on one xdist worker (make test)
pytestmark = [pytest.mark.usefixtures("quick_backoff"), pytest.mark.xdist_group("fetch")]


@pytest.fixture(scope="module")
def archive(tmp_path_factory):
    """The test archives: GFS files for the plan's runs, and the zarr store (once; its
    path is the fourth item)."""
    root = tmp_path_factory.mktemp("archive")
    with serve(root) as (srv, url):
        cfg = load_config(fetch_config(root / "probe", url))
        runs = needs_of(cfg).forecast_runs(gfs.INIT_HOURS_UTC, gfs.STEP_S)
        write_archive(root / "gfs", tiny_forecast(), "gfs", GFS_LEVELS, runs)
        yield root, srv, url, shared_zarr(tmp_path_factory, ERA5_LEVELS)


def test_gfs_grids_name_their_files_and_cost():
    """0.25, 0.5 and 1 degree: the archive's file names, and the dry-run bytes in the ratio
    of the global point counts (16 : 4 : 1)."""
    cfg = load_config(ROOT / "configs" / "tiny.toml")
    needs = needs_of(cfg, dt.date(2025, 2, 1))
    plans = {
        res: gfs.plan(needs, dataclasses.replace(cfg.fetch, gfs_resolution_deg=res))
        for res in (0.25, 0.5, 1.0)
    }
    for res, name in ((0.25, "0p25"), (0.5, "0p50"), (1.0, "1p00")):
        assert all(f".pgrb2.{name}.f" in u for r in plans[res] for u in r.urls)
    assert plans[1.0][0].dest.name.startswith("forecast_gfs1p00_")
    cost = {res: sum(r.estimated_bytes for r in reqs) for res, reqs in plans.items()}
    assert cost[0.25] / cost[1.0] == pytest.approx(16, rel=0.02)
    assert cost[0.5] / cost[1.0] == pytest.approx(4, rel=0.02)


def test_the_needs_of_a_day_are_every_hour_of_its_window():
    """`fetch --day` with a launch window asks for what every hour's flights need: the launches
    are the window's hours that day, and the analyses span the first to the last flight."""
    cfg = load_config(ROOT / "configs" / "tiny.toml")
    sc = dataclasses.replace(cfg.schedule, launch_hours_utc=(8, 4))
    one = needs_of(cfg, dt.date(2025, 2, 1))
    window = needs_of(dataclasses.replace(cfg, schedule=sc), dt.date(2025, 2, 1))
    day_s = dt.datetime(2025, 2, 1, tzinfo=dt.UTC).timestamp()
    assert list(one.launch_s) == [day_s + cfg.schedule.launch_hour_utc * 3600.0]
    assert list(window.launch_s) == [day_s + 4 * 3600.0, day_s + 8 * 3600.0]
    times = np.concatenate(window.analysis_times_s(3600.0))
    assert times.min() <= day_s + 4 * 3600.0 - cfg.schedule.sounding_lead_h * 3600.0
    assert times.max() >= day_s + 8 * 3600.0 + window.flight_s


def test_plan_is_the_coverage_rule():
    """Runs are fc-LL of every (day, lead), steps bracket the flight, levels reach the top."""
    cfg = load_config(ROOT / "configs" / "tiny.toml")
    needs = needs_of(cfg, dt.date(2025, 2, 1))
    reqs = gfs.plan(needs, cfg.fetch)
    launch = needs.launch_s[0]
    want = {
        float(
            forecast_inits_s(np.array([0.0, 6, 12, 18]) * 3600, np.array([launch - lead * 3600.0]))[
                0
            ]
        )
        for lead in cfg.schedule.forecast_leads_h
    }
    assert {r.times_s[0] for r in reqs} == want
    for r in reqs:
        lo, hi = launch - r.times_s[0], launch + needs.flight_s - r.times_s[0]
        assert r.steps_s[0] <= lo < r.steps_s[0] + gfs.STEP_S
        assert r.steps_s[-1] - gfs.STEP_S < hi <= r.steps_s[-1]
        assert r.levels_hpa[0] == 1000 and r.levels_hpa[-1] == 20  # first above 25 km (25.5 hPa)
        hh, fff = int(r.times_s[0] % 86400 // 3600), int(r.steps_s[0] // 3600)
        assert r.urls[0].endswith(f"/atmos/gfs.t{hh:02d}z.pgrb2.0p25.f{fff:03d}")
    assert 1.0 < needs.flight_s / 3600 < 3.0  # the slowest ascent (free_lift_min) to 25 km
    with pytest.raises(ConfigError, match=r"50 hPa .*25000 m"):
        ecmwf_open.plan(needs, cfg.fetch)
    with pytest.raises(DataError, match=r"2005-.* outside the archive's span \(2021-01-01"):
        gfs.plan(needs_of(cfg, dt.date(2005, 1, 10)), cfg.fetch)


def test_fetch_gives_the_tiny_worlds_trajectories(archive, tmp_path, capsys):
    """GFS messages by range + arco, cropped, 503s retried; build-db on the fetched files
    equals build-db on the tiny world's own files; a second fetch downloads nothing."""
    root, srv, url, arco = archive
    cfg_path = fetch_config(tmp_path, url, arco)
    srv.fail_first.update({"f066": 2, "f009.idx": 1})
    srv.log.clear()
    assert main(["fetch", "--config", str(cfg_path), "--jobs", "3", "-q"]) == 0
    ranged = [p for p, r in srv.log if r]
    assert ranged and all(".idx" not in p for p in ranged)
    assert not [p for p, r in srv.log if not r and not p.endswith(".idx")]  # never whole files
    files = sorted((tmp_path / "data").glob("*.nc"))
    assert len(files) == 6 + len(
        needs_of(load_config(cfg_path)).forecast_runs(gfs.INIT_HOURS_UTC, gfs.STEP_S)
    )
    with xr.open_dataset(files[-1]) as ds:  # cropped to site +- 4 deg: the tiny world's grid
        assert ds.sizes["latitude"] == 8 and ds.sizes["longitude"] == 8
        assert "/gfs.2025" in ds.attrs["source_url"] and "public domain" in ds.attrs["license"]
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())["stages"]["fetch"]
    assert manifest["sources"]["gfs"]["fetched"] == manifest["sources"]["gfs"]["files"]
    assert main(["inspect", str(files[0]), str(files[-1]), "-q"]) == 0

    srv.log.clear()
    assert main(["fetch", "--config", str(cfg_path), "-q"]) == 0
    assert srv.log == []

    from pipeline.stages import build_db

    rep = Reporter(-1)
    build_db.run(load_config(cfg_path), rep)
    days_2005 = {k: v.replace(year=2005) for k, v in DAYS.items()}
    tiny = tiny_config(  # the tiny world's own files, as they are (not written again)
        tmp_path / "tiny" / "tiny.toml",
        schedule=days_2005 | THREE_LEADS["schedule"],
        synthetic=THREE_LEADS["synthetic"],
        data={"synthetic": False},
    )
    build_db.run(load_config(tiny), rep)
    # 16-bit GRIB packing of the winds (about 1e-3 m/s) over a 1.4-h ascent
    assert_same_trajectories(tmp_path / "out", tmp_path / "tiny" / "out", SHIFT, atol_deg=2e-4)


def test_404_is_one_line_and_exit_2(archive, tmp_path, capsys):
    root, srv, url, arco = archive
    cfg = fetch_config(tmp_path, url, fetch={"gfs_url": f"{url}/nowhere"})
    assert main(["fetch", "--config", str(cfg), "--what", "forecast", "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "HTTP 404" in err and "/nowhere/gfs.2025" in err
    assert not list((tmp_path / "data").glob("*.nc"))


def test_unreachable_host_and_bad_what(tmp_path, capsys):
    cfg = fetch_config(tmp_path, "http://127.0.0.1:9")  # the discard port: nothing listens
    assert (
        main(["fetch", "--config", str(cfg), "--what", "forecast", "--day", "2025-02-01", "-q"])
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert "cannot reach the host" in err and err.count("\n") == 0
    assert main(["fetch", "--config", str(cfg), "--what", "clouds"]) == 2


def test_dry_run_states_the_plan_and_changes_nothing(archive, tmp_path, capsys):
    root, srv, url, arco = archive
    cfg = fetch_config(tmp_path, url, arco)
    srv.log.clear()
    assert main(["fetch", "--config", str(cfg), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert srv.log == [] and not (tmp_path / "data").exists()
    assert "arco: 6 files (0 present, 6 to fetch), 216 chunks" in out  # 9 h x 4 variables
    assert "about 33.2 GB" in out  # whole 154 MB chunks, whatever the region
    assert "26 levels 1000-20 hPa" in out


def test_killed_fetch_resumes_to_the_same_files(archive, tmp_path):
    """SIGKILL midway leaves no partial file in place; the next run completes it, with the
    values and attributes (but the retrieval time) of an uninterrupted fetch."""
    root, srv, url, arco = archive
    one_day = ["--what", "forecast", "--day", "2025-01-13"]  # 3 runs, 6 GRIB files
    with serve(root, delay_s=0.2) as (_slow, slow_url):
        cfg = fetch_config(tmp_path / "killed", slow_url)
        args = ["fetch", "--config", str(cfg), *one_day, "--jobs", "2", "-q"]
        proc = CliProcess(*args, log_dir=tmp_path / "logs")  # a process of its own
        data = tmp_path / "killed" / "data"
        deadline = time.monotonic() + 60
        while not list(data.glob("*.nc")) and time.monotonic() < deadline:
            time.sleep(0.05)
        proc.kill()
        proc.wait()
        partial = sorted(data.glob("*.nc"))
        for f in partial:  # every file in place is complete
            xr.open_dataset(f).load().close()
        assert 0 < len(partial) < len(LEADS_H)
        assert main(["fetch", "--config", str(cfg), *one_day, "-q"]) == 0
    assert not list(data.glob(".*.tmp"))
    whole = fetch_config(tmp_path / "whole", url)
    assert main(["fetch", "--config", str(whole), *one_day, "-q"]) == 0
    names = sorted(p.name for p in data.glob("*.nc"))
    assert names == sorted(p.name for p in (tmp_path / "whole" / "data").glob("*.nc"))
    for name in names:
        with (
            xr.open_dataset(data / name) as a,
            xr.open_dataset(tmp_path / "whole" / "data" / name) as b,
        ):
            xr.testing.assert_identical(a.drop_attrs(), b.drop_attrs())
            skip = {"retrieved_utc", "history", "source_url"}
            assert {k: v for k, v in a.attrs.items() if k not in skip} == {
                k: v for k, v in b.attrs.items() if k not in skip
            }


def test_ecmwf_open_values_are_the_tiny_worlds(archive, tmp_path):
    """ECMWF open-data layout and .index: the fetched run holds the tiny world's values on
    the 13 levels to 50 hPa (top lowered to 20 km, below the 50 hPa level)."""
    root, srv, url, arco = archive
    day = dt.date(2025, 2, 1)
    cfg_path = fetch_config(
        tmp_path,
        url,
        fetch={"forecast": "ecmwf-open"},
        stats={"altitude_top_m": 20000.0},
        target={"altitude_min_m": 18000.0, "altitude_max_m": 19500.0},
    )
    cfg = load_config(cfg_path)
    runs = needs_of(cfg, day).forecast_runs(ecmwf_open.INIT_HOURS_UTC, ecmwf_open.STEP_S)
    fc = tiny_forecast()
    write_archive(root / "ecmwf", fc, "ecmwf", list(ecmwf_open.LEVELS_HPA), runs)
    assert (
        main(["fetch", "--config", str(cfg_path), "--what", "forecast", "--day", str(day), "-q"])
        == 0
    )
    from pipeline.io.readers import open_forecast

    got = open_forecast(str(tmp_path / "data" / "forecast_ecmwf_*.nc")).load()
    assert got.sizes["init"] == len(runs) and got.sizes["level"] == 13
    want = fc.sel(
        init=got["init"], step=got["step"], level=got["level"], lat=got["lat"], lon=got["lon"]
    )
    have = np.isfinite(got["u"].values)  # each run holds its own steps of the union
    assert have.any(axis=(2, 3, 4)).sum() == sum(len(s) for s in runs.values())
    for name, tol in (("u", 2e-3), ("v", 2e-3), ("t", 2e-3), ("zg", 0.3)):
        np.testing.assert_allclose(got[name].values[have], want[name].values[have], atol=tol)


def test_cds_request_and_missing_key(tmp_path, monkeypatch, capsys):
    """The request cdsapi is given (tested as built: no CDS endpoint runs here), and a
    missing key is one line naming where it goes."""
    cfg = load_config(
        tiny_config(
            tmp_path / "c.toml",
            schedule=DAYS,
            fetch={"analysis": "cds", "forecast": "none"},
            data={
                "analysis": str(tmp_path / "d/analysis_*.nc"),
                "forecast": str(tmp_path / "d/forecast_*.nc"),
                "synthetic": False,
            },
        )
    )
    (req,) = session.plan_all(cfg, needs_of(cfg, dt.date(2025, 2, 1)), ("analysis",))["cds"]
    (body,) = cds_requests(req)
    assert body["day"] == ["01"] and body["month"] == ["02"] and body["year"] == ["2025"]
    assert body["time"] == [f"{h:02d}:00" for h in range(0, 9)]  # 06 UTC - 6 h .. end of ascent
    assert body["area"] == [43.93, 5.7, 35.93, 13.7]
    assert body["pressure_level"][0] == "1000" and body["pressure_level"][-1] == "20"
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.delenv("CDSAPI_URL", raising=False)
    monkeypatch.delenv("CDSAPI_KEY", raising=False)
    monkeypatch.delenv("CDSAPI_RC", raising=False)
    assert main(["fetch", "--config", str(cfg.path), "--day", "2025-02-01"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "~/.cdsapirc" in err[0] and "CDSAPI_KEY" in err[0]


def test_wyoming_without_siphon_is_one_line(tmp_path, capsys, monkeypatch):
    """The `soundings` extra not installed: one line naming it, before any request."""
    monkeypatch.setitem(sys.modules, "siphon", None)  # as if not installed
    fetch = {"soundings": "wyoming", "station": "16546"}
    cfg = fetch_config(tmp_path, "http://127.0.0.1:9", fetch=fetch)
    assert main(["fetch", "--config", str(cfg), "--what", "soundings", "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "needs siphon" in err and "balloon-pipeline[soundings]" in err


def test_idx_fields_of_one_message_share_its_bytes():
    """wgrib2 lists the fields of a two-field message as n.1 and n.2 at one offset: both get
    the whole message, and it is read once."""
    from pipeline.fetch.grib import byte_ranges, parse_idx

    inv = parse_idx(
        "1:0:d=2026110912:HGT:250 mb:6 hour fcst:\n"
        "2.1:100:d=2026110912:UGRD:250 mb:6 hour fcst:\n"
        "2.2:100:d=2026110912:VGRD:250 mb:6 hour fcst:\n"
        "3:900:d=2026110912:TMP:250 mb:6 hour fcst:\n"
        "4:1500:d=2026110912:RH:250 mb:6 hour fcst:\n"
        "5:2000:d=2026110912:UGRD:200 mb:6 hour fcst:\n"
    )
    by = {(m.variable, m.level_hpa): m for m in inv}
    assert (by[("UGRD", 250.0)].offset, by[("UGRD", 250.0)].length) == (100, 800)
    assert by[("VGRD", 250.0)].length == 800 and by[("UGRD", 200.0)].length is None
    chosen = sorted(
        {m.offset: m for m in inv if m.variable != "RH"}.values(), key=lambda m: m.offset
    )
    assert byte_ranges(chosen) == [(0, 1499), (2000, None)]


def test_nightly_fetch_then_decisions_for_the_day(archive, tmp_path, capsys):
    """The real case, launch tomorrow: at 20 UTC the day before, the runs to 12 UTC are
    usable (6-h delay) and the launch day's analyses are not; the nightly decides D from
    them (outcome pending). Later `nightly --fetch --day D` (the clock is past 2025) takes
    the rest and fills in the outcome without changing the decisions issued."""
    import pandas as pd

    root, srv, url, arco = archive
    few = {"history_start": dt.date(2025, 1, 12), "campaign_start": dt.date(2025, 2, 2)}
    cfg = fetch_config(tmp_path, url, arco, schedule=few)
    day = dt.date(2025, 2, 2)
    now = dt.datetime(2025, 2, 1, 20, tzinfo=dt.UTC)
    written = session.fetch_usable(load_config(cfg), Reporter(-1), day, now=now)
    inits = sorted(
        xr.open_dataset(p)["init_time"].values[0] for p in written if "forecast" in p.name
    )
    assert inits and max(inits) == np.datetime64("2025-02-01T12:00")
    assert not any("20250202" in p.name for p in written if "analysis" in p.name)
    assert main(["nightly", "--config", str(cfg), "--day", str(day), "-q"]) == 0

    def today():
        d = pd.read_csv(tmp_path / "out" / "decisions.csv", dtype=str, keep_default_na=False)
        return d[d["day"].str.startswith(str(day))].set_index("lead_h").sort_index()

    before = today()
    issued = before[before["decision"] != "no-data"]
    assert set(issued.index) == {"18", "42"} and set(issued["actual_success"]) == {"pending"}
    assert before.loc["6", "decision"] == "no-data"  # its run (00 UTC on D) not yet usable

    assert main(["nightly", "--config", str(cfg), "--fetch", "--day", str(day), "-q"]) == 0
    after = today()
    assert sorted(after.index, key=int) == ["6", "18", "42"]
    kept = after.loc[issued.index]
    assert (kept["decision"] == issued["decision"]).all()
    assert (kept["issued_at"] == issued["issued_at"]).all()
    assert set(kept["actual_success"]) <= {"success", "failure"}


def test_refuses_to_fetch_into_a_synthetic_world(capsys):
    assert main(["fetch", "--config", str(ROOT / "configs" / "tiny.toml"), "--dry-run"]) == 2
    assert "data.synthetic: expected false" in capsys.readouterr().err


def test_progress_line_counts_bytes_and_time_left(monkeypatch):
    from pipeline.report import ByteProgress

    clock = iter([100.0, 110.0, 110.0, 200.0, 210.0])
    monkeypatch.setattr("pipeline.report.time.monotonic", lambda: next(clock))
    bar = ByteProgress(Reporter(-1), 40e6, "fetch")
    bar.expect(5_000_000)  # a planned total is not changed by what the answers announce
    bar.add(10_000_000)  # 10 MB in 10 s: 1 MB/s, 30 MB left
    assert bar.line().endswith("10.0/40.0 MB 1.0 MB/s eta   30 s")
    bar.files(10)
    bar.file_done()
    assert bar.line().endswith("eta   30 s, 1/10 files")
    announced = ByteProgress(Reporter(-1), None, "fetch soundings")  # no sizes published
    announced.expect(30_000_000)  # the Content-Length of two answers as they start
    announced.expect(10_000_000)
    announced.add(10_000_000)
    assert announced.line().endswith("10.0/40.0 MB 1.0 MB/s eta   30 s")


def test_a_run_not_yet_disseminated_is_one_line(tmp_path, capsys):
    cfg = fetch_config(tmp_path, "http://127.0.0.1:9")
    tomorrow = dt.date.today() + dt.timedelta(days=1)
    assert main(["fetch", "--config", str(cfg), "--what", "forecast", "--day", str(tomorrow)]) == 2
    err = capsys.readouterr().err.strip()
    assert "is not in the archive yet" in err and "6 h after its init" in err


def test_cds_delivery_is_cropped_to_the_rules_hours(tmp_path, monkeypatch):
    """What the CDS delivers for the request (a file in its 2024 netCDF naming, written here
    by a stand-in for cdsapi.Client.retrieve) goes through the readers into the day's file,
    keeping the coverage rule's hours only."""
    import types

    from pipeline.io.readers import open_analysis
    from pipeline.io.writers import write_era5_analysis
    from tests.fetch.fetch_servers import on_levels

    day = dt.date(2025, 1, 12)
    an = on_levels(tiny_analysis().sel(time=str(day)), ERA5_LEVELS)  # 00..09 UTC delivered
    asked = []

    class Client:
        def __init__(self, url=None, key=None, quiet=False):
            asked.append(url)

        def retrieve(self, dataset, request, target):
            asked.append((dataset, request))
            write_era5_analysis(an, target, naming="new", pack=True)

    monkeypatch.setitem(sys.modules, "cdsapi", types.SimpleNamespace(Client=Client))
    monkeypatch.setenv("CDSAPI_URL", "https://cds.example/api")
    monkeypatch.setenv("CDSAPI_KEY", "test-key")
    cfg = fetch_config(tmp_path, "http://127.0.0.1:9", fetch={"analysis": "cds"})
    assert main(["fetch", "--config", str(cfg), "--what", "analysis", "--day", str(day), "-q"]) == 0
    dataset, request = asked[1]
    assert dataset == "reanalysis-era5-pressure-levels" and request["day"] == ["12"]
    got = open_analysis(str(tmp_path / "data" / "analysis_era5_20250112.nc")).load()
    want = an.sel(time=got["time"])
    assert got.sizes["time"] == 9 and str(got["time"].values[-1])[:13] == "2025-01-12T08"
    assert (
        "Copernicus"
        in xr.open_dataset(tmp_path / "data" / "analysis_era5_20250112.nc").attrs["license"]
    )
    np.testing.assert_allclose(got["u"].values, want["u"].values, atol=2e-3)


def test_cds_requests_split_at_a_month_boundary(tmp_path):
    """A launch at 03 UTC on 1 February with a 6-h sounding lead needs 31 January 21 UTC: two
    CDS requests (the API's year/month/day lists are a product), on the grid asked for."""
    cfg = load_config(
        tiny_config(
            tmp_path / "c.toml",
            schedule=DAYS | {"launch_hour_utc": 3},
            fetch={"analysis": "cds", "forecast": "none", "cds_grid_deg": 0.5},
            data={
                "analysis": str(tmp_path / "d/analysis_*.nc"),
                "forecast": str(tmp_path / "d/forecast_*.nc"),
                "synthetic": False,
            },
        )
    )
    (req,) = session.plan_all(cfg, needs_of(cfg, dt.date(2025, 2, 1)), ("analysis",))["cds"]
    jan, feb = cds_requests(req)
    assert (jan["month"], jan["day"], jan["time"]) == (["01"], ["31"], ["21:00", "22:00", "23:00"])
    assert (feb["month"], feb["day"], feb["time"][0]) == (["02"], ["01"], "00:00")
    assert jan["grid"] == [0.5, 0.5] and feb["area"] == jan["area"]
    # 17 x 17 points at 0.5 deg instead of 33 x 33
    assert req.estimated_bytes == len(req.times_s) * len(req.levels_hpa) * 4 * 17 * 17 * 2
