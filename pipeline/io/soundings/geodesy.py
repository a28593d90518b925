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


def track_from_winds(t_s, u, v, lat0_deg: float, lon0_deg: float):
    """Positions (lat, lon) [deg] of a balloon carried by the winds ``u``, ``v`` [m s-1]
    reported at times ``t_s`` [s] since its release at (lat0, lon0): the trapezoid rule on the
    sphere of radius R_n, dlat = v dt / R_n, dlon = u dt / (R_n cos lat) at the step's mean
    latitude. This is how a radiosonde's winds were found (from its displacement), so it
    inverts them to within their reporting resolution."""
    t = np.asarray(t_s, dtype=np.float64)
    u, v = np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64)
    dt = np.diff(t)
    lat = (
        np.deg2rad(lat0_deg)
        + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)]) / R_EARTH_M
    )
    mid = 0.5 * (lat[1:] + lat[:-1])
    dlon = 0.5 * (u[1:] + u[:-1]) * dt / (R_EARTH_M * np.cos(mid))
    lon = np.deg2rad(lon0_deg) + np.concatenate([[0.0], np.cumsum(dlon)])
    return np.rad2deg(lat), np.rad2deg(lon)
