"""Balloon ascent trajectories through a wind field, vectorised over trajectories.

The horizontal velocity is the wind at the balloon's position and time (Morani Sec. II.B);
the vertical motion is the known ascent profile t_h(h) (Eqs. 4, 6: every source of a day
uses the same profile), so the equations are integrated *in altitude* on the output grid:

    dlat/dt = v / R_n,    dlon/dt = u / (R_n cos lat)      [rad s-1; R_n = R_EARTH_M]

Scheme: explicit midpoint rule, one wind evaluation per (sub)step. Each grid interval
[h_k, h_k+1] (the first one from the launch altitude to h_0) is split into ``substeps``
equal altitude steps; within an interval t is linear in h (constant rate of climb, the
profile is given on the grid). A step from (t_a, h_a, x_a) to (t_b, h_b) evaluates the wind
once, at the mid-altitude and mid-time, at the position x_a + (t_b - t_a)/2 U_prev predicted
with the previous step's wind U_prev (the first predictor uses the wind at the launch
point), and moves x_b = x_a + (t_b - t_a) U_mid. It is second order (the predictor's O(dt^2)
position error enters the wind only through its horizontal gradient) and exact for a wind
that is uniform in space and linear in time or altitude. With the default 250 m grid and
substeps=1 a step is 20-60 s of flight; tests/test_trajectory.py measures the difference
against 16 substeps.

A field with an ``ascents`` method (the pressure-level fields) runs this scheme compiled,
one trajectory at a time (:mod:`pipeline.atmosphere.level_kernels`); any other field is
stepped here, all trajectories at once, through its ``wind`` or ``sample``.

A trajectory stops (NaN from that altitude on) at the first step whose evaluation point is
outside the field (above its top level, outside its region or time span) or whose t_h is
NaN (above the balloon's ceiling); the first kind is flagged in ``left_data``. So a
position is reported when the wind that moved it there was sampled inside the data (the
end of the last step may lie up to half a step above the top level).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pipeline.constants import R_EARTH_M

_RAD = np.pi / 180.0


class Trajectories(NamedTuple):
    """Positions on the altitude grid, NaN from the first altitude not reached."""

    lat: np.ndarray
    """Latitude (n, m) [deg]."""
    lon: np.ndarray
    """Longitude (n, m) [deg], continuous from the launch longitude (not wrapped)."""
    left_data: np.ndarray
    """(n,) True where the trajectory stopped because it left the field's data."""


def _wind_function(field):
    """``field.wind`` if the field has the fast path, else u, v, inside from ``field.sample``."""
    fast = getattr(field, "wind", None)
    if fast is not None:
        return fast

    def wind(t_s, alt_m, lat_deg, lon_deg, run=None):
        s = field.sample(t_s, alt_m, lat_deg, lon_deg, run=run)
        return s.u, s.v, s.inside

    return wind


def integrate_ascents(
    field,
    launch_s,
    lat0,
    lon0,
    altitude_m,
    t_h_s,
    run=None,
    *,
    launch_altitude_m: float = 0.0,
    substeps: int = 1,
) -> Trajectories:
    """Integrate n ascents at once through ``field`` (see the module docstring for the scheme).

    field: has ``sample(t_s, alt_m, lat_deg, lon_deg, run=None)`` (and optionally the faster
    ``wind`` with the same arguments). launch_s (n,): launch times [s since 1970-01-01 UTC];
    lat0, lon0 (n,): launch position [deg]; altitude_m (m,): output altitudes, ascending
    [m]; t_h_s (m,) or (n, m): time since launch at which each altitude is reached [s], NaN
    where it is not reached; run (n,): each trajectory's run index in the field (or None);
    launch_altitude_m: where the ascent starts (t = 0) [m]; substeps: steps per grid interval.
    Returns Trajectories with (n, m) lat, lon [deg] and the (n,) ``left_data`` flags.
    """
    launch_s = np.atleast_1d(np.asarray(launch_s, dtype=np.float64))
    n = launch_s.size
    lat = np.broadcast_to(np.asarray(lat0, dtype=np.float64), (n,)).copy()
    lon = np.broadcast_to(np.asarray(lon0, dtype=np.float64), (n,)).copy()
    altitude_m = np.asarray(altitude_m, dtype=np.float64)
    m = altitude_m.size
    t_h = np.broadcast_to(np.asarray(t_h_s, dtype=np.float64), (n, m))
    if substeps < 1:
        raise ValueError("substeps must be >= 1")
    if m > 1 and np.any(np.diff(altitude_m) <= 0):
        raise ValueError("altitude_m must be strictly ascending")
    run = None if run is None else np.broadcast_to(np.asarray(run, dtype=np.int64), (n,))
    z_nodes = np.concatenate([[float(launch_altitude_m)], altitude_m])
    t_nodes = np.concatenate([np.zeros((n, 1)), t_h], axis=1)  # (n, m + 1)
    ascents = getattr(field, "ascents", None)
    if ascents is not None:  # the compiled scheme of a pressure-level field
        return Trajectories(*ascents(launch_s, lat, lon, run, z_nodes, t_nodes, substeps))

    wind = _wind_function(field)
    # (m + 1, n) and (m, n): one contiguous row per altitude node (transposed at the end)
    t_nodes = np.ascontiguousarray(t_nodes.T)
    out_lat = np.full((m, n), np.nan)
    out_lon = np.full((m, n), np.nan)
    alive = np.ones(n, dtype=bool)
    left = np.zeros(n, dtype=bool)

    u_prev, v_prev, inside = wind(launch_s, z_nodes[0], lat, lon, run)
    left |= ~inside
    alive &= inside
    u_prev = np.where(alive, u_prev, 0.0)
    v_prev = np.where(alive, v_prev, 0.0)
    fractions = np.arange(substeps + 1) / substeps
    for k in range(m):
        z_sub = z_nodes[k] + (z_nodes[k + 1] - z_nodes[k]) * fractions
        span = t_nodes[k + 1] - t_nodes[k]
        t_sub = [t_nodes[k] + span * fr for fr in fractions]
        alive &= np.isfinite(t_sub[-1])
        for j in range(substeps):
            dt = np.where(alive, t_sub[j + 1] - t_sub[j], 0.0)
            half = 0.5 * dt / R_EARTH_M / _RAD  # [deg per m s-1]
            lat_mid = lat + half * v_prev
            lon_mid = lon + half * u_prev / np.cos(lat * _RAD)
            t_mid = launch_s + 0.5 * (t_sub[j] + t_sub[j + 1])
            z_mid = 0.5 * (z_sub[j] + z_sub[j + 1])
            u, v, inside = wind(t_mid, z_mid, lat_mid, lon_mid, run)
            stopped = alive & ~inside
            left |= stopped
            alive &= ~stopped
            u = np.where(alive, u, 0.0)
            v = np.where(alive, v, 0.0)
            step = dt / R_EARTH_M / _RAD
            lat = lat + step * v
            lon = lon + step * u / np.cos(lat_mid * _RAD)
            u_prev, v_prev = u, v
        np.copyto(out_lat[k], lat, where=alive)
        np.copyto(out_lon[k], lon, where=alive)
    return Trajectories(np.ascontiguousarray(out_lat.T), np.ascontiguousarray(out_lon.T), left)
