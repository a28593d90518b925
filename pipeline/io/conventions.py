"""Names, standard names and units of real files, shared by the gridded and radiosonde readers.

Units are parsed with cf-units (UDUNITS-2, the library CF names): any spelling it reads, a
trailing qualifier ("m above mean sea level"), and the meteorological aliases of
:data:`UNIT_ALIASES`; :func:`to_si` converts to :data:`SI_UNITS`.
"""

from __future__ import annotations

import functools
import re

import numpy as np

from pipeline.constants import G0_M_S2
from pipeline.errors import DataError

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

SI_UNITS = {
    "wind": "m s-1",
    "temperature": "K",
    "height": "m",
    "length": "m",
    "pressure": "Pa",
    "time": "s",
}
"""Quantity -> the SI units every value of it is converted to. "height" is geopotential height:
geopotential [m2 s-2] is divided by g0; "length" is geometric."""

UNIT_ALIASES = {
    "gpm": "m",
    "gp m": "m",
    "gpdm": "dam",
    "geopotential meter": "m",
    "geopotential meters": "m",
    "mb": "hPa",
    "mbar": "hPa",
    "hpa": "hPa",
    "kpa": "kPa",
    "c": "degC",
    "deg c": "degC",
    "ms-1": "m s-1",
    "m sec-1": "m s-1",
}
"""Meteorological spellings that UDUNITS-2 reads otherwise or not at all (lower case): "mb" is
millibar, not millibarn; "C" is degree Celsius, not coulomb; "ms-1" is m s-1, not per ms;
"gpm" (geopotential metre) and its kin are the metres of geopotential height."""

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


def norm_units(units: object) -> str:
    """Units text in a comparable form: lower case, single spaces."""
    return " ".join(str(units).strip().lower().split())


@functools.lru_cache(maxsize=256)
def _parse(text: str):
    """The cf_units.Unit of ``text`` and the qualifier after it ("m above mean sea level" ->
    (m, "above mean sea level")), or None when no leading run of words is a unit."""
    import cf_units

    words = text.split()
    for n in range(len(words), 0, -1):
        head = " ".join(words[:n])
        for spelling in (UNIT_ALIASES.get(head.lower()), head, head.lower()):
            if spelling is None:
                continue
            try:
                unit = cf_units.Unit(spelling)
            except ValueError:
                continue
            if not unit.is_unknown() and not unit.is_no_unit():
                return unit, " ".join(words[n:])
    return None


def si_scale(quantity: str, units: object) -> tuple[float, float] | None:
    """(scale, offset) that turn ``units`` of ``quantity`` into SI (:data:`SI_UNITS`), or None
    when ``units`` do not parse (UDUNITS-2, with a trailing qualifier allowed) or are not
    units of ``quantity``. A "height" in geopotential (m2 s-2) is divided by g0."""
    return _si_scale(quantity, str(units).strip())


@functools.lru_cache(maxsize=256)
def _si_scale(quantity: str, units: str) -> tuple[float, float] | None:
    import cf_units

    parsed = _parse(units)
    if parsed is None or parsed[0].is_time_reference():
        return None
    unit, divisor = parsed[0], 1.0
    target = cf_units.Unit(SI_UNITS[quantity])
    if quantity == "height" and unit.is_convertible(cf_units.Unit("m2 s-2")):
        target, divisor = cf_units.Unit("m2 s-2"), G0_M_S2
    if not unit.is_convertible(target):
        return None
    offset = float(unit.convert(0.0, target))
    scale = float(unit.convert(1.0, target)) - offset
    return scale / divisor, offset / divisor


def to_si(values, quantity: str, units: object, where: str) -> np.ndarray:
    """``values`` [units] of ``quantity`` in SI; DataError naming ``where`` for unknown units."""
    scale = si_scale(quantity, units)
    if scale is None:
        raise DataError(units_error(where, quantity, units))
    return np.asarray(values, dtype=np.float64) * scale[0] + scale[1]


def units_error(where: str, quantity: str, units: object) -> str:
    """The one-line message for units that are not units of ``quantity``."""
    return (
        f"{where}: unknown units {units!r}; expected {quantity} units "
        f"convertible to {SI_UNITS[quantity]}"
        + (" (or geopotential in m2 s-2)" if quantity == "height" else "")
    )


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
