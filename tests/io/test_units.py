"""Units are parsed (UDUNITS-2 through cf-units), with qualifiers and meteorological aliases."""

from __future__ import annotations

import pytest

from pipeline.constants import G0_M_S2
from pipeline.errors import DataError
from pipeline.io.conventions import si_scale, to_si

KNOT_M_S = 1852.0 / 3600.0


@pytest.mark.parametrize(
    ("quantity", "units", "expected"),
    [
        ("length", "m above mean sea level", (1.0, 0.0)),
        ("length", "meters above ground", (1.0, 0.0)),
        ("height", "gpm", (1.0, 0.0)),
        ("height", "geopotential meters", (1.0, 0.0)),
        ("height", "m**2 s**-2", (1.0 / G0_M_S2, 0.0)),
        ("height", "m2/s2", (1.0 / G0_M_S2, 0.0)),
        ("height", "J kg-1", (1.0 / G0_M_S2, 0.0)),
        ("wind", "knots", (KNOT_M_S, 0.0)),
        ("wind", "kt", (KNOT_M_S, 0.0)),
        ("wind", "m s-1", (1.0, 0.0)),
        ("wind", "m s**-1", (1.0, 0.0)),
        ("wind", "ms-1", (1.0, 0.0)),
        ("wind", "km/h", (1.0 / 3.6, 0.0)),
        ("temperature", "degC", (1.0, 273.15)),
        ("temperature", "C", (1.0, 273.15)),
        ("temperature", "K", (1.0, 0.0)),
        ("temperature", "degF", (5.0 / 9.0, 273.15 - 32.0 * 5.0 / 9.0)),
        ("pressure", "Pa", (1.0, 0.0)),
        ("pressure", "hPa", (100.0, 0.0)),
        ("pressure", "mb", (100.0, 0.0)),
        ("pressure", "HPA", (100.0, 0.0)),
        ("time", "hours", (3600.0, 0.0)),
    ],
)
def test_parsed(quantity, units, expected):
    scale, offset = si_scale(quantity, units)
    assert scale == pytest.approx(expected[0], rel=1e-9)
    assert offset == pytest.approx(expected[1], abs=1e-9)


@pytest.mark.parametrize(
    ("quantity", "units"),
    [("wind", "furlongs"), ("pressure", "K"), ("height", "m s-1"), ("length", "bogons above sea")],
)
def test_not_units_of_the_quantity(quantity, units):
    assert si_scale(quantity, units) is None


def test_unparseable_is_one_line_naming_variable_and_string():
    with pytest.raises(DataError) as err:
        to_si([1.0], "length", "bogons above sea", "f.nc: variable 'alt'")
    text = str(err.value)
    assert "\n" not in text
    assert text.startswith("f.nc: variable 'alt': unknown units 'bogons above sea'")
