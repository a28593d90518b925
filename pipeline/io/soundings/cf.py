"""One ascent as a CF-1.8 discrete-sampling-geometry trajectory netCDF: what `fetch --what
soundings` writes (from IGRA2 or the Wyoming service), read back like any other sounding.

Variables on dim ``obs`` (bottom to top), found by ``standard_name``: ``time``, ``latitude``,
``longitude``, ``altitude`` [m], ``air_pressure``, ``air_temperature``, ``eastward_wind``,
``northward_wind``; global ``featureType = "trajectory"``, ``station``, ``positions`` (how the
positions were obtained: measured by the sonde, or reconstructed from its reported winds),
``source_url``, ``licence``, ``retrieved``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from pipeline.errors import DataError
from pipeline.io.conventions import epoch_of, to_si
from pipeline.io.soundings.core import Sounding, build

FEATURE_TYPE = "trajectory"

VARIABLES = {
    "time": ("time", "time", None, {"units": "seconds since 1970-01-01 00:00:00"}),
    "lat": ("lat", "latitude", None, {"units": "degrees_north"}),
    "lon": ("lon", "longitude", None, {"units": "degrees_east"}),
    "altitude_m": ("alt", "altitude", "length", {"units": "m", "positive": "up"}),
    "pressure_pa": ("pres", "air_pressure", "pressure", {"units": "Pa"}),
    "temperature_k": ("ta", "air_temperature", "temperature", {"units": "K"}),
    "u": ("ua", "eastward_wind", "wind", {"units": "m s-1"}),
    "v": ("va", "northward_wind", "wind", {"units": "m s-1"}),
}
"""Column -> (netCDF name, CF standard name, quantity of pipeline.io.conventions, attributes)."""


def sounding_dataset(sounding: Sounding, attrs: dict) -> xr.Dataset:
    """The CF trajectory dataset of one ascent with a track (its rows are the profile's);
    ``attrs`` the global attributes (station, positions, source_url, licence, ...)."""
    tr, p = sounding.track, sounding.profile
    if tr is None or len(tr.time) != len(p.altitude_m):
        raise ValueError("sounding_dataset needs a track with one position per profile level")
    columns = {
        "time": (tr.time - np.datetime64(0, "ns")) / np.timedelta64(1, "s"),
        "lat": tr.lat,
        "lon": tr.lon,
        "altitude_m": p.altitude_m,
        "pressure_pa": p.pressure_pa,
        "temperature_k": p.temperature_k,
        "u": p.u,
        "v": p.v,
    }
    data = {
        ncname: ("obs", np.asarray(columns[name], np.float64), {"standard_name": sn, **extra})
        for name, (ncname, sn, _, extra) in VARIABLES.items()
    }
    ds = xr.Dataset(data)
    ds["trajectory"] = (
        (),
        str(attrs.get("station", sounding.station)),
        {"cf_role": "trajectory_id"},
    )
    ds.attrs = {"Conventions": "CF-1.8", "featureType": FEATURE_TYPE, **attrs}
    for name in ds.variables:
        ds[name].encoding["_FillValue"] = None
    return ds


def read_cf_trajectory(path: str | Path) -> Sounding:
    """A CF trajectory netCDF sounding (see the module docstring)."""
    import netCDF4

    path = Path(path)
    with netCDF4.Dataset(path) as nc:
        nc.set_auto_mask(True)
        by_name = {
            getattr(var, "standard_name", ""): var
            for var in nc.variables.values()
            if var.dimensions == ("obs",)
        }
        absent = [sn for _, sn, _, _ in VARIABLES.values() if sn not in by_name]
        if absent:
            raise DataError(
                f"{path}: CF trajectory sounding without variables of standard_name "
                f"{', '.join(absent)}"
            )
        columns = {}
        for name, (_, standard_name, quantity, _) in VARIABLES.items():
            var = by_name[standard_name]
            values = np.ma.filled(np.ma.asarray(var[:], dtype=np.float64), np.nan)
            units = getattr(var, "units", "")
            if quantity is not None:
                values = to_si(values, quantity, units, f"{path}: variable {var.name!r}")
            columns[name] = values
        time_var = by_name["time"]
        origin = epoch_of(getattr(time_var, "units", ""), f"{path}: variable {time_var.name!r}")
        station = str(getattr(nc, "station", "")) or path.stem
        positions = str(getattr(nc, "positions", "measured"))
    t_s = columns.pop("time")
    if not np.isfinite(t_s).any():
        raise DataError(f"{path}: variable 'time' holds no time")
    t0 = float(np.nanmin(t_s))
    columns["time_s"] = t_s - t0
    time0 = origin + np.timedelta64(int(round(t0 * 1e9)), "ns")
    return build(
        path,
        "cf-trajectory",
        columns,
        station=station,
        launch_time=time0,
        station_lat=None,
        station_lon=None,
        time0=time0,
        positions=positions,
    )
