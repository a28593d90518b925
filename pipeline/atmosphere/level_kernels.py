"""Compiled kernels of the pressure-level field (numba, no Python objects, GIL released).

:func:`interpolate_points` is the field's interpolation (wind_field's module docstring: linear
in geometric altitude per column, bilinear in lat/lon, linear in time) point by point, and
:func:`midpoint_ascents` flies ascents through it with the explicit midpoint rule of
:mod:`pipeline.trajectory`, one trajectory at a time: no (n,)-arrays per step, so a step
costs the same for 500 ascents as for 40 000 (0.17 us here, where the numpy loop cost
0.36-0.9 us). A step's point is evaluated inline (a call would copy the field's tuple), its
level bounds are found once for all ascents (every ascent has the same altitudes), and its
time index starts from the previous step's.

A field is passed as the tuple :class:`pipeline.atmosphere.wind_field._PressureLevelField`
builds (``_kernel_arrays``): times_s (run, time), span_s (run, 2), keys (run*time,), s_max and
has_next (run,), t_first and t_last (run,), t0 and t_off, snapshot (run, time) (the stored
snapshot of each of a run's times: runs share snapshots), lat (ny,), lon (nx,), h_min and h_max
(level,), height (column, level) float32, huv (column, level, 3) float32 (height, u, v), temp
(column, level) float32 and ln_p (level,); a column is (snapshot, lat, lon) flattened.
The arithmetic is numpy's on the same dtypes (float32 differences of the stored values,
float64 weights), in a fixed order.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types

from pipeline.constants import R_EARTH_M

_RAD = np.pi / 180.0

_F64, _I64 = types.float64[::1], types.int64[::1]
FIELD = types.Tuple(
    (types.float64[:, ::1], types.float64[:, ::1], _F64, _I64, _I64, _F64, _F64, types.float64,
     types.float64, types.int64[:, ::1], _F64, _F64, _F64, _F64, types.float32[:, ::1],
     types.float32[:, :, ::1],
     types.float32[:, ::1], _F64)
)  # fmt: skip
"""The numba type of a field's arrays (C-contiguous, writable): the entry points are compiled
for these types only, when this module is first imported (then loaded from numba's cache)."""


@numba.njit(cache=True, nogil=True)
def _axis(coord, q):
    """Lower index, weight and inside flag of ``q`` on an ascending axis."""
    i = np.searchsorted(coord, q, side="right") - 1
    i = min(max(i, 0), coord.size - 2)
    w = (q - coord[i]) / (coord[i + 1] - coord[i])
    return i, w, coord[0] <= q <= coord[-1]


@numba.njit(cache=True, nogil=True, inline="always")
def _levels(f, z):
    """The levels below which every column's height is above z (k_sure) and at or below
    which some column's is (k_some): a column's level of z is searched between them."""
    h_min, h_max = f[12], f[13]
    return np.searchsorted(h_max, z, side="right"), np.searchsorted(h_min, z, side="right")


@numba.njit(cache=True, nogil=True, inline="always")
def _last_at_or_below(keys, q, hint):
    """Index of the last of the ascending ``keys`` <= q (-1 if none): ``hint`` when it is
    that index (a trajectory's next time is usually in the same interval), else searched."""
    if 0 <= hint < keys.size - 1 and keys[hint] <= q < keys[hint + 1]:
        return hint
    return np.searchsorted(keys, q, side="right") - 1


@numba.njit(cache=True, nogil=True, inline="always")
def _point(f, t_s, z, k_sure, k_some, lat, lon, r, full, hint):
    """u, v [m s-1], T [K], ln p [ln Pa], inside at one point of run ``r`` (T and ln p only
    when ``full``; k_sure, k_some of :func:`_levels` at z) and the time key found (the
    ``hint`` of the next point of the run)."""
    times, span, keys, s_max, has_next, t_first, t_last, t0, t_off, snapshot = f[:10]
    lat_ax, lon_ax, _, _, height, huv, temp, ln_p = f[10:]
    nt = times.shape[1]
    ny, nx, nlev = lat_ax.size, lon_ax.size, ln_p.size
    inside = span[r, 0] <= t_s <= span[r, 1]
    tq = min(max(t_s, t_first[r]), t_last[r])
    key = _last_at_or_below(keys, (tq - t0) + r * t_off, hint)
    s0 = min(max(key - r * nt, 0), s_max[r])
    s1 = s0 + has_next[r]
    ta, tb = times[r, s0], times[r, s1]
    wt = (tq - ta) / (tb - ta) if tb > ta else 0.0
    yi, wy, in_y = _axis(lat_ax, lat)
    xi, wx, in_x = _axis(lon_ax, lon_ax[0] + np.mod(lon - lon_ax[0], 360.0))
    inside = inside and in_y and in_x
    base = (snapshot[r, s0] * ny + yi) * nx + xi
    step = (snapshot[r, s1] - snapshot[r, s0]) * (ny * nx)
    u = v = t_k = lnp = 0.0
    for c in range(8):
        col = base + (c & 3) // 2 * nx + (c & 1) + (c // 4) * step
        wyx = (wy if c & 2 else 1 - wy) * (wx if c & 1 else 1 - wx)
        weight = wyx * (wt if c >= 4 else 1 - wt)
        k = k_sure
        for lev in range(k_sure, min(k_some, nlev)):
            if height[col, lev] <= z:
                k += 1
        lower = min(max(k - 1, 0), nlev - 2)
        g0, g1 = huv[col, lower], huv[col, lower + 1]
        w = (z - g0[0]) / (g1[0] - g0[0])
        if w > 1.0:
            inside = False
        wv = min(max(w, 0.0), 1.0)
        u += weight * (g0[1] + wv * (g1[1] - g0[1]))
        v += weight * (g0[2] + wv * (g1[2] - g0[2]))
        if full:
            t0_, t1_ = temp[col, lower], temp[col, lower + 1]
            t_k += weight * (t0_ + wv * (t1_ - t0_))
            wp = min(w, 1.0)  # no clip below: ln p continues below the lowest level
            lnp += weight * (ln_p[lower] + wp * (ln_p[lower + 1] - ln_p[lower]))
    return u, v, t_k, lnp, inside, key


@numba.njit(
    types.void(FIELD, _F64, _F64, _F64, _F64, _I64, types.boolean, _F64, _F64, _F64, _F64,
               types.boolean[::1]),
    cache=True,
    nogil=True,
)  # fmt: skip
def interpolate_points(f, t_s, z, lat, lon, run, full, u, v, temp, ln_p, inside):
    """The field at n points (1-D arrays), written into u, v, temp, ln_p, inside (n,)."""
    for i in range(t_s.size):
        k_sure, k_some = _levels(f, z[i])
        u[i], v[i], temp[i], ln_p[i], inside[i], _ = _point(
            f, t_s[i], z[i], k_sure, k_some, lat[i], lon[i], run[i], full, -1
        )


@numba.njit(
    types.boolean[::1](FIELD, _F64, _F64, _F64, _I64, _F64, types.float64[:, ::1], types.int64,
                       types.float64[:, ::1], types.float64[:, ::1]),
    cache=True,
    nogil=True,
)  # fmt: skip
def midpoint_ascents(f, launch_s, lat0, lon0, run, z_nodes, t_nodes, substeps, out_lat, out_lon):
    """Ascents i = 0..n-1 from (lat0, lon0) at launch_s [s] through run ``run[i]``: t_nodes
    (n, m + 1) [s since launch] at z_nodes (m + 1,) [m] (the launch altitude first);
    positions written into out_lat, out_lon (n, m) (NaN-filled: left NaN from the first
    altitude not reached). Returns the (n,) left-data flags (pipeline.trajectory's scheme)."""
    n, m = launch_s.size, z_nodes.size - 1
    left = np.zeros(n, dtype=np.bool_)
    fractions = np.arange(substeps + 1) / substeps
    # the steps' mid altitudes are every ascent's: their level bounds are found once
    z_mid = np.empty((m, substeps))
    k_sure, k_some = np.empty((m, substeps), np.int64), np.empty((m, substeps), np.int64)
    for k in range(m):
        z_a, dz = z_nodes[k], z_nodes[k + 1] - z_nodes[k]
        for j in range(substeps):
            z_mid[k, j] = 0.5 * ((z_a + dz * fractions[j]) + (z_a + dz * fractions[j + 1]))
            k_sure[k, j], k_some[k, j] = _levels(f, z_mid[k, j])
    sure_0, some_0 = _levels(f, z_nodes[0])
    for i in range(n):
        lat, lon, r, t_launch = lat0[i], lon0[i], run[i], launch_s[i]
        u_prev, v_prev, _, _, inside, key = _point(
            f, t_launch, z_nodes[0], sure_0, some_0, lat, lon, r, False, -1
        )
        if not inside:
            left[i] = True
            continue
        for k in range(m):
            t_a, span = t_nodes[i, k], t_nodes[i, k + 1] - t_nodes[i, k]
            if not np.isfinite(t_a + span * fractions[substeps]):
                break
            for j in range(substeps):
                t_j, t_j1 = t_a + span * fractions[j], t_a + span * fractions[j + 1]
                dt = t_j1 - t_j
                half = 0.5 * dt / R_EARTH_M / _RAD  # [deg per m s-1]
                lat_mid = lat + half * v_prev
                lon_mid = lon + half * u_prev / np.cos(lat * _RAD)
                t_mid = t_launch + 0.5 * (t_j + t_j1)
                u, v, _, _, inside, key = _point(
                    f, t_mid, z_mid[k, j], k_sure[k, j], k_some[k, j], lat_mid, lon_mid, r,
                    False, key,
                )  # fmt: skip
                if not inside:
                    left[i] = True
                    break
                step = dt / R_EARTH_M / _RAD
                lat = lat + step * v
                lon = lon + step * u / np.cos(lat_mid * _RAD)
                u_prev, v_prev = u, v
            if left[i]:
                break
            out_lat[i, k], out_lon[i, k] = lat, lon
    return left
