"""NOAA/ESRL radiosonde database netCDF (the "RAOB" files of the FSL/GSD archive).

One record per sounding on ``recNum``: station ``wmoStat`` (or ``wmoStaNum``), ``staName``,
``staLat``, ``staLon``, ``staElev``; ``synTime`` and ``relTime`` in "seconds since
(1970-1-1 00:00:0.0)"; mandatory levels ``prMan`` [hPa], ``htMan`` [gpm], ``tpMan`` [K],
``tdMan`` (dew-point depression), ``wdMan`` [deg], ``wsMan`` [m s-1] on ``manLevel``;
significant wind levels ``htSigW`` (or ``prSigW``), ``wdSigW``, ``wsSigW`` on ``sigWLevel``;
significant temperature levels ``prSigT``, ``tpSigT`` on ``sigTLevel`` (no height). Fill values
99999 (``_FillValue``/``missing_value``).

Merged by height: the rows are the levels that carry a wind (mandatory and significant wind);
a significant wind level given by pressure alone gets its height, and one given by height its
pressure, log-linearly from the mandatory levels (height against ln p); the
temperature is interpolated in log pressure from every level that has one (mandatory and
significant temperature), so the significant temperature levels shape the profile without
adding wind-less rows.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline.atmosphere.standard import geometric_altitude_m
from pipeline.io.conventions import epoch_of, to_si
from pipeline.io.soundings.core import (
    Sounding,
    build,
    open_netcdf,
    read_records,
    wind_components,
)

NEEDED = ("staLat", "staLon", "synTime", "prMan", "htMan", "tpMan", "wdMan", "wsMan")
"""Variables every RAOB file has."""

IDENTIFYING = ("prMan", "htMan", "wdMan", "wsMan")
"""Variables that mark a netCDF file as a RAOB file (detection)."""

FILL_AT_LEAST = 99_999.0
"""Values at or above this are missing (the archive's fill value). [any unit]"""

DEFAULT_UNITS = {"pr": "hPa", "ht": "m", "tp": "K", "wd": "degree", "ws": "m/s"}
"""The archive's documented units, used where a variable has no ``units`` attribute."""

QUANTITY = {"pr": "pressure", "ht": "height", "tp": "temperature", "ws": "wind"}


def _values(nc, name: str, path: Path) -> np.ndarray:
    """A variable as float64 with fill values and the archive's 99999 as NaN."""
    var = nc.variables[name]
    data = np.ma.filled(np.ma.asarray(var[:], dtype=np.float64), np.nan)
    data[data >= FILL_AT_LEAST] = np.nan
    prefix = name[:2]
    if prefix in QUANTITY:
        units = getattr(var, "units", DEFAULT_UNITS[prefix])
        data = to_si(data, QUANTITY[prefix], units, f"{path}: variable {name!r}")
    return data


def _times(nc, name: str, path: Path) -> np.ndarray:
    """datetime64[ns] of a time variable, NaT where missing."""
    var = nc.variables[name]
    seconds = np.ma.filled(np.ma.asarray(var[:], dtype=np.float64), np.nan)
    seconds[np.abs(seconds) >= 1e15] = np.nan  # netCDF default double fill
    seconds[seconds == FILL_AT_LEAST] = np.nan
    origin = epoch_of(getattr(var, "units", ""), f"{path}: variable {name!r}")
    out = np.full(seconds.shape, np.datetime64("NaT"), dtype="datetime64[ns]")
    ok = np.isfinite(seconds)
    out[ok] = origin + (seconds[ok] * 1e9).astype("timedelta64[ns]")
    return out


def _text(nc, name: str) -> list[str]:
    """Per-record strings of a char (recNum, len) variable; empty strings when absent."""
    n = nc.dimensions["recNum"].size
    if name not in nc.variables:
        return [""] * n
    raw = np.asarray(nc.variables[name][:])
    if raw.dtype.kind in ("S", "U") and raw.ndim == 2:
        return [b"".join(row).decode("ascii", "replace").strip("\x00 ") for row in raw.astype("S1")]
    return [str(x).strip() for x in raw.reshape(n, -1)[:, 0]]


def _record_columns(levels: dict[str, np.ndarray], i: int) -> dict[str, np.ndarray]:
    """Profile columns of record ``i``: wind levels merged by height, T from every level."""
    z_man = levels["htMan"][i]
    p_man = levels["prMan"][i]
    parts = [(z_man, p_man, *wind_components(levels["wdMan"][i], levels["wsMan"][i]))]
    if "wdSigW" in levels:
        z_w = (
            levels["htSigW"][i] if "htSigW" in levels else np.full_like(levels["wdSigW"][i], np.nan)
        )
        p_w = levels["prSigW"][i] if "prSigW" in levels else np.full_like(z_w, np.nan)
        known = np.isfinite(z_man) & np.isfinite(p_man)
        if known.sum() >= 2:  # a level given by pressure alone: its height from the mandatory
            order = np.argsort(-p_man[known])
            lnp, zk = np.log(p_man[known][order]), z_man[known][order]
            missing = ~np.isfinite(z_w) & np.isfinite(p_w)
            z_w = z_w.copy()
            z_w[missing] = np.interp(-np.log(p_w[missing]), -lnp, zk, left=np.nan, right=np.nan)
        new = ~np.isin(z_w, z_man)  # a significant level repeating a mandatory one
        u_w, v_w = wind_components(levels["wdSigW"][i], levels["wsSigW"][i])
        parts.append((z_w[new], p_w[new], u_w[new], v_w[new]))
    z, p, u, v = (np.concatenate(c) for c in zip(*parts, strict=True))
    known = np.isfinite(z_man) & np.isfinite(p_man)
    if known.sum() >= 2:  # pressure of the wind levels, log-linear in height
        order = np.argsort(z_man[known])
        fill = ~np.isfinite(p) & np.isfinite(z)
        lnp = np.interp(z[fill], z_man[known][order], np.log(p_man[known][order]), np.nan, np.nan)
        p = p.copy()
        p[fill] = np.exp(lnp)
    # temperature from every level with one, in log pressure (or height where p is unknown)
    t_p = [p_man]
    t_t = [levels["tpMan"][i]]
    if "tpSigT" in levels:
        t_p.append(levels["prSigT"][i])
        t_t.append(levels["tpSigT"][i])
    tp, tt = np.concatenate(t_p), np.concatenate(t_t)
    ok = np.isfinite(tp) & np.isfinite(tt)
    temperature = np.full(z.shape, np.nan)
    if ok.sum() >= 2:
        order = np.argsort(-tp[ok])
        at = np.isfinite(p)
        temperature[at] = np.interp(
            -np.log(p[at]), -np.log(tp[ok][order]), tt[ok][order], left=np.nan, right=np.nan
        )
    present = np.isfinite(z) | np.isfinite(p) | np.isfinite(u)  # not the fixed-size padding
    z, p, u, v, temperature = (c[present] for c in (z, p, u, v, temperature))
    order = np.argsort(np.where(np.isfinite(z), z, np.inf), kind="stable")  # bottom to top
    columns = {
        "altitude_m": geometric_altitude_m(z),
        "pressure_pa": p,
        "temperature_k": temperature,
    }
    return {k: c[order] for k, c in (columns | {"u": u, "v": v}).items()}


def read_raob(path: str | Path, skipped: list[str] | None = None) -> list[Sounding]:
    """Every sounding of a RAOB netCDF file (one per ``recNum`` record), merged by height.

    Records without two usable levels (an ascent that was not made, every value 99999) are
    left out and named in ``skipped`` when a list is given; DataError if no record is usable.
    """
    path = Path(path)
    with open_netcdf(path, NEEDED, "NOAA/ESRL RAOB") as nc:
        optional = ("htSigW", "prSigW", "wdSigW", "wsSigW", "prSigT", "tpSigT")
        names = [*NEEDED[3:], *(n for n in optional if n in nc.variables)]
        levels = {name: np.atleast_2d(_values(nc, name, path)) for name in names}
        if "wdSigW" in levels and not ({"htSigW", "prSigW"} & set(levels)):
            del levels["wdSigW"]  # significant winds without a height or pressure: unusable
        lat = _values(nc, "staLat", path)
        lon = _values(nc, "staLon", path)
        launch = _times(nc, "synTime", path)
        if "relTime" in nc.variables:
            released = _times(nc, "relTime", path)
            launch = np.where(np.isnat(released), launch, released)
        wmo = next((n for n in ("wmoStat", "wmoStaNum") if n in nc.variables), None)
        ids = (
            [str(int(x)) for x in np.ma.filled(nc.variables[wmo][:], 0)] if wmo else [""] * len(lat)
        )
        names_ = _text(nc, "staName")
    stations = [" ".join(x for x in (ids[i], names_[i]) if x and x != "0") for i in range(len(lat))]

    def record(i: int) -> Sounding:
        return build(
            path,
            "raob",
            _record_columns(levels, i),
            station=stations[i] or path.stem,
            launch_time=None if np.isnat(launch[i]) else launch[i],
            station_lat=float(lat[i]) if np.isfinite(lat[i]) else None,
            station_lon=float(lon[i]) if np.isfinite(lon[i]) else None,
        )

    records = [(f"record {i} ({stations[i]})", i) for i in range(len(lat))]
    return read_records(path, records, record, skipped)
