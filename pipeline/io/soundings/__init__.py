"""Radiosonde readers, one module per format, behind :func:`read_soundings`.

- :mod:`~pipeline.io.soundings.arm`: ARM sonde netCDF (GPS track and winds at 1 Hz);
- :mod:`~pipeline.io.soundings.wyoming`: University of Wyoming TEXT:LIST and TEXT:CSV;
- :mod:`~pipeline.io.soundings.bufr`: BUFR TEMP and high-resolution reports (many per file);
- :mod:`~pipeline.io.soundings.igra2`: IGRA v2 station files, raw and derived;
- :mod:`~pipeline.io.soundings.raob`: NOAA/ESRL radiosonde database netCDF (many per file);
- :mod:`~pipeline.io.soundings.cf`: CF trajectory netCDF, one ascent (what `fetch` writes);

each into the canonical :class:`~pipeline.io.soundings.core.Sounding`. Morani et al. (2009)
Sec. V.A compare predictions with real soundings flown at launch hour; these readers give
:mod:`pipeline.stages.verify_sounding` those soundings.
"""

from pipeline.io.soundings.arm import read_arm
from pipeline.io.soundings.bufr import read_bufr
from pipeline.io.soundings.cf import read_cf_trajectory, sounding_dataset
from pipeline.io.soundings.core import (
    FORMATS,
    REMOVAL_REASONS,
    Profile,
    Sounding,
    Track,
    wind_components,
)
from pipeline.io.soundings.detect import detect_format, open_sounding, read_soundings
from pipeline.io.soundings.geodesy import great_circle_m, path_length_m, track_from_winds
from pipeline.io.soundings.igra2 import read_igra2
from pipeline.io.soundings.raob import read_raob
from pipeline.io.soundings.wyoming import read_wyoming, read_wyoming_csv

__all__ = [
    "FORMATS",
    "REMOVAL_REASONS",
    "Profile",
    "Sounding",
    "Track",
    "detect_format",
    "great_circle_m",
    "open_sounding",
    "path_length_m",
    "read_arm",
    "read_bufr",
    "read_cf_trajectory",
    "read_igra2",
    "read_raob",
    "read_soundings",
    "read_wyoming",
    "read_wyoming_csv",
    "track_from_winds",
    "sounding_dataset",
    "wind_components",
]
