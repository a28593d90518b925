"""ARM radiosonde netCDF (``*sondewnpn*.cdf``, Vaisala sondes at ARM facilities): a GPS track
and the sonde's own winds at 1 Hz, ``base_time`` + ``time_offset``, bit-packed ``qc_`` flags."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from pipeline.errors import DataError
from pipeline.io.conventions import to_si
from pipeline.io.soundings.core import Sounding, build, open_netcdf

NEEDED = ("base_time", "time_offset", "u_wind", "v_wind")
"""Variables that mark a file as an ARM sonde file (detection)."""

_ARM_QUANTITY = {"pres": "pressure", "tdry": "temperature", "u_wind": "wind", "v_wind": "wind"}
_ARM_QUANTITY["alt"] = "length"
"""ARM variable -> quantity of :data:`pipeline.io.conventions.UNITS` its units convert by."""

_ARM_NEEDED = ("base_time", "time_offset", "lat", "lon", "alt", "pres", "tdry", "u_wind", "v_wind")


def _arm_bad_mask(qc) -> np.ndarray:
    """Rows whose ARM QC variable has a bit whose assessment is "Bad" set."""
    values = np.asarray(qc[:], dtype=np.int64)
    attrs = {k: qc.getncattr(k) for k in qc.ncattrs()}
    bad_bits = 0
    if "flag_masks" in attrs and "flag_assessments" in attrs:
        masks = np.atleast_1d(attrs["flag_masks"])
        assessments = str(attrs["flag_assessments"]).split()
        for m, a in zip(masks, assessments, strict=False):
            if a.lower() == "bad":
                bad_bits |= int(m)
    else:
        for k, a in attrs.items():
            hit = re.fullmatch(r"bit_(\d+)_assessment", k)
            if hit and str(a).strip().lower() == "bad":
                bad_bits |= 1 << (int(hit.group(1)) - 1)
    return (values & bad_bits) != 0


def read_arm(path: str | Path) -> Sounding:
    """An ARM sonde file (``*sondewnpn*.cdf``): time = base_time + time_offset, GPS lat/lon/alt,
    pres, tdry, u_wind, v_wind; rows with a "Bad" qc_ bit or a missing value are removed."""
    path = Path(path)
    with open_netcdf(path, _ARM_NEEDED, "ARM sondewnpn") as nc:
        n = nc.variables["time_offset"].shape[0]

        def column(name: str) -> np.ndarray:
            var = nc.variables[name]
            data = np.ma.filled(np.ma.asarray(var[:], dtype=np.float64), np.nan)
            for attr in ("missing_value", "_FillValue"):
                if attr in var.ncattrs():
                    data[np.isin(data, np.atleast_1d(var.getncattr(attr)))] = np.nan
            data[data <= -9999.0] = np.nan  # ARM's missing value, also where no attribute says so
            if name in _ARM_QUANTITY:
                units = getattr(var, "units", "")
                data = to_si(data, _ARM_QUANTITY[name], units, f"{path}: variable {name!r}")
            return data

        lat_var = nc.variables["lat"]
        base_units = getattr(nc.variables["base_time"], "units", "")
        if not base_units.startswith("seconds since 1970-1-1") and not base_units.startswith(
            "seconds since 1970-01-01"
        ):
            raise DataError(
                f"{path}: base_time units {base_units!r}: expected seconds since "
                f"1970-01-01 (ARM epoch time)"
            )
        base = int(np.asarray(nc.variables["base_time"][:]).item())
        time0 = np.datetime64(base, "s").astype("datetime64[ns]")
        columns = {
            "time_s": column("time_offset"),
            "altitude_m": column("alt"),
            "pressure_pa": column("pres"),
            "temperature_k": column("tdry"),
            "u": column("u_wind"),
            "v": column("v_wind"),
        }
        station_lat: float | None
        station_lon: float | None
        if lat_var.ndim == 0:  # older ARM files: lat/lon are the facility's, no track
            station_lat = float(lat_var[:])
            station_lon = float(nc.variables["lon"][:])
            del columns["time_s"]
        else:
            station_lat = station_lon = None
            columns["lat"] = column("lat")
            columns["lon"] = column("lon")
        if columns["altitude_m"].shape != (n,):
            raise DataError(
                f"{path}: variable 'alt' has shape {columns['altitude_m'].shape}, "
                f"expected one altitude per sample ({n},)"
            )
        flagged = np.zeros(n, dtype=bool)
        arm_names = {
            "pres": "pressure_pa",
            "tdry": "temperature_k",
            "u_wind": "u",
            "v_wind": "v",
            "lat": "lat",
            "lon": "lon",
            "alt": "altitude_m",
        }
        for name, canonical in arm_names.items():
            qc_name = f"qc_{name}"
            if qc_name in nc.variables and canonical in columns:
                # a missing value also sets a "Bad" bit: count it as missing, not flagged
                flagged |= _arm_bad_mask(nc.variables[qc_name]) & np.isfinite(columns[canonical])
        site = f"{getattr(nc, 'site_id', '')} {getattr(nc, 'facility_id', '')}".strip()
        launch = None
        if "time_s" not in columns:
            offsets = column("time_offset")
            first = offsets[np.isfinite(offsets)]
            if len(first):
                launch = time0 + np.timedelta64(int(round(first[0] * 1e9)), "ns")
    return build(
        path,
        "arm",
        columns,
        station=site or path.stem,
        launch_time=launch,
        station_lat=station_lat,
        station_lon=station_lon,
        flagged=flagged,
        time0=time0,
    )
