"""Distances along and between balloon positions on the sphere of radius R_n."""

from __future__ import annotations

import numpy as np

from pipeline.constants import R_EARTH_M


def path_length_m(lat_deg, lon_deg) -> np.ndarray:
    """Horizontal path length flown so far along a track, 0 at the first point. [m]"""
    lat = np.deg2rad(np.asarray(lat_deg, dtype=np.float64))
    lon = np.deg2rad(np.asarray(lon_deg, dtype=np.float64))
    step = great_circle_m(lat[:-1], lon[:-1], lat[1:], lon[1:], radians=True)
    return np.concatenate([[0.0], np.cumsum(step)])


def great_circle_m(lat1, lon1, lat2, lon2, radians: bool = False) -> np.ndarray:
    """Great-circle distance (haversine) on the sphere of radius R_n. [m]"""
    if not radians:
        lat1, lon1, lat2, lon2 = (
            np.deg2rad(np.asarray(x, dtype=np.float64)) for x in (lat1, lon1, lat2, lon2)
        )
    a = (
        np.sin((lat2 - lat1) / 2) ** 2
        + np.cos(lat1) * np.cos(lat2) * np.sin((lon2 - lon1) / 2) ** 2
    )
    return 2.0 * R_EARTH_M * np.arcsin(np.sqrt(np.clip(a, 0.0, 1.0)))
