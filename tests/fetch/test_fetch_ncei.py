"""`fetch` from NCEI's THREDDS NetCDF Subset Service (DESIGN 4.6), against the NCSS server of
:mod:`tests.fetch.ncss_server` on 127.0.0.1: the archive's layout and fallbacks, answers checked
before they become files, holdings checked before a fetch, the files the stages read."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pipeline.cli import main
from pipeline.config import load_config
from pipeline.fetch import ncei, ncei_analysis, session
from pipeline.fetch.download import Downloader, retry_after_s
from pipeline.fetch.needs import needs_of
from pipeline.report import Reporter
from tests.conftest import assert_same_trajectories, tiny_config
from tests.fetch.fetch_servers import SHIFT, shared_zarr, tiny_analysis, tiny_forecast
from tests.fetch.ncss_server import Archive, serve_ncss
from tests.fetch.test_fetch import DAYS, ERA5_LEVELS, THREE_LEADS, fetch_config
from tests.paused_cli import CliProcess

pytestmark = pytest.mark.usefixtures("quick_backoff")

THREDDS = pytest.mark.xdist_group("thredds")
"""The tests of :func:`thredds` stay on one xdist worker: the fixture runs once."""


@pytest.fixture(scope="module")
def thredds(tmp_path_factory):
    """The NCSS server of the shifted tiny world, and an ARCO-like store of its analyses."""
    arco = shared_zarr(tmp_path_factory, ERA5_LEVELS)
    archive = Archive(tiny_forecast(), tiny_analysis())
    with serve_ncss(archive) as (srv, url):
        yield archive, srv, url, arco


def ncei_config(folder: Path, url: str, arco: Path, **sections) -> Path:
    fetch = {"forecast": "ncei", "ncei_url": url} | sections.pop("fetch", {})
    return fetch_config(folder, "http://127.0.0.1:9", arco, fetch=fetch, **sections)


def data_requests(srv) -> list[str]:
    return [p for p, q in srv.log if q]


def test_urls_follow_the_archives_layout(tmp_path):
    """The forecast path of a 2008 run and of a 2024 run (trees in the era's order, both
    service spellings), the analysis names of both trees, and the query of DESIGN 4.6."""
    t_old = float(np.datetime64("2008-01-10T12:00", "s").astype("int64"))
    t_new = float(np.datetime64("2024-12-31T00:00", "s").astype("int64"))
    old = ncei.candidate_urls(ncei.NCEI, "https://x/thredds", "forecast", t_old, 66 * 3600.0, "q")
    assert old[0] == (
        "https://x/thredds/ncss/grid/model-gfs-004-files-old/200801/20080110/"
        "gfs_4_20080110_1200_066.grb2?q"
    )
    assert old[1].startswith("https://x/thredds/ncss/model-gfs-004-files-old/")
    assert "/model-gfs-004-files/" in old[2]
    new = ncei.candidate_urls(ncei.NCEI, "https://x/thredds", "analysis", t_new, 0.0, "q")
    assert new[0].endswith("/model-gfs-g4-anl-files/202412/20241231/gfs_4_20241231_0000_000.grb2?q")
    assert new[2].endswith("-old/202412/20241231/gfsanl_4_20241231_0000_000.grb2?q")
    cfg = load_config(ncei_config(tmp_path, "https://x/thredds", tmp_path / "a.zarr"))
    (req, *_) = ncei.plan(needs_of(cfg), cfg.fetch)
    query = req.urls[0].split("?", 1)[1]
    assert query.startswith(
        "var=u-component_of_wind_isobaric&var=v-component_of_wind_isobaric"
        "&var=Temperature_isobaric&var=Geopotential_height_isobaric"
    )
    assert "north=43.93&south=35.93&west=5.7&east=13.7" in query and "accept=netcdf4" in query
    # 16 x 16 points at 0.5 deg (36..43.5 N, 6..13.5 E), 41 levels since GFS v16, float32
    assert req.estimated_bytes == len(req.steps_s) * (12_000 + 4 * 41 * 256 * 4)
    assert ncei.level_count(np.datetime64("2010-01-01").astype(object)) == 26
    rda_cfg = load_config(
        ncei_config(
            tmp_path / "r",
            "https://x/thredds",
            tmp_path / "a.zarr",
            fetch={"forecast": "rda", "rda_url": "https://y/thredds"},
        )
    )
    (run, *_) = session.plan_all(rda_cfg, needs_of(rda_cfg), ("forecast",))["rda"]
    assert run.urls[0].startswith(
        "https://y/thredds/ncss/grid/files/g/d084001/2025/20250108/gfs.0p25.2025010812.f042.grib2?"
    )
    assert run.dest.name == "forecast_rda_gfs0p25_2025010812.nc"
    # 32 x 32 points at 0.25 deg (36..43.75 N, 5.75..13.5 E)
    assert run.estimated_bytes == len(run.steps_s) * (12_000 + 4 * 41 * 32 * 32 * 4)


def test_retry_after_and_checked_answers():
    assert retry_after_s("7") == 7.0 and retry_after_s("86400") == 300.0
    assert retry_after_s("Wed, 21 Oct 2015 07:28:10 GMT", now_s=1445412480.0) == 10.0
    assert retry_after_s(None) is None and retry_after_s("soon") is None
    with pytest.raises(ncei.Unusable, match="not netCDF .*<html>"):
        ncei.check_netcdf(b"<html><body>Error</body></html>")


@THREDDS
def test_fetched_forecasts_give_the_tiny_worlds_trajectories(thredds, tmp_path, capsys):
    """Through 404 fallbacks, a 503 with Retry-After, an HTML page with status 200, a cut
    transfer and a truncated file (all retried, none written): build-db on the fetched
    files equals build-db on the tiny world's; a second fetch sends no data request."""
    archive, srv, url, arco = thredds
    cfg_path = ncei_config(tmp_path, url, arco)
    srv.log.clear()
    srv.faults.update(
        {
            "-old/202501/20250108/gfs_4_20250108_1200_042.grb2": ["503"],
            "-old/202501/20250111/gfs_4_20250111_1200_018.grb2": ["html", "cut"],
            "files/202501/20250130/gfs_4_20250130_1200_042.grb2": ["short"],
        }
    )
    t0 = time.monotonic()
    assert main(["fetch", "--config", str(cfg_path), "--jobs", "3", "-q"]) == 0
    assert time.monotonic() - t0 >= 1.0  # Retry-After: 1 was honoured
    assert not any(srv.faults.values())
    cfg = load_config(cfg_path)
    plan = ncei.plan(needs_of(cfg), cfg.fetch)
    steps = sum(len(r.steps_s) for r in plan)
    requests = data_requests(srv)
    # each step once, 4 retries, and for runs before SPLIT two 404s (the new tree, spelled
    # /ncss/grid/ and /ncss/) before the old tree
    before = sum(len(r.steps_s) for r in plan if r.times_s[0] < 1736640000.0)
    assert len(requests) == steps + 4 + 2 * before
    files = sorted((tmp_path / "data").glob("forecast_ncei_gfs4_*.nc"))
    assert len(files) == len(plan)
    with xr.open_dataset(files[0]) as ds:
        assert "ncss/grid/model-gfs-004-files-old" in ds.attrs["source_url"]
        assert "public domain" in ds.attrs["license"]
        assert ds.attrs["fetch_steps_h"] == " ".join(f"{s / 3600:g}" for s in plan[0].steps_s)
        assert ds.attrs["fetch_region"] == "35.93 43.93 5.7 13.7"

    srv.log.clear()
    assert main(["fetch", "--config", str(cfg_path), "-q"]) == 0
    assert data_requests(srv) == []
    assert main(["fetch", "--config", str(cfg_path), "--dry-run", "--json"]) == 0
    plan_json = json.loads(capsys.readouterr().out)
    by = {s["source"]: s for s in plan_json["sources"]}
    assert by["ncei"] | {"estimated_bytes": 0} == {
        "source": "ncei",
        "kind": "forecast",
        "requests": 0,
        "files": 0,
        "files_planned": len(plan),
        "estimated_bytes": 0,
        "first_day": "2025-01-08",
        "last_day": "2025-02-02",
        "needs_key": False,
    }
    assert data_requests(srv) == []

    from pipeline.stages import build_db

    rep = Reporter(-1)
    build_db.run(cfg, rep)
    tiny = tiny_config(  # the tiny world's own files, as they are (not written again)
        tmp_path / "tiny" / "tiny.toml",
        schedule={k: v.replace(year=2005) for k, v in DAYS.items()} | THREE_LEADS["schedule"],
        synthetic=THREE_LEADS["synthetic"],
        data={"synthetic": False},
    )
    build_db.run(load_config(tiny), rep)
    # float32 answers: about 1e-6 deg
    assert_same_trajectories(tmp_path / "out", tmp_path / "tiny" / "out", SHIFT, atol_deg=2e-5)


@THREDDS
def test_dry_run_sends_nothing_and_counts_requests(thredds, tmp_path, capsys):
    archive, srv, url, arco = thredds
    cfg_path = ncei_config(tmp_path, url, arco, fetch={"analysis": "ncei"})
    srv.log.clear()
    assert main(["fetch", "--config", str(cfg_path), "--dry-run", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert srv.log == [] and not (tmp_path / "data").exists()
    an = next(s for s in got["sources"] if s["source"] == "ncei-analysis")
    # 6 launch days x (00, 06, 12 UTC): launch 06 UTC - 6 h to the end of the ascent
    assert (an["kind"], an["files"], an["requests"], an["needs_key"]) == ("analysis", 6, 18, False)
    assert got["total_bytes"] == sum(s["estimated_bytes"] for s in got["sources"])
    assert main(["fetch", "--config", str(cfg_path), "--dry-run"]) == 0
    assert "ncei-analysis: 6 files (0 present, 6 to fetch), 18 requests" in capsys.readouterr().out


@THREDDS
def test_analyses_six_hourly_from_the_other_spelling(thredds, tmp_path):
    """Analyses at 00, 06 and 12 UTC from ``/ncss/`` (the server has no ``/ncss/grid/`` for
    them), ``gfsanl_4`` names in the old tree: the tiny world's values, in ERA5 conventions."""
    from pipeline.io.readers import open_analysis

    archive, srv, url, arco = thredds
    cfg_path = ncei_config(tmp_path, url, arco, fetch={"analysis": "ncei", "forecast": "none"})
    srv.log.clear()
    assert main(["fetch", "--config", str(cfg_path), "--day", "2025-01-11", "-q"]) == 0
    paths = [p for p, _ in srv.log]
    assert (
        "/thredds/ncss/model-gfs-g4-anl-files-old/202501/20250111/gfsanl_4_20250111_0600_000.grb2"
        in paths
    )
    got = open_analysis(str(tmp_path / "data" / "analysis_ncei_gfsanl4_20250111.nc")).load()
    hours = got["time"].values.astype("datetime64[h]").astype(int) % 24
    assert list(hours) == [0, 6, 12]
    want = tiny_analysis().sel(time=got["time"].values[:2], lat=got["lat"], lon=got["lon"])
    common = np.intersect1d(got["level"].values, want["level"].values)
    assert common.size >= 10
    for name, tol in (("u", 1e-5), ("t", 1e-4), ("zg", 1e-2)):
        np.testing.assert_allclose(
            got[name].sel(level=common).values[:2],
            want[name].sel(level=common).values,
            atol=tol,
            err_msg=name,
        )


@THREDDS
def test_more_need_fetches_only_what_is_missing(thredds, tmp_path):
    """Files holding the first step of each run only (as a config with a shorter flight
    leaves them): the next fetch asks for the missing steps alone, and its files equal a
    fetch from scratch."""
    import dataclasses

    archive, srv, url, arco = thredds
    one_day = ["--what", "forecast", "--day", "2025-01-13", "-q"]
    cfg = load_config(ncei_config(tmp_path / "a", url, arco))
    plan = ncei.plan(needs_of(cfg, dt_day("2025-01-13")), cfg.fetch)
    dl = Downloader()
    for req in plan:
        ncei.fetch(dataclasses.replace(req, steps_s=req.steps_s[:1], urls=req.urls[:1]), dl)
    srv.log.clear()
    assert main(["fetch", "--config", str(cfg.path), *one_day]) == 0
    asked = {p.rsplit("/", 1)[1] for p in data_requests(srv)}  # over the trees' fallbacks
    assert asked == {u.split("?")[0].rsplit("/", 1)[1] for req in plan for u in req.urls[1:]}
    fresh = ncei_config(tmp_path / "b", url, arco)
    assert main(["fetch", "--config", str(fresh), *one_day]) == 0
    assert_same_files(tmp_path / "a" / "data", tmp_path / "b" / "data", exact=False)


@THREDDS
def test_a_run_the_archive_lacks_is_a_listed_gap(thredds, tmp_path, capsys):
    """The tiny world's last run is 2025-02-05 00 UTC: of the day after, the runs fc-06 and
    fc-18 are gaps, listed; the other (fc-42) is written."""
    archive, srv, url, arco = thredds
    cfg = ncei_config(tmp_path, url, arco)
    args = ["fetch", "--config", str(cfg), "--what", "forecast", "--day", "2025-02-06"]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "fetch: 2 files not in the archive" in err and "gfs_4_20250206_0000_006.grb2" in err
    assert len(list((tmp_path / "data").glob("*.nc"))) == 1
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())["stages"]["fetch"]
    assert [Path(p).name for p in manifest["sources"]["ncei"]["not_in_archive"]] == [
        "forecast_ncei_gfs4_2025020512.nc",
        "forecast_ncei_gfs4_2025020600.nc",
    ]
    gone = ncei_config(tmp_path / "x", url + "/nowhere", arco)
    assert (
        main(["fetch", "--config", str(gone), "--what", "forecast", "--day", "2025-01-13", "-q"])
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "none in the archive" in err and "HTTP 404" in err


def test_killed_fetch_resumes_to_identical_files(tmp_path):
    """kill -9 midway leaves only complete files; the rerun completes them, identical to an
    uninterrupted fetch (but the retrieval time)."""
    one_day = ["--what", "forecast", "--day", "2025-01-13", "--jobs", "2", "-q"]
    with serve_ncss(Archive(tiny_forecast(), tiny_analysis()), delay_s=0.15) as (srv, url):
        cfg = ncei_config(tmp_path / "killed", url, tmp_path / "no.zarr")
        proc = CliProcess("fetch", "--config", str(cfg), *one_day, log_dir=tmp_path / "logs")
        data = tmp_path / "killed" / "data"
        deadline = time.monotonic() + 60
        while len(list(data.glob("*.nc"))) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        proc.kill()
        proc.wait()
        partial = sorted(data.glob("*.nc"))
        assert 0 < len(partial) < 6
        srv.delay_s = 0.0
        assert main(["fetch", "--config", str(cfg), *one_day]) == 0
        whole = ncei_config(tmp_path / "whole", url, tmp_path / "no.zarr")
        assert main(["fetch", "--config", str(whole), *one_day]) == 0
    assert not list(data.glob(".*.tmp"))
    assert_same_files(data, tmp_path / "whole" / "data")


def dt_day(text: str):
    import datetime as dt

    return dt.date.fromisoformat(text)


def assert_same_files(a: Path, b: Path, exact: bool = True) -> None:
    """The same files with the same values and attributes (but retrieval time and URL);
    ``exact`` False: values within float32 rounding (geopotential read back as height and
    written again)."""
    names = sorted(p.name for p in a.glob("*.nc"))
    assert names and names == sorted(p.name for p in b.glob("*.nc"))
    skip = {"retrieved_utc", "history", "source_url"}
    for name in names:
        with xr.open_dataset(a / name) as x, xr.open_dataset(b / name) as y:
            if exact:
                xr.testing.assert_identical(x.drop_attrs(), y.drop_attrs())
            else:
                xr.testing.assert_allclose(x.drop_attrs(), y.drop_attrs(), rtol=1e-6, atol=0)
            assert {k: v for k, v in x.attrs.items() if k not in skip} == {
                k: v for k, v in y.attrs.items() if k not in skip
            }


def test_sources_declare_their_facts():
    for name in session.SOURCES:
        module = session.source_module(name)
        assert module.KIND in ("analysis", "forecast") and module.UNIT
        assert isinstance(module.NEEDS_KEY, bool)
    assert session.source_of("analysis", "ncei") == ncei_analysis.NAME
    assert session.source_of("forecast", "ncei") == ncei.NAME
