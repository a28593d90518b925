"""The time axis: seconds since 1970-01-01 UTC (float64) <-> numpy datetime64, and ISO text.

Kernels compute in seconds; files and messages hold datetime64 and ISO 8601 text.
"""

from __future__ import annotations

import numpy as np

NS_PER_S = 1_000_000_000


def to_seconds(t) -> np.ndarray:
    """Seconds since 1970-01-01 UTC (float64) of datetime64 values, or of numbers (as given)."""
    a = np.asarray(t)
    if np.issubdtype(a.dtype, np.datetime64):
        return a.astype("datetime64[ns]").astype(np.int64) / NS_PER_S
    return a.astype(np.float64)


def to_datetime64(t_s) -> np.ndarray:
    """datetime64[ns] of times in seconds since 1970-01-01 UTC (rounded to the nanosecond)."""
    return (np.round(np.asarray(t_s, dtype=np.float64) * NS_PER_S)).astype("datetime64[ns]")


def step_seconds(steps) -> np.ndarray:
    """Seconds (float64) of timedelta64 values (forecast steps). [s]"""
    return np.asarray(steps, dtype="timedelta64[ns]").astype(np.int64) / NS_PER_S


def iso(t, unit: str = "s") -> str:
    """One time (datetime64, or seconds since 1970 rounded to the second) as ISO 8601 text to
    ``unit`` ("s", "m", "h", ...; a coarser unit truncates): "2007-01-15T06:00:00"."""
    a = np.asarray(t)
    if not np.issubdtype(a.dtype, np.datetime64):
        a = np.asarray(int(round(float(t))), dtype="datetime64[s]")
    return str(np.datetime_as_string(a.astype(f"datetime64[{unit}]")))


def launch_label(t, windowed: bool) -> str:
    """The name of a launch in manifests and messages: its date "2007-01-15", with the hour
    in a launch window ("2007-01-15T06"), where the hours of a date are launches of their own."""
    return iso(t, "h") if windowed else iso(t, "D")


def iso_utc(t_s) -> np.ndarray:
    """Times [s since 1970] as ISO 8601 UTC text ``YYYY-MM-DDTHH:MM:SSZ`` (object array)."""
    secs = np.round(np.asarray(t_s, dtype=float)).astype(np.int64).astype("datetime64[s]")
    return np.char.add(np.datetime_as_string(secs, unit="s"), "Z").astype(object)
