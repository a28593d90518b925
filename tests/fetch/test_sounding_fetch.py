"""`fetch --what soundings` (pipeline.fetch.igra2, .wyoming) through siphon against a local HTTP
server on 127.0.0.1 that serves the services' real response formats, written here: IGRA2 v2
zipped station files at data/data-por/<id>-data.txt.zip (NCEI's layout and fixed-width
format) and the University of Wyoming service's TEXT:CSV (the header and 404 text siphon's own
recorded responses show)."""

from __future__ import annotations

import dataclasses
import datetime as dt
import io
import json
import re
import threading
import time
import zipfile
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import parse_qs, urlparse

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.config import load_config
from pipeline.constants import R_EARTH_M
from pipeline.errors import ConfigError, InputError
from pipeline.fetch.needs import needs_of
from pipeline.fetch.session import fetch_needs
from pipeline.io.soundings import read_soundings
from pipeline.report import Reporter
from tests.conftest import write_config
from tests.fetch.fetch_servers import running
from tests.io.test_soundings import _igra_raw_header, _igra_raw_level

pytest.importorskip("siphon")
from pipeline.fetch import igra2, wyoming  # noqa: E402
from pipeline.fetch import soundings as fetch_soundings  # noqa: E402

IGRA_ID = "ITM00016546"
WMO = "16546"
LAT, LON = 39.93, 9.70
WYOMING_HEADER = (
    "time,longitude,latitude,pressure_hPa,geopotential height_m,temperature_C,dew point "
    "temperature_C,ice point temperature_C,relative humidity_%,humidity wrt ice_%,mixing "
    "ratio_g/kg,wind direction_degree,wind speed_m/s"
)


def _igra_sounding(day: int, hour: int, rel: int) -> list[str]:
    """A 2005-01-<day> ascent: a uniform 10 m/s wind from the west (u = +10), ETIME given."""
    levels = [
        _igra_raw_level(0, 101300, 10, 120, 270, 100, lt="21"),
        _igra_raw_level(200, 85000, 1460, 40, 270, 100, lt="10"),  # 2 min 00 s
        _igra_raw_level(1000, 50000, 5570, -210, 270, 100, lt="10"),  # 10 min
        _igra_raw_level(3000, 20000, 11800, -560, 270, 100, lt="10"),  # 30 min
    ]
    return [_igra_raw_header(IGRA_ID, 2005, 1, day, hour, rel, len(levels), 399300, 97000), *levels]


def igra_zip() -> bytes:
    """The station's period-of-record file, zipped as NCEI serves it."""
    lines = _igra_sounding(2, 6, 515) + _igra_sounding(3, 12, 1115) + _igra_sounding(4, 6, 9999)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(f"{IGRA_ID}-data.txt", "\n".join(lines) + "\n")
    return buf.getvalue()


def wyoming_csv(release: str, moving: bool) -> str:
    """A TEXT:CSV answer: per level time, longitude, latitude (moving: the sonde's own,
    BUFR-era; else the station's), then the thermodynamic and wind columns."""
    t0 = np.datetime64(release)
    rows = []
    for k, (p, z, t) in enumerate([(1013.0, 10, 12.0), (850.0, 1460, 4.0), (500.0, 5570, -21.0)]):
        dt_s = 300 * k
        lon = LON + (
            np.rad2deg(8.0 * dt_s / (R_EARTH_M * np.cos(np.deg2rad(LAT)))) if moving else 0
        )
        when = str(t0 + np.timedelta64(dt_s if moving else 0, "s")).replace("T", " ")
        rows.append(
            f"{when},{lon:.4f},{LAT:.4f},{p:6.1f},{z:5d},{t:5.1f},{t - 5:5.1f},{t - 5:5.1f},"
            f" 70, 70, 5.00,270, 8.0"
        )
    return WYOMING_HEADER + "\n" + "\n".join(rows) + "\n"


WYOMING = {
    ("2005-01-02 06:00:00", WMO): wyoming_csv("2005-01-02T05:10:00", moving=True),
    ("2005-01-04 06:00:00", WMO): wyoming_csv("2005-01-04T05:20:00", moving=False),
}


class _Handler(BaseHTTPRequestHandler):
    """The two services; ``fail_first`` {path: n} answers 503 to the first n GETs of a path;
    ``delay_s`` holds each answer that long, ``most_at_once`` counts the GETs in flight."""

    requests: list[str] = []
    fail_first: dict[str, int] = {}
    delay_s = 0.0
    at_once = most_at_once = 0
    lock = threading.Lock()

    def do_GET(self):  # noqa: N802 (http.server's name)
        cls = type(self)
        with self.lock:
            cls.at_once += 1
            cls.most_at_once = max(cls.most_at_once, cls.at_once)
        try:
            time.sleep(self.delay_s)
            self._answer()
        finally:
            with self.lock:
                cls.at_once -= 1

    def _answer(self):
        url = urlparse(self.path)
        with self.lock:
            type(self).requests.append(self.path)
            if self.fail_first.get(url.path, 0) > 0:
                self.fail_first[url.path] -= 1
                return self._send(503, b"Service Unavailable", "text/plain")
        if url.path == f"/igra/data/data-por/{IGRA_ID}-data.txt.zip":
            return self._send(200, igra_zip(), "application/zip")
        if url.path == "/wsgi/sounding":
            q = {k: v[0] for k, v in parse_qs(url.query).items()}
            body = WYOMING.get((q.get("datetime"), q.get("id")))
            if q.get("type") == "TEXT:CSV" and body is not None:
                return self._send(200, body.encode(), "text/csv")
            text = f"Unable to retrieve the data for {q.get('id')} at {q.get('datetime')}.\n"
            return self._send(404, text.encode(), "text/plain; charset=UTF-8")
        return self._send(404, b"Not Found", "text/plain")

    def _send(self, status: int, body: bytes, ctype: str):
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args):
        pass


@pytest.fixture
def server():
    """The two services on a free port of 127.0.0.1, stopped after the test."""
    _Handler.requests, _Handler.fail_first, _Handler.delay_s = [], {}, 0.0
    with running(ThreadingHTTPServer(("127.0.0.1", 0), _Handler)) as base:
        yield base


def _cfg(tmp_path: Path, base: str, source: str, station: str, **sections):
    """A config fetching the soundings of ``station`` from the test services; its launch
    days are THREE_DAYS unless ``schedule`` says otherwise."""
    path = write_config(
        tmp_path / "c.toml",
        schedule=THREE_DAYS | sections.pop("schedule", {}),
        data={"soundings": "soundings/*.nc"} | sections.pop("data", {}),
        fetch={
            "soundings": source,
            "station": station,
            "igra2_url": f"{base}/igra",
            "wyoming_url": f"{base}/wsgi",
            "sounding_tolerance_h": 3.0,
        }
        | sections.pop("fetch", {}),
        **sections,
    )
    return load_config(path)


THREE_DAYS = {  # the launch days 2, 3 (history) and 4 January 2005 (campaign)
    "history_start": "2005-01-02",
    "history_end": "2005-01-03",
    "campaign_start": "2005-01-04",
    "campaign_end": "2005-01-04",
}


def _rep():
    return Reporter(0, stream=io.StringIO())


def _run(cfg, rep, day=None, dry_run=False, jobs=1):
    """`fetch --what soundings` on the config's days (or ``day``): the written paths."""
    return fetch_needs(cfg, rep, what=("soundings",), day=day, dry_run=dry_run, jobs=jobs)


def test_igra2_nearest_ascent_per_day_and_missing_days(tmp_path, server):
    cfg = _cfg(tmp_path, server, "igra2", IGRA_ID)
    rep = _rep()
    written = _run(cfg, rep, jobs=2)
    folder = tmp_path / "soundings"
    assert written == [folder / f"{IGRA_ID}_20050102.nc", folder / f"{IGRA_ID}_20050104.nc"]
    # 2005-01-03: the only ascent was released 11:15, 5.25 h from the 06 UTC launch
    assert "2005-01-03 (no ascent within 3 h of the launch)" in rep.stream.getvalue()
    assert _Handler.requests == [f"/igra/data/data-por/{IGRA_ID}-data.txt.zip"]
    (s,) = read_soundings(written[0])
    assert s.format == "cf-trajectory" and s.station == IGRA_ID
    assert s.launch_time == np.datetime64("2005-01-02T05:15", "ns")  # RELTIME 0515
    assert s.positions.startswith("reconstructed from the reported winds over the elapsed")
    tr = s.track
    # ETIME 30 min 00 s at the top; u = +10 m/s: east by 18 km, no north
    assert (tr.time[-1] - tr.time[0]) / np.timedelta64(1, "s") == 1800.0
    east_m = np.deg2rad(tr.lon[-1] - 9.70) * R_EARTH_M * np.cos(np.deg2rad(39.93))
    assert east_m == pytest.approx(18_000.0, rel=1e-4) and tr.lat[-1] == pytest.approx(39.93)
    np.testing.assert_allclose(s.profile.u, 10.0, atol=1e-9)
    (s4,) = read_soundings(written[1])
    assert s4.launch_time == np.datetime64("2005-01-04T06:00", "ns")  # RELTIME 9999: nominal
    # idempotent: present days are neither fetched nor requested again
    _Handler.requests.clear()
    for day in (dt.date(2005, 1, 2), dt.date(2005, 1, 4)):
        assert _run(cfg, _rep(), day=day) == []
    assert _Handler.requests == []


def test_igra2_unknown_station_is_one_line(tmp_path, server):
    cfg = _cfg(tmp_path, server, "igra2", "XXM00000000")
    with pytest.raises(InputError, match=r"station 'XXM00000000': no IGRA2 station file .*404"):
        _run(cfg, _rep())
    assert not (tmp_path / "soundings").exists()


def test_wyoming_measured_and_reconstructed_positions(tmp_path, server):
    cfg = _cfg(tmp_path, server, "wyoming", WMO)
    rep = _rep()
    written = _run(cfg, rep, jobs=2)
    assert [p.name for p in written] == [f"{WMO}_20050102.nc", f"{WMO}_20050104.nc"]
    assert "2005-01-03" in rep.stream.getvalue()
    asked = [parse_qs(urlparse(r).query)["datetime"][0] for r in _Handler.requests]
    assert "2005-01-03 06:00:00" in asked and all(a[11:13] in ("06", "00", "12") for a in asked)
    (moving,) = read_soundings(written[0])
    assert moving.positions == "measured"
    assert moving.launch_time == np.datetime64("2005-01-02T05:10", "ns")
    east_m = np.deg2rad(moving.track.lon[-1] - LON) * R_EARTH_M * np.cos(np.deg2rad(LAT))
    assert east_m == pytest.approx(8.0 * 600.0, abs=10.0)  # the CSV's 4-decimal longitudes
    (still,) = read_soundings(written[1])
    assert "nominal 5 m/s ascent" in still.positions
    # from the west at 8 m/s over (z_top - z_0) / 5 m/s
    t_top = (still.track.altitude_m[-1] - still.track.altitude_m[0]) / 5.0
    east_m = np.deg2rad(still.track.lon[-1] - LON) * R_EARTH_M * np.cos(np.deg2rad(LAT))
    assert east_m == pytest.approx(8.0 * t_top, rel=1e-6)


def test_wyoming_unknown_station_and_dry_run(tmp_path, server, capsys):
    cfg = _cfg(tmp_path, server, "wyoming", "99999")
    with pytest.raises(InputError, match=r"station '99999': the Wyoming service .* no ascent"):
        _run(cfg, _rep(), jobs=2)
    _Handler.requests.clear()
    assert _run(cfg, _rep(), dry_run=True, jobs=2) == []
    plan = capsys.readouterr().out
    assert _Handler.requests == [] and "3 days, 0 present, 3 to fetch" in plan
    assert f"at most 3 requests to {server}/wsgi" in plan  # 06 UTC only: 00, 12 are 6 h off


def test_fetched_soundings_are_verified(tmp_path, server):
    """verify-sounding reads what fetch wrote, from [data] soundings when no --sounding is
    given; the sonde's own winds along its reconstructed track reproduce it."""
    from pipeline.stages import verify_sounding as vs

    cfg = _cfg(tmp_path, server, "igra2", IGRA_ID)
    _run(cfg, _rep())
    written = vs.run(cfg.with_out(tmp_path / "out"), _rep(), wind="sounding")
    assert tmp_path / "out" / "verify" / f"{IGRA_ID}_20050102.csv" in written
    assert tmp_path / "out" / "verify" / "summary.csv" in written


def test_data_soundings_key(tmp_path):
    cfg = load_config(write_config(tmp_path / "c.toml"))
    assert cfg.data.soundings == ""
    with pytest.raises(ConfigError, match=r"\[data\] soundings: empty"):
        fetch_soundings.sounding_folder(needs_of(cfg).soundings_pattern)
    bad = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, soundings="s/*.txt"))
    with pytest.raises(ConfigError, match="would not match the files fetch writes"):
        fetch_soundings.sounding_folder(needs_of(bad).soundings_pattern)


# ----------------------------------------------------------------------------- the command

REAL = {  # a real-data config whose launch days are 2 January (history) and 4 January 2005
    "schedule": {
        "history_start": "2005-01-02",
        "history_end": "2005-01-02",
        "campaign_start": "2005-01-04",
        "campaign_end": "2005-01-04",
    },
    "data": {"synthetic": False},
}


def _fetch(cfg, *args) -> int:
    return main(["fetch", "--config", str(cfg.path), *args])


def _manifest(tmp_path) -> dict:
    return json.loads((tmp_path / "out" / "manifest.json").read_text())["stages"]["fetch"]


def test_fetch_command_retries_503_records_and_fetches_nothing_twice(
    tmp_path, server, capsys, quick_backoff
):
    """`fetch --what soundings` end to end: the zip answered 503 twice is fetched on the
    third try through the shared downloader; the days' files and the manifest's fetch entry
    are written; the dry-run says the zip is the station's whole record; a second run asks
    nothing."""
    cfg = _cfg(tmp_path, server, "igra2", IGRA_ID, output={"dir": str(tmp_path / "out")}, **REAL)
    zip_path = f"/igra/data/data-por/{IGRA_ID}-data.txt.zip"
    assert _fetch(cfg, "--what", "soundings", "--dry-run") == 0
    plan = capsys.readouterr().out
    assert f"2 days, 0 present, 2 to fetch: 1 request, {server}{zip_path}" in plan
    assert "one zip per station holding its whole record" in plan and _Handler.requests == []
    _Handler.fail_first = {zip_path: 2}
    assert _fetch(cfg, "--what", "soundings") == 0
    assert _Handler.requests == [zip_path] * 3
    folder = tmp_path / "soundings"
    assert sorted(p.name for p in folder.iterdir()) == [
        f"{IGRA_ID}_20050102.nc",
        f"{IGRA_ID}_20050104.nc",
    ]
    assert "fetch: 2 files written, " in capsys.readouterr().err
    entry = _manifest(tmp_path)
    assert entry["bytes_downloaded"] == len(igra_zip()) and entry["sources"] == {}
    record = entry["soundings"]
    assert (record["source"], record["station"], record["url"]) == (
        "igra2",
        IGRA_ID,
        f"{server}/igra",
    )
    assert (record["days"], record["fetched"], record["missing"]) == (2, 2, {})
    _Handler.requests.clear()
    assert _fetch(cfg, "--what", "soundings") == 0
    assert _Handler.requests == [] and "2 present, 0 to fetch: nothing" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("source", "station", "expected"),
    [
        ("igra2", "XXM00000000", r"station 'XXM00000000': no IGRA2 station file .*\(HTTP 404\)"),
        ("wyoming", "99999", r"station '99999': the Wyoming service .* no ascent of it on any"),
    ],
)
def test_fetch_command_unknown_station_is_one_line(
    tmp_path, server, capsys, source, station, expected
):
    cfg = _cfg(tmp_path, server, source, station, output={"dir": str(tmp_path / "out")}, **REAL)
    assert _fetch(cfg, "--what", "soundings", "-q") == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("error: ")
    assert re.search(expected, err) and not (tmp_path / "soundings").exists()


def test_fetch_without_what_fetches_what_the_config_names(tmp_path, server, capsys, quick_backoff):
    """No --what: analysis and forecast "none", soundings "wyoming": only the soundings are
    fetched (one 503 retried), and the fetch entry has no gridded source."""
    fetch = {"analysis": "none", "forecast": "none"}
    cfg = _cfg(
        tmp_path, server, "wyoming", WMO, fetch=fetch, output={"dir": str(tmp_path / "out")}, **REAL
    )
    _Handler.fail_first = {"/wsgi/sounding": 1}
    assert _fetch(cfg) == 0
    assert len(_Handler.requests) == 3  # 503, then 2 January 06 UTC, then 4 January 06 UTC
    assert sorted(p.name for p in (tmp_path / "soundings").iterdir()) == [
        f"{WMO}_20050102.nc",
        f"{WMO}_20050104.nc",
    ]
    entry = _manifest(tmp_path)
    assert entry["sources"] == {} and entry["soundings"]["fetched"] == 2
    assert entry["bytes_downloaded"] == sum(len(b.encode()) for b in WYOMING.values())


def test_a_day_without_an_ascent_is_asked_again_after_a_day(tmp_path, server):
    """2005-01-03 has no ascent within the tolerance: the manifest remembers the miss with
    the time it was asked; the next run does not ask for it; a day later it does."""
    from pipeline.io.atomic import write_json_atomic

    cfg = _cfg(tmp_path, server, "igra2", IGRA_ID, output={"dir": str(tmp_path / "out")})
    _run(cfg, _rep())
    miss = _manifest(tmp_path)["soundings"]["missing"]["2005-01-03"]
    assert miss["why"] == "no ascent within 3 h of the launch"
    asked = dt.datetime.fromisoformat(miss["asked_utc"])
    assert abs((dt.datetime.now(dt.UTC) - asked).total_seconds()) < 60
    _Handler.requests.clear()
    rep = _rep()
    assert _run(cfg, rep) == []
    assert _Handler.requests == []
    assert "1 days found without an ascent less than 24 h ago" in rep.stream.getvalue()
    path = tmp_path / "out" / "manifest.json"
    manifest = json.loads(path.read_text())
    day_before = (asked - dt.timedelta(hours=25)).isoformat()
    manifest["stages"]["fetch"]["soundings"]["missing"]["2005-01-03"]["asked_utc"] = day_before
    write_json_atomic(path, manifest)
    assert _run(cfg, _rep()) == []
    assert _Handler.requests == [f"/igra/data/data-por/{IGRA_ID}-data.txt.zip"]
    assert _manifest(tmp_path)["soundings"]["missing"]["2005-01-03"]["asked_utc"] > day_before


# ----------------------------------------------------------------------------- one downloader


def test_dry_run_lists_the_sounding_source_like_the_others(tmp_path, server, capsys):
    """`fetch --dry-run --json`: the sounding source with its kind, requests (one station zip;
    one synoptic hour per day), files (one per day), bytes, days and no key; nothing asked."""
    out = {"dir": str(tmp_path / "out")}
    for source, station, requests, each in (
        ("igra2", IGRA_ID, 1, igra2.ZIP_BYTES),
        ("wyoming", WMO, 2, 2 * wyoming.CSV_BYTES),
    ):
        cfg = _cfg(tmp_path / source, server, source, station, output=out, **REAL)
        assert _fetch(cfg, "--what", "soundings", "--dry-run", "--json") == 0
        plan = json.loads(capsys.readouterr().out)
        assert plan == {
            "sources": [
                {
                    "source": source,
                    "kind": "soundings",
                    "requests": requests,
                    "files": 2,
                    "files_planned": 2,
                    "estimated_bytes": each,
                    "first_day": "2005-01-02",
                    "last_day": "2005-01-04",
                    "needs_key": False,
                }
            ],
            "total_bytes": each,
        }
        assert _fetch(cfg, "--what", "soundings", "--dry-run") == 0
        assert f"  {source}: soundings of station {station}: 2 days" in capsys.readouterr().out
    assert _Handler.requests == []
    assert not (tmp_path / "igra2" / "soundings").exists()


def test_soundings_go_through_the_shared_downloader_with_jobs(
    tmp_path, server, capsys, monkeypatch
):
    """Wyoming's days are requests of the one download: with --jobs 2 two days are asked at
    once, with --jobs 1 one at a time, every GET by the session's one Downloader."""
    from pipeline.fetch import session
    from pipeline.fetch.download import Downloader

    made: list[Downloader] = []

    class Counted(Downloader):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            made.append(self)

    monkeypatch.setattr(session, "Downloader", Counted)
    _Handler.delay_s = 0.3  # long enough for a second request to overlap the first
    for jobs, overlap in (("2", 2), ("1", 1)):
        folder = tmp_path / jobs
        cfg = _cfg(folder, server, "wyoming", WMO, output={"dir": str(folder / "out")}, **REAL)
        made.clear()
        _Handler.requests, _Handler.most_at_once = [], 0
        assert _fetch(cfg, "--what", "soundings", "--jobs", jobs, "-q") == 0
        assert _Handler.most_at_once == overlap and len(_Handler.requests) == 2
        (dl,) = made
        assert dl.requests == 2 and dl.bytes_read == sum(len(b.encode()) for b in WYOMING.values())
        assert sorted(p.name for p in (folder / "soundings").iterdir()) == [
            f"{WMO}_20050102.nc",
            f"{WMO}_20050104.nc",
        ]


def test_an_igra2_request_keeps_the_days_already_published(tmp_path, server):
    """The station zip's request at a time between two launch days: only the first day's
    file is asked for (an ascent is in the zip within two days), the other is not yet."""
    from pipeline.fetch import session

    cfg = _cfg(tmp_path, server, "igra2", IGRA_ID, **REAL)
    plans = session.plan_all(cfg, needs_of(cfg), ("soundings",))
    (req,) = plans["igra2"]
    assert [p.name for p in req.files] == [f"{IGRA_ID}_20050102.nc", f"{IGRA_ID}_20050104.nc"]
    now_s = dt.datetime(2005, 1, 5, tzinfo=dt.UTC).timestamp()
    (kept,), late = session.usable_now([req], cfg, now_s)
    assert late == 1 and kept.files == req.files[:1] and kept.urls == req.urls


def test_sounding_sources_declare_their_facts():
    from pipeline.fetch import session

    for name in session.SOUNDING_SOURCES:
        module = session.source_module(name)
        assert module.NAME == name and module.KIND == "soundings" and module.UNIT
        assert module.NEEDS_KEY is False and module.LATENCY_S > 0 and module.LICENCE
        assert session.source_of("soundings", name) == name
