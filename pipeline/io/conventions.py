"""Names, units and standard names of the real files: the tables the readers share.

The gridded readers (:mod:`pipeline.io.readers`) and the radiosonde readers
(:mod:`pipeline.io.soundings`) recognise variables and coordinates by these names and convert
every value to SI with :func:`si_scale` / :func:`to_si` (pvlib style: one table, one lookup).
"""

from __future__ import annotations

import re

import numpy as np

from pipeline.constants import G0_M_S2
from pipeline.errors import DataError

KNOT_M_S = 1852.0 / 3600.0
"""One knot (international nautical mile per hour). [m s-1]"""

ZERO_CELSIUS_K = 273.15
"""0 degC. [K]"""

REQUIRED = ("u", "v", "t", "zg")
"""Canonical variables every gridded input must hold."""

VARIABLE_MAP: dict[str, tuple[str, ...]] = {
    "u": (
        "u",
        "ua",
        "ugrd",
        "uwnd",
        "u_component_of_wind",
        "u-component_of_wind_isobaric",
        "eastward_wind",
    ),
    "v": (
        "v",
        "va",
        "vgrd",
        "vwnd",
        "v_component_of_wind",
        "v-component_of_wind_isobaric",
        "northward_wind",
    ),
    "t": ("t", "ta", "tmp", "air", "temperature", "temperature_isobaric", "air_temperature"),
    "zg": (
        "z",
        "zg",
        "gh",
        "hgt",
        "phi",
        "geopotential",
        "geopotential_isobaric",
        "geopotential_height",
        "geopotential_height_isobaric",
    ),
}
"""Canonical name -> raw variable names seen in ERA5 (old/new CDS), CF, cfgrib and GFS files."""

STANDARD_NAMES: dict[str, tuple[str, ...]] = {
    "u": ("eastward_wind",),
    "v": ("northward_wind",),
    "t": ("air_temperature",),
    "zg": ("geopotential", "geopotential_height"),
}
"""Canonical name -> CF standard names (``standard_name`` or cfgrib's ``GRIB_cfName``)."""

DESCRIPTIONS = {
    "u": "eastward wind",
    "v": "northward wind",
    "t": "air temperature",
    "zg": "geopotential or geopotential height",
}

_WIND_UNITS = (
    "m s-1",
    "m/s",
    "ms-1",
    "m.s-1",
    "meter/second",
    "meters/second",
    "metre/second",
    "meter/sec",
    "meters/sec",
    "m sec-1",
)
UNITS: dict[str, dict[str, tuple[float, float]]] = {
    "wind": {u: (1.0, 0.0) for u in _WIND_UNITS}
    | {u: (KNOT_M_S, 0.0) for u in ("knots", "knot", "kt", "kts")},
    "temperature": {u: (1.0, 0.0) for u in ("k", "kelvin", "degk", "deg_k", "deg k")}
    | {
        u: (1.0, ZERO_CELSIUS_K)
        for u in ("degc", "deg_c", "deg c", "c", "celsius", "degrees_celsius")
    },
    "height": {
        u: (1.0 / G0_M_S2, 0.0) for u in ("m2 s-2", "m2/s2", "m2.s-2", "m2s-2", "j kg-1", "j/kg")
    }
    | {u: (1.0, 0.0) for u in ("m", "gpm", "meter", "meters", "metre", "metres", "gp m")},
    "length": {u: (1.0, 0.0) for u in ("m", "meter", "meters", "metre", "metres")}
    | {"km": (1000.0, 0.0)},
    "pressure": {
        "pa": (1.0, 0.0),
        "hpa": (100.0, 0.0),
        "hectopascal": (100.0, 0.0),
        "hectopascals": (100.0, 0.0),
        "mb": (100.0, 0.0),
        "mbar": (100.0, 0.0),
        "millibar": (100.0, 0.0),
        "millibars": (100.0, 0.0),
        "kpa": (1000.0, 0.0),
    },
}
"""Quantity -> normalised raw units -> (scale, offset): SI value = raw * scale + offset.
"height" is geopotential height (geopotential is divided by g0); "length" is geometric."""

QUANTITY = {"u": "wind", "v": "wind", "t": "temperature", "zg": "height"}
CANONICAL_ATTRS = {
    "u": {"units": "m s-1", "standard_name": "eastward_wind", "long_name": "eastward wind"},
    "v": {"units": "m s-1", "standard_name": "northward_wind", "long_name": "northward wind"},
    "t": {"units": "K", "standard_name": "air_temperature", "long_name": "air temperature"},
    "zg": {
        "units": "m",
        "standard_name": "geopotential_height",
        "long_name": "geopotential height",
    },
}

LEVEL_NAMES = (
    "level",
    "pressure_level",
    "isobaricinhpa",
    "isobaricinpa",
    "plev",
    "lev",
    "pressure",
    "air_pressure",
    "pres",
)
LAT_NAMES = ("latitude", "lat", "nav_lat")
LON_NAMES = ("longitude", "lon", "nav_lon")
INIT_NAMES = ("init_time", "init", "forecast_reference_time", "reftime", "run_time")
STEP_NAMES = ("step", "lead_time", "leadtime", "forecast_period", "lead")
TIME_NAMES = ("time", "valid_time", "date", "datetime")
LAT_UNITS = ("degrees_north", "degree_north", "degree_n", "degrees_n", "degreen", "degreesn")
LON_UNITS = ("degrees_east", "degree_east", "degree_e", "degrees_e", "degreee", "degreese")
STEP_UNITS = {
    "hours": "h",
    "hour": "h",
    "h": "h",
    "hr": "h",
    "hrs": "h",
    "minutes": "min",
    "minute": "min",
    "min": "min",
    "seconds": "s",
    "second": "s",
    "s": "s",
    "sec": "s",
    "days": "D",
    "day": "D",
    "d": "D",
}
"""Normalised time units -> pandas/numpy unit code."""


def norm_units(units: object) -> str:
    """Units text in a comparable form: lower case, ``**`` and ``^`` dropped, single spaces."""
    text = str(units).strip().lower().replace("**", "").replace("^", "")
    return " ".join(text.split())


def si_scale(quantity: str, units: object) -> tuple[float, float] | None:
    """(scale, offset) that turn ``units`` of ``quantity`` into SI, or None if unknown."""
    return UNITS[quantity].get(norm_units(units))


def to_si(values, quantity: str, units: object, where: str) -> np.ndarray:
    """``values`` [units] of ``quantity`` in SI; DataError naming ``where`` for unknown units."""
    scale = si_scale(quantity, units)
    if scale is None:
        raise DataError(
            f"{where}: unknown units {units!r}; expected one of {sorted(UNITS[quantity])}"
        )
    return np.asarray(values, dtype=np.float64) * scale[0] + scale[1]


_EPOCH = re.compile(
    r"^\s*seconds\s+since\s*\(?\s*(\d{4})-(\d{1,2})-(\d{1,2})"
    r"(?:[ T]+(\d{1,2}):(\d{1,2}):(\d{1,2}(?:\.\d*)?))?\s*\)?\s*$",
    re.IGNORECASE,
)


def epoch_of(units: str, where: str) -> np.datetime64:
    """The origin of "seconds since <date>", also in the NOAA/ESRL form "seconds since
    (1970-1-1 00:00:0.0)" that CF decoding rejects; DataError naming ``where`` otherwise."""
    hit = _EPOCH.match(str(units))
    if hit is None:
        raise DataError(f"{where}: time units {units!r}; expected 'seconds since <date>'")
    y, mo, d, h, mi, s = (float(g) if g else 0.0 for g in hit.groups())
    day = np.datetime64(f"{int(y):04d}-{int(mo):02d}-{int(d):02d}", "ns")
    return day + np.timedelta64(int(round((h * 3600 + mi * 60 + s) * 1e9)), "ns")
