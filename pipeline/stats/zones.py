"""Success tagging of trajectories against the release zone (Morani et al. 2009, Sec. II.A, Eq. 25).

A trajectory succeeds if it is inside any zone rectangle at some altitude h in [h1, h2].
Between grid altitudes the trajectory is taken as linear in altitude (lat, lon linear in h),
so a crossing of a rectangle between two grid points is found: each grid interval that
overlaps [h1, h2] is clipped at h1 and h2 and the resulting segment is tested against each
rectangle (slab test), as is each finite grid point in [h1, h2] on its own (so a point whose
neighbour is NaN, i.e. not reached, still counts). Rectangles are closed (the border counts).
Longitudes are continuous (no +-180 seam inside a trajectory or a zone).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np


def _zone_tuple(zone) -> tuple[float, float, float, float]:
    if isinstance(zone, dict):
        return (zone["lat_min"], zone["lat_max"], zone["lon_min"], zone["lon_max"])
    if hasattr(zone, "lat_min"):
        return (zone.lat_min, zone.lat_max, zone.lon_min, zone.lon_max)
    lat_min, lat_max, lon_min, lon_max = (float(v) for v in zone)
    return (lat_min, lat_max, lon_min, lon_max)


def _slab(a, d, lo: float, hi: float):
    """Parameter interval [s_in, s_out] where a + s d lies in [lo, hi] along one axis."""
    flat = d == 0
    inside = (a >= lo) & (a <= hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - a) / d
        t2 = (hi - a) / d
    s_in = np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    s_out = np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    return s_in, s_out


def segment_hits_rectangle(lat_a, lon_a, lat_b, lon_b, zone) -> np.ndarray | np.bool_:
    """True where the straight segment A->B (lat/lon plane) meets the closed rectangle. [deg]

    NaN endpoints give False. A zero-length segment is a point test.
    """
    lat_min, lat_max, lon_min, lon_max = _zone_tuple(zone)
    lat_a, lon_a = np.asarray(lat_a, dtype=np.float64), np.asarray(lon_a, dtype=np.float64)
    lat_b, lon_b = np.asarray(lat_b, dtype=np.float64), np.asarray(lon_b, dtype=np.float64)
    in_y, out_y = _slab(lat_a, lat_b - lat_a, lat_min, lat_max)
    in_x, out_x = _slab(lon_a, lon_b - lon_a, lon_min, lon_max)
    s_in = np.maximum(np.maximum(in_x, in_y), 0.0)
    s_out = np.minimum(np.minimum(out_x, out_y), 1.0)
    finite = np.isfinite(lat_a) & np.isfinite(lon_a) & np.isfinite(lat_b) & np.isfinite(lon_b)
    return finite & (s_in <= s_out)


def _at_altitude(x, altitude_m, i: int, h: float):
    """Value of ``x`` (..., altitude) at h in [altitude_m[i], altitude_m[i+1]] (linear)."""
    h0, h1 = altitude_m[i], altitude_m[i + 1]
    w = (h - h0) / (h1 - h0)
    return x[..., i] + w * (x[..., i + 1] - x[..., i])


def zone_success(
    lat_deg, lon_deg, altitude_m, altitude_min_m: float, altitude_max_m: float, zones: Iterable
) -> np.ndarray:
    """True where a trajectory is inside any zone at some altitude in [h1, h2] (Eq. 25).

    lat_deg, lon_deg : trajectories, shape (..., n_altitude), NaN where not reached. [deg]
    altitude_m : strictly increasing altitude grid of the last axis. [m]
    altitude_min_m, altitude_max_m : h1, h2. [m]
    zones : rectangles (``Zone`` objects, dicts or (lat_min, lat_max, lon_min, lon_max)).
    Returns a bool array of shape (...). Loops only over altitude intervals and zones.
    """
    lat = np.asarray(lat_deg, dtype=np.float64)
    lon = np.asarray(lon_deg, dtype=np.float64)
    alt = np.asarray(altitude_m, dtype=np.float64)
    if lat.shape != lon.shape or lat.shape[-1:] != alt.shape:
        raise ValueError(
            f"lat {lat.shape} and lon {lon.shape} must match, last axis = altitude {alt.shape}"
        )
    if alt.size > 1 and np.any(np.diff(alt) <= 0):
        raise ValueError("altitude grid must be strictly increasing")
    zones = [_zone_tuple(z) for z in zones]
    h1, h2 = float(altitude_min_m), float(altitude_max_m)
    success = np.zeros(lat.shape[:-1], dtype=bool)
    segments = []  # (lat_a, lon_a, lat_b, lon_b) of every piece of the trajectory in [h1, h2]
    for on_grid in np.flatnonzero((alt >= h1) & (alt <= h2)):
        segments.append(
            (lat[..., on_grid], lon[..., on_grid], lat[..., on_grid], lon[..., on_grid])
        )
    for i in range(alt.size - 1):
        lo, hi = max(alt[i], h1), min(alt[i + 1], h2)
        if lo > hi:
            continue
        segments.append(
            (
                _at_altitude(lat, alt, i, lo),
                _at_altitude(lon, alt, i, lo),
                _at_altitude(lat, alt, i, hi),
                _at_altitude(lon, alt, i, hi),
            )
        )
    for lat_a, lon_a, lat_b, lon_b in segments:
        for zone in zones:
            np.logical_or(
                success, segment_hits_rectangle(lat_a, lon_a, lat_b, lon_b, zone), out=success
            )
    return success


def reached(lat_deg) -> np.ndarray | np.bool_:
    """True where a trajectory exists (a finite position at some altitude), shape (...).

    All-NaN trajectories are missing days (skipped by build-db), not failures.
    """
    return np.isfinite(np.asarray(lat_deg, dtype=np.float64)).any(axis=-1)


def zone_outcome(
    lat_deg, lon_deg, t_h_s, altitude_m, altitude_min_m: float, altitude_max_m: float, zones
) -> np.ndarray:
    """Three-valued outcome of trajectories: 1.0 success, 0.0 failure, NaN unknown.

    Success as :func:`zone_success`. A trajectory that did not succeed is a failure only if
    it is known up to h2: a finite position at every grid altitude up to the first one at or
    above h2, except where t_h is NaN (above the balloon's ceiling, physically out of reach).
    Otherwise it left the data (or was never flown) before it could reach h2: unknown.
    lat_deg, lon_deg (..., n_altitude) [deg]; t_h_s broadcasts to them [s].
    """
    lat = np.asarray(lat_deg, dtype=np.float64)
    alt = np.asarray(altitude_m, dtype=np.float64)
    success = zone_success(lat, lon_deg, alt, altitude_min_m, altitude_max_m, zones)
    n_band = min(int(np.searchsorted(alt, altitude_max_m, side="left")) + 1, alt.size)
    t_h = np.broadcast_to(np.asarray(t_h_s, dtype=np.float64), lat.shape)[..., :n_band]
    known = (np.isfinite(lat[..., :n_band]) | np.isnan(t_h)).all(axis=-1)
    return np.where(success, 1.0, np.where(known, 0.0, np.nan))
