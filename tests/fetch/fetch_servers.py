"""Test archives on 127.0.0.1: the tiny world (dates shifted by 20 years, into the archives'
spans) as GFS GRIB2 + .idx and ECMWF open-data GRIB2 + .index files honouring Range, and
as an ARCO-like zarr store. Levels the archives have and the tiny world lacks are
interpolated linearly in log p (so winds stay piecewise linear in height between the tiny
world's levels)."""

from __future__ import annotations

import contextlib
import datetime as dt
import functools
import http.server
import json
import threading
from pathlib import Path

import numpy as np
import xarray as xr

from pipeline.io.readers import open_analysis, open_forecast

TINY = Path(__file__).resolve().parents[2] / "data_samples" / "tiny"
SHIFT = np.timedelta64(7305, "D")
"""2005-01-01 + 7305 days = 2025-01-01 (20 years with 5 leap days)."""
PAD = 3
"""Grid points added on each side, so that fetch really crops."""


def on_levels(ds: xr.Dataset, levels_hpa) -> xr.Dataset:
    """``ds`` (canonical, levels in Pa) on ``levels_hpa``, linear in log p."""
    logp = np.log(ds["level"].values)
    order = np.argsort(logp)
    target = np.log(np.asarray(levels_hpa, dtype=float) * 100.0)
    j = np.clip(np.searchsorted(logp[order], target) - 1, 0, logp.size - 2)
    lo, hi = order[j], order[j + 1]
    w = np.clip((target - logp[lo]) / (logp[hi] - logp[lo]), 0.0, 1.0)
    wa = xr.DataArray(w, dims="level")
    a = ds.isel(level=lo).drop_vars("level")
    b = ds.isel(level=hi).drop_vars("level")
    out = a + wa * (b - a)
    return out.assign_coords(level=np.asarray(levels_hpa, dtype=float) * 100.0)


def padded(ds: xr.Dataset) -> xr.Dataset:
    """The grid extended by PAD points on each side (edge values), same spacing."""
    lat, lon = ds["lat"].values, ds["lon"].values
    d = float(lat[1] - lat[0])
    new_lat = np.concatenate(
        [lat[0] - d * np.arange(PAD, 0, -1), lat, lat[-1] + d * np.arange(1, PAD + 1)]
    )
    new_lon = np.concatenate(
        [lon[0] - d * np.arange(PAD, 0, -1), lon, lon[-1] + d * np.arange(1, PAD + 1)]
    )
    return ds.reindex(lat=new_lat, lon=new_lon, method="nearest")


@functools.cache
def _tiny(kind: str) -> xr.Dataset:
    if kind == "forecast":
        fc = open_forecast(str(TINY / "forecast_*.nc")).load()
        return fc.assign_coords(init=fc["init"].values + SHIFT)
    an = open_analysis(str(TINY / "analysis_*.nc")).load()
    return an.assign_coords(time=an["time"].values + SHIFT)


def tiny_forecast() -> xr.Dataset:
    """The tiny world's forecasts, shifted (read once per process; a copy each call)."""
    return _tiny("forecast").copy(deep=True)


def tiny_analysis() -> xr.Dataset:
    """The tiny world's analyses, shifted (read once per process; a copy each call)."""
    return _tiny("analysis").copy(deep=True)


class GribWriter:
    """GRIB2 messages (regular lat-lon, north to south, 16-bit simple packing) from one
    template per variable and level (ecCodes key setting is the slow part)."""

    def __init__(self, lat, lon):
        self.lat, self.lon, self.templates = lat, lon, {}

    def _template(self, short_name, level_hpa):
        import eccodes

        key = (short_name, level_hpa)
        if key not in self.templates:
            h = eccodes.codes_grib_new_from_samples("regular_ll_pl_grib2")
            lat, lon = self.lat, self.lon
            for k, v in {
                "Ni": lon.size,
                "Nj": lat.size,
                "latitudeOfFirstGridPointInDegrees": float(lat[-1]),
                "latitudeOfLastGridPointInDegrees": float(lat[0]),
                "longitudeOfFirstGridPointInDegrees": float(lon[0] % 360),
                "longitudeOfLastGridPointInDegrees": float(lon[-1] % 360),
                "iDirectionIncrementInDegrees": float(lon[1] - lon[0]),
                "jDirectionIncrementInDegrees": float(lat[1] - lat[0]),
                "jScansPositively": 0,
                "typeOfLevel": "isobaricInhPa",
                "level": int(level_hpa),
                "shortName": short_name,
                "stepUnits": 1,
                "bitsPerValue": 16,
            }.items():
                eccodes.codes_set(h, k, v)
            self.templates[key] = h
        return self.templates[key]

    def message(self, values, short_name, level_hpa, init, step_h) -> bytes:
        """One message: the template's date, time, step and values set in place (every
        message sets all four, so none carries over; a clone per message was most of the
        time of writing an archive)."""
        import eccodes

        h = self._template(short_name, level_hpa)
        t = init.astype("datetime64[s]").astype(dt.datetime)
        eccodes.codes_set(h, "dataDate", int(t.strftime("%Y%m%d")))
        eccodes.codes_set(h, "dataTime", int(t.strftime("%H%M")))
        eccodes.codes_set(h, "step", int(step_h))
        eccodes.codes_set_values(h, np.asarray(values, dtype=float)[::-1].ravel())
        return eccodes.codes_get_message(h)


GFS_NAMES = {"u": "UGRD", "v": "VGRD", "t": "TMP", "gh": "HGT"}
FIELDS = (("u", "u"), ("v", "v"), ("t", "t"), ("zg", "gh"))


def write_archive(root: Path, fc: xr.Dataset, layout: str, levels_hpa, runs) -> int:
    """Write the (init, step) pairs of ``runs`` ({init [s]: steps [s]}, a plan's) of ``fc``
    as GRIB2 files with their inventories under ``root`` in the GFS ("gfs") or ECMWF
    open-data ("ecmwf") layout; returns the number of files."""
    fc = padded(on_levels(fc, levels_hpa))
    lat, lon = fc["lat"].values, fc["lon"].values
    writer = GribWriter(lat, lon)
    n = 0
    for init_s, steps_s in runs.items():
        init = np.datetime64(int(init_s), "s").astype("datetime64[ns]")
        t = init.astype("datetime64[s]").astype(dt.datetime)
        for step_s in steps_s:
            step_h = int(step_s // 3600)
            one = fc.sel(init=init, step=np.timedelta64(step_h, "h"))
            blob, inv, offset = bytearray(), [], 0
            decoy = writer.message(one["t"].isel(level=0).values, "r", 500, init, step_h)
            entries = [("r", 500.0, decoy)]
            for canon, short in FIELDS:
                cube = one[canon].values  # (level, lat, lon) in levels_hpa order
                for lev, values in zip(levels_hpa, cube, strict=True):
                    msg = writer.message(values, short, lev, init, step_h)
                    entries.append((short, float(lev), msg))
            for j, (short, lev, msg) in enumerate(entries, 1):
                if layout == "gfs":
                    var = GFS_NAMES.get(short, "RH")
                    fcst = "anl" if step_h == 0 else f"{step_h} hour fcst"
                    inv.append(f"{j}:{offset}:d={t:%Y%m%d%H}:{var}:{lev:g} mb:{fcst}:")
                else:
                    inv.append(
                        json.dumps(
                            {
                                "date": f"{t:%Y%m%d}",
                                "time": f"{t:%H%M}",
                                "step": str(step_h),
                                "levtype": "pl",
                                "levelist": f"{lev:g}",
                                "param": short,
                                "_offset": offset,
                                "_length": len(msg),
                            }
                        )
                    )
                blob += msg
                offset += len(msg)
            if layout == "gfs":
                path = root / f"gfs.{t:%Y%m%d}/{t:%H}/atmos/gfs.t{t:%H}z.pgrb2.0p25.f{step_h:03d}"
                index = Path(str(path) + ".idx")
            else:
                path = (
                    root
                    / f"{t:%Y%m%d}/{t:%H}z/ifs/0p25/oper/{t:%Y%m%d%H}0000-{step_h}h-oper-fc.grib2"
                )
                index = path.with_suffix(".index")
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(bytes(blob))
            index.write_text("\n".join(inv) + "\n")
            n += 1
    return n


def write_zarr(path: Path, an: xr.Dataset, levels_hpa) -> Path:
    """The analyses as an ARCO-like store: full variable names, level [hPa] ascending,
    latitude descending, longitude 0..360, one chunk per hour on every level."""
    an = padded(on_levels(an, levels_hpa))
    ds = xr.Dataset(
        {
            "u_component_of_wind": an["u"],
            "v_component_of_wind": an["v"],
            "temperature": an["t"],
            "geopotential": an["zg"] * 9.80665,
        }
    ).rename(lat="latitude", lon="longitude")
    ds = ds.assign_coords(
        level=(ds["level"] / 100.0).astype("int64"), longitude=ds["longitude"] % 360
    )
    ds = ds.sortby("level").sortby("latitude", ascending=False).sortby("longitude")
    ds = ds.drop_vars([c for c in ds.coords if c not in ds.dims]).astype("float32")
    ds = ds.chunk({"time": 1, "level": -1, "latitude": -1, "longitude": -1})
    ds.to_zarr(path, mode="w", consolidated=True, zarr_format=2)
    return path


def shared_zarr(tmp_path_factory, levels_hpa) -> Path:
    """:func:`write_zarr` of the shifted tiny analyses on ``levels_hpa``, written once per
    test run for every module and xdist worker (:func:`tests.conftest.shared_folder`)."""
    from tests.conftest import shared_folder

    name = "arco-" + "-".join(f"{p:g}" for p in levels_hpa)
    build = lambda folder: write_zarr(folder / "arco.zarr", tiny_analysis(), levels_hpa)  # noqa: E731
    return shared_folder(tmp_path_factory, name, build) / "arco.zarr"


class ArchiveHandler(http.server.SimpleHTTPRequestHandler):
    """Static files with Range (single range), and faults the test asks for: ``fail_first``
    {path suffix: n} answers 503 to the first n GETs of matching paths; ``delay_s`` per GET."""

    server_version = "TestArchive/1"

    def log_message(self, *args):
        pass

    def do_GET(self):  # noqa: N802
        srv = self.server
        with srv.lock:
            srv.log.append((self.path, self.headers.get("Range")))
            for suffix, left in srv.fail_first.items():
                if self.path.endswith(suffix) and left > 0:
                    srv.fail_first[suffix] = left - 1
                    self.send_error(503, "try again")
                    return
        if srv.delay_s:
            threading.Event().wait(srv.delay_s)
        path = Path(self.translate_path(self.path))
        if not path.is_file():
            self.send_error(404, "not found")
            return
        data = path.read_bytes()
        rng = self.headers.get("Range")
        if rng:
            a, _, b = rng.removeprefix("bytes=").partition("-")
            start, end = int(a), (int(b) if b else len(data) - 1)
            body = data[start : end + 1]
            self.send_response(206)
            self.send_header("Content-Range", f"bytes {start}-{end}/{len(data)}")
        else:
            body = data
            self.send_response(200)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)


@contextlib.contextmanager
def running(srv: http.server.HTTPServer, path: str = ""):
    """Serve ``srv`` (bound to 127.0.0.1) from a thread for the ``with`` block; yields its
    base URL (``http://127.0.0.1:PORT`` + ``path``) and stops and closes it after."""
    thread = threading.Thread(target=srv.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{srv.server_address[1]}{path}"
    finally:
        srv.shutdown()
        srv.server_close()
        thread.join(5)


@contextlib.contextmanager
def serve(root: Path, delay_s: float = 0.0):
    """An HTTP server of ``root`` on 127.0.0.1 (free port) for the ``with`` block."""
    handler = lambda *a, **k: ArchiveHandler(*a, directory=str(root), **k)  # noqa: E731
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    srv.handle_error = lambda *a: None  # a client killed mid-transfer is part of the test
    srv.lock, srv.log, srv.fail_first, srv.delay_s = threading.Lock(), [], {}, delay_s
    with running(srv) as base:
        yield srv, base
