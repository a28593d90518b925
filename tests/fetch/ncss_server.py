"""A THREDDS NetCDF Subset Service on 127.0.0.1 serving the tiny world (shifted by 20 years)
as NCEI serves GFS 0.5 deg: ``/thredds/ncss/grid/<tree>/YYYYMM/YYYYMMDD/<file>?var=...&north=
...&accept=netcdf4``, answered in netCDF-Java's CFGridWriter2 layout (levels in Pa under
per-variable coordinates isobaric, isobaric1, isobaric2 with different level sets; times
``time``/``time1`` in "Hour since <reftime>" with a scalar ``reftime``; latitudes north
first; longitudes 0..360 for forecasts, -180..180 for analyses; heights in gpm), netCDF-4
or netCDF-3 (the server's choice for some files, not always the request's).

Layout: forecast runs before SPLIT in ``model-gfs-004-files-old``, later ones in
``model-gfs-004-files``, under ``/ncss/grid/``; analyses under ``/ncss/`` only, as
``gfsanl_4_*`` in ``model-gfs-g4-anl-files-old`` before SPLIT and ``gfs_4_*_000`` after.
Faults: ``srv.faults[path suffix] = [kind, ...]`` answers the next GETs of matching paths
with "503" (Retry-After: 1), "html" (an HTML error page with status 200), "cut" (the
connection closes halfway through the announced body) or "short" (a complete transfer of a
truncated file).
"""

from __future__ import annotations

import contextlib
import datetime as dt
import http.server
import re
import tempfile
import threading
import urllib.parse
from pathlib import Path

import numpy as np
import xarray as xr

from pipeline.fetch.grib import NETCDF_LOCK
from pipeline.fetch.ncei import LEVELS_HPA
from tests.fetch.fetch_servers import on_levels, padded, running

SPLIT = dt.date(2025, 1, 12)
NAMES = {
    "u-component_of_wind_isobaric": ("u", "m/s", "isobaric", "time"),
    "v-component_of_wind_isobaric": ("v", "m/s", "isobaric", "time"),
    "Temperature_isobaric": ("t", "K", "isobaric1", "time"),
    "Geopotential_height_isobaric": ("zg", "gpm", "isobaric2", "time1"),
}
EXTRA_HPA = {"isobaric": (), "isobaric1": (15.0,), "isobaric2": (40.0, 15.0)}
"""Levels some variables have and others lack, as in real GFS files."""
FILE = re.compile(
    r"^/thredds/ncss/(?P<grid>grid/)?(?P<tree>[^/]+)/(?P<ym>\d{6})/(?P<ymd>\d{8})/"
    r"(?P<name>gfs(?:anl)?_4)_(?P=ymd)_(?P<hh>\d\d)00_(?P<fff>\d{3})\.grb2$"
)


class Archive:
    """The tiny world's forecasts and analyses on every level of the NCSS answers."""

    def __init__(self, fc: xr.Dataset, an: xr.Dataset):
        levels = sorted({*LEVELS_HPA, 40.0, 15.0}, reverse=True)
        self.fc = padded(on_levels(fc, levels)).load()
        self.an = padded(on_levels(an, levels)).load()

    def locate(self, m) -> tuple[str, np.datetime64, int] | None:
        """(kind, init or analysis time, step h) that a path names, or None (404)."""
        day = dt.datetime.strptime(m["ymd"], "%Y%m%d").date()
        old = day < SPLIT
        t = np.datetime64(f"{day}T{m['hh']}:00", "ns")
        step_h = int(m["fff"])
        if m["tree"].startswith("model-gfs-004-files"):
            if m["grid"] is None or m["name"] != "gfs_4" or m["tree"].endswith("-old") != old:
                return None
            if t not in self.fc["init"].values:
                return None
            if np.timedelta64(step_h, "h") not in self.fc["step"].values:
                return None
            return "forecast", t, step_h
        if m["tree"].startswith("model-gfs-g4-anl-files"):
            if m["grid"] is not None or m["tree"].endswith("-old") != old or step_h != 0:
                return None
            if m["name"] != ("gfsanl_4" if old else "gfs_4"):
                return None
            times = self.an["time"].values
            day_times = times[times.astype("datetime64[D]") == t.astype("datetime64[D]")]
            if day_times.size == 0:
                return None
            return "analysis", t, 0
        return None

    def answer(self, kind: str, t, step_h: int, query: dict) -> bytes:
        """One NCSS answer: the variables asked, cropped to the box (one point more on each
        side, as the server snaps to its grid), as CFGridWriter2 writes it."""
        if kind == "forecast":
            one = self.fc.sel(init=t, step=np.timedelta64(step_h, "h"))
            ref, valid = t, t + np.timedelta64(step_h, "h")
        else:
            times = self.an["time"].values
            day = times[times.astype("datetime64[D]") == t.astype("datetime64[D]")]
            one = self.an.sel(time=t if t in day else day.max())  # the tiny world ends at 09
            ref = valid = t
        north, south = float(query["north"][0]), float(query["south"][0])
        west, east = float(query["west"][0]), float(query["east"][0])
        lat, lon = one["lat"].values, one["lon"].values
        d = float(lat[1] - lat[0])
        rows = (lat >= south - d) & (lat <= north + d)
        cols = (lon >= west - d) & (lon <= east + d)
        one = one.isel(lat=rows, lon=cols).sortby("lat", ascending=False)
        lon_out = one["lon"].values % 360.0 if kind == "forecast" else one["lon"].values
        order = np.argsort(lon_out)
        netcdf4 = query["accept"][0] == "netcdf4" and not (kind == "forecast" and step_h % 6)
        import netCDF4

        with NETCDF_LOCK, tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "answer.nc"
            fmt = "NETCDF4" if netcdf4 else "NETCDF3_64BIT_OFFSET"
            with netCDF4.Dataset(path, "w", format=fmt) as nc:  # type: ignore[arg-type]
                nc.Conventions = "CF-1.6"
                nc.setncattr("History", "Translated to CF-1.0 Conventions by Netcdf-Java CDM")
                units = f"Hour since {str(ref)[:19]}Z"
                for name in ("time", "time1"):
                    nc.createDimension(name, 1)
                    tv = nc.createVariable(name, "f8", (name,))
                    tv.units, tv.standard_name = units, "time"
                    tv[:] = [(valid - ref) / np.timedelta64(1, "h")]
                rv = nc.createVariable("reftime", "f8", ())
                rv.units, rv.standard_name = units, "forecast_reference_time"
                rv.assignValue(0.0)
                nc.createDimension("lat", int(rows.sum()))
                nc.createDimension("lon", int(cols.sum()))
                la = nc.createVariable("lat", "f4", ("lat",))
                la.units = "degrees_north"
                la[:] = one["lat"].values
                lo = nc.createVariable("lon", "f4", ("lon",))
                lo.units = "degrees_east"
                lo[:] = lon_out[order]
                base = np.array(LEVELS_HPA, dtype=float)
                for coord, extra in EXTRA_HPA.items():
                    hpa = np.sort(np.concatenate([base, extra]))[::-1]
                    nc.createDimension(coord, hpa.size)
                    lv = nc.createVariable(coord, "f4", (coord,))
                    lv.units, lv.positive = "Pa", "down"
                    lv[:] = hpa * 100.0
                for name in query["var"]:
                    canon, unit, coord, tname = NAMES[name]
                    hpa = np.asarray(nc.variables[coord][:], dtype=float) / 100.0
                    cube = one[canon].sel(level=hpa * 100.0).values[:, :, order]
                    var = nc.createVariable(name, "f4", (tname, coord, "lat", "lon"))
                    var.units = unit
                    var.coordinates = "reftime"
                    var[:] = cube[None].astype(np.float32)
            return path.read_bytes()


class NcssServer(http.server.ThreadingHTTPServer):
    """The server, with the archive it serves, a log of (path, query) and the faults."""

    def __init__(self, archive: Archive, delay_s: float):
        super().__init__(("127.0.0.1", 0), NcssHandler)
        self.archive, self.delay_s = archive, delay_s
        self.lock = threading.Lock()
        self.log: list[tuple[str, str]] = []
        self.faults: dict[str, list[str]] = {}

    def handle_error(self, request, client_address):
        """A client killed mid-transfer is part of the tests."""


class NcssHandler(http.server.BaseHTTPRequestHandler):
    server: NcssServer

    server_version = "TestThredds/5"

    def log_message(self, *args):
        pass

    def do_GET(self):  # noqa: N802
        srv = self.server
        path, _, query = self.path.partition("?")
        with srv.lock:
            srv.log.append((path, query))
            fault = None
            for suffix, kinds in srv.faults.items():
                if path.endswith(suffix) and kinds:
                    fault = kinds.pop(0)
                    break
        if fault == "503":
            self.send_response(503)
            self.send_header("Retry-After", "1")
            self.send_header("Content-Length", "0")
            self.end_headers()
            return
        if fault == "html":
            self._send(b"<html><body><h1>Error</h1>Request too large</body></html>", "text/html")
            return
        m = FILE.match(path)
        where = srv.archive.locate(m) if m else None
        if where is None:
            self.send_error(404, "Not Found")
            return
        body = srv.archive.answer(*where, urllib.parse.parse_qs(query))
        if srv.delay_s:
            threading.Event().wait(srv.delay_s)
        if fault == "short":
            body = body[: len(body) // 2]
        if fault == "cut":
            self.send_response(200)
            self.send_header("Content-Type", "application/x-netcdf")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body[: len(body) // 2])
            self.wfile.flush()
            self.close_connection = True
            return
        self._send(body, "application/x-netcdf")

    def _send(self, body: bytes, content_type: str):
        self.send_response(200)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)


@contextlib.contextmanager
def serve_ncss(archive: Archive, delay_s: float = 0.0):
    """The NCSS server of ``archive`` on 127.0.0.1 (free port); yields (server, THREDDS base)."""
    srv = NcssServer(archive, delay_s)
    with running(srv, "/thredds") as base:
        yield srv, base
