"""Wind, temperature, pressure and density of gridded analyses and forecasts at any point.

A field holds one or several *runs*: each run is a short sequence of snapshots on pressure
levels (an analysis window, one frozen analysis, or one forecast run over a window of valid
times). A point is sampled by (time, altitude, lat, lon) and, when the field holds several
runs, by the index of its run, so that trajectories of many days (each with its own run) go
through one vectorised call.

Interpolation, per run:

- *vertical*: the altitude of each pressure level is taken per column and per snapshot from
  its geopotential height zg, converted to geometric altitude z = R zg / (R - zg) (US76
  Eq. 18 inverted, R = 6 356 766 m: the balloon's altitude grid is geometric).
  u, v and T are **linear in geometric altitude** between levels: trajectories are stepped
  in altitude and the ascent profile is a function of altitude, so a field linear in z is
  reproduced exactly; between two levels ln p is itself almost linear in z (hypsometric
  equation), so log-pressure interpolation would differ by far less than the analysis error.
  Pressure is log-linear in altitude (exact for an isothermal layer), density = p / (R T).
  Below the lowest level, u, v and T are those of the lowest level and ln p continues
  with the lowest layer's slope (hydrostatic; a constant pressure below it would be wrong).
  Above the top level of any of the eight surrounding columns the point is *outside*.
- *horizontal*: bilinear in latitude and longitude (degrees); outside the grid is outside
  (a global grid wraps in longitude).
- *time*: linear between the run's snapshots; outside the run's span is outside. A frozen
  run (the "sounding" source) is constant in time over its declared span.

Outside points get ``inside=False`` and NaN values: nothing is extrapolated silently.
The hot arrays are float32, C-contiguous, laid out (run, time, lat, lon, level) so that a
column is contiguous; no xarray object is touched while sampling.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pipeline.atmosphere.snapshots import VARIABLES, load_snapshots
from pipeline.atmosphere.standard import geometric_altitude_m
from pipeline.constants import R_DRY_AIR_J_KG_K
from pipeline.errors import DataError
from pipeline.timeaxis import step_seconds, to_datetime64, to_seconds


class FieldSample(NamedTuple):
    """Field values at a set of points (arrays of one shape; NaN where not inside)."""

    u: np.ndarray
    """Eastward wind [m s-1]."""
    v: np.ndarray
    """Northward wind [m s-1]."""
    temperature_k: np.ndarray
    """Air temperature [K]."""
    pressure_pa: np.ndarray
    """Air pressure [Pa]."""
    density_kg_m3: np.ndarray
    """Air density p / (R_dry T) [kg m-3]."""
    inside: np.ndarray
    """False above the top level, outside the region or outside the time span."""


def _canonical(ds, what: str):
    """Check variables and dims; sort lat ascending, lon into [-180, 180), levels bottom-up."""
    missing = [v for v in VARIABLES if v not in ds.variables]
    if missing:
        raise DataError(
            f"{what}: dataset needs variables {', '.join(VARIABLES)}; "
            f"missing {', '.join(missing)} (found: {', '.join(sorted(map(str, ds.data_vars)))})"
        )
    for dim in ("level", "lat", "lon"):
        if dim not in ds.dims:
            raise DataError(f"{what}: dataset needs dim {dim!r}; dims are {tuple(ds.dims)}")
    lon = ds["lon"].values.astype(np.float64)
    wrapped = (lon + 180.0) % 360.0 - 180.0
    if not np.array_equal(wrapped, lon):
        ds = ds.assign_coords(lon=wrapped)
    for dim, ascending in (("lon", True), ("lat", True), ("level", False)):
        step = np.diff(ds[dim].values.astype(np.float64))
        if not np.all(step > 0 if ascending else step < 0):  # sortby builds graph layers
            ds = ds.sortby(dim, ascending=ascending)
    if ds.sizes["level"] < 2 or ds.sizes["lat"] < 2 or ds.sizes["lon"] < 2:
        raise DataError(
            f"{what}: need at least 2 levels, latitudes and longitudes; got {dict(ds.sizes)}"
        )
    return ds


class _PressureLevelField:
    """Runs of snapshots on pressure levels, sampled by (time, altitude, lat, lon, run)."""

    def __init__(
        self,
        *,
        times_s: np.ndarray,
        counts: np.ndarray,
        span_s: np.ndarray,
        level_pa: np.ndarray,
        lat_deg: np.ndarray,
        lon_deg: np.ndarray,
        arrays: dict[str, np.ndarray],
    ):
        """Arrays (run, time, level, lat, lon); times_s (run, time) with the last snapshot
        repeated past ``counts``; span_s (run, 2) the time span where the run is defined."""
        nrun, nt = times_s.shape
        self.times_s = np.ascontiguousarray(times_s, dtype=np.float64)
        self.counts = np.asarray(counts, dtype=np.int64)
        self.span_s = np.asarray(span_s, dtype=np.float64)
        self.level_pa = np.asarray(level_pa, dtype=np.float64)
        lat = np.asarray(lat_deg, dtype=np.float64)
        lon = np.asarray(lon_deg, dtype=np.float64)
        height = geometric_altitude_m(arrays["zg"]).astype(np.float32)
        u, v, temp = arrays["u"], arrays["v"], arrays["t"]
        self.finite_run = np.all(
            np.isfinite(height) & np.isfinite(u) & np.isfinite(v) & np.isfinite(temp),
            axis=(1, 2, 3, 4),
        )
        """(run,) True where every value of the run is finite (NaN holes: skip that run)."""
        dlon = np.diff(lon)
        if lon.size > 2 and np.allclose(dlon, dlon[0]) and abs(lon.size * dlon[0] - 360) < 1e-6:
            lon = np.append(lon, lon[0] + 360.0)  # global grid: wrap column
            height, u, v, temp = (
                np.concatenate([a, a[..., :1]], axis=-1) for a in (height, u, v, temp)
            )
        self.lat_deg, self.lon_deg = lat, lon
        if not np.all(np.diff(height[self.finite_run], axis=2) > 0):
            raise DataError(
                "geopotential height does not increase with level in every column "
                "(levels must be ordered by pressure)"
            )

        def columns(a):  # (run, time, level, lat, lon) -> (run*time*lat*lon, level)
            return np.ascontiguousarray(np.moveaxis(a, 2, -1).reshape(-1, a.shape[2]))

        h_col = columns(height)
        self._height = h_col
        self._huv = np.ascontiguousarray(
            np.stack([h_col, columns(u), columns(v)], axis=-1).reshape(-1, 3)
        )
        self._temp = columns(temp).reshape(-1)
        finite_h = np.where(np.isfinite(h_col), h_col, np.nan)
        self._h_min = np.nanmin(finite_h, axis=0).astype(np.float64)
        self._h_max = np.nanmax(finite_h, axis=0).astype(np.float64)
        self._ln_p = np.log(self.level_pa)
        self._nlev = height.shape[2]
        self._shape = (nrun, nt, lat.size, lon.size)
        # Flattened run times offset per run, for one vectorised searchsorted (see _time).
        self._t0 = float(self.times_s.min())
        self._t_off = float(self.times_s.max() - self._t0) + 1.0
        self._keys = ((self.times_s - self._t0) + np.arange(nrun)[:, None] * self._t_off).ravel()
        self._t_first = self.times_s[:, 0]
        self._t_last = self.times_s[np.arange(nrun), self.counts - 1]
        self._s_max = np.maximum(self.counts - 2, 0)
        self._has_next = (self.counts > 1).astype(np.int64)
        self._by_level = None

    @property
    def n_runs(self) -> int:
        return self._shape[0]

    # ------------------------------------------------------------------ locating a point
    def _run(self, run, n: int) -> np.ndarray:
        if run is None:
            if self.n_runs != 1:
                raise ValueError(f"this field holds {self.n_runs} runs: pass run=index")
            return np.zeros(n, dtype=np.int64)
        r = np.broadcast_to(np.asarray(run, dtype=np.int64), (n,))
        if r.size and (r.min() < 0 or r.max() >= self.n_runs):
            raise ValueError(f"run index out of range 0..{self.n_runs - 1}")
        return r

    def _time(self, t_s: np.ndarray, r: np.ndarray):
        """Snapshot indices s0, s1 and weight of s1 within run r; inside the run's span."""
        inside = (t_s >= self.span_s[r, 0]) & (t_s <= self.span_s[r, 1])
        tq = np.minimum(np.maximum(t_s, self._t_first[r]), self._t_last[r])
        key = (tq - self._t0) + r * self._t_off
        nt = self._shape[1]
        s0 = np.searchsorted(self._keys, key, side="right") - 1 - r * nt
        s0 = np.minimum(np.maximum(s0, 0), self._s_max[r])
        s1 = s0 + self._has_next[r]
        ta, tb = self.times_s[r, s0], self.times_s[r, s1]
        with np.errstate(invalid="ignore", divide="ignore"):
            w = np.where(tb > ta, (tq - ta) / (tb - ta), 0.0)
        return s0, s1, w, inside

    @staticmethod
    def _axis(coord: np.ndarray, q: np.ndarray):
        i = np.minimum(np.maximum(np.searchsorted(coord, q, side="right") - 1, 0), coord.size - 2)
        w = (q - coord[i]) / (coord[i + 1] - coord[i])
        return i, w, (q >= coord[0]) & (q <= coord[-1])

    def _columns(self, t_s, lat_deg, lon_deg, r):
        """The 8 surrounding columns (n, 8) and their weights (n, 8); inside (n,)."""
        nrun, nt, ny, nx = self._shape
        s0, s1, wt, inside = self._time(t_s, r)
        yi, wy, in_y = self._axis(self.lat_deg, lat_deg)
        lon_q = self.lon_deg[0] + np.mod(lon_deg - self.lon_deg[0], 360.0)
        xi, wx, in_x = self._axis(self.lon_deg, lon_q)
        inside &= in_y & in_x
        base = ((r * nt + s0) * ny + yi) * nx + xi
        cols = np.empty((base.size, 8), dtype=np.int64)
        np.add(base[:, None], np.array([0, 1, nx, nx + 1]), out=cols[:, :4])
        np.add(cols[:, :4], ((s1 - s0) * (ny * nx))[:, None], out=cols[:, 4:])
        wyx = np.stack([(1 - wy) * (1 - wx), (1 - wy) * wx, wy * (1 - wx), wy * wx], axis=-1)
        weights = np.empty((base.size, 8))
        np.multiply(wyx, (1 - wt)[:, None], out=weights[:, :4])
        np.multiply(wyx, wt[:, None], out=weights[:, 4:])
        return cols, weights, inside

    def _vertical(self, cols: np.ndarray, z: np.ndarray):
        """Lower level index, weight (unclipped) and above-top flag per column, at altitude z."""
        nlev = self._nlev
        # Levels below z in every column of the field, and levels below z in some column:
        # only the levels in between need a look at the column itself.
        k_sure = np.searchsorted(self._h_max, z, side="right")
        k_some = np.searchsorted(self._h_min, z, side="right")
        n_amb = k_some - k_sure
        zc = z[:, None]
        k = np.broadcast_to(k_sure[:, None], cols.shape).copy()
        for a in range(int(n_amb.max()) if n_amb.size else 0):
            lev = np.minimum(k_sure + a, nlev - 1)
            below = self._height[cols, lev[:, None]] <= zc
            k += below & (a < n_amb)[:, None]
        lower = np.minimum(np.maximum(k - 1, 0), nlev - 2)
        idx = cols * nlev + lower
        g0 = self._huv[idx]
        g1 = self._huv[idx + 1]
        w = (zc - g0[..., 0]) / (g1[..., 0] - g0[..., 0])
        return idx, lower, w, g0, g1

    def _level_major(self):
        """Height, u, v as (level, column) float32 rows and their level-to-level differences,
        built on first use (only the one-altitude path of :meth:`wind` needs them)."""
        if self._by_level is None:
            h, u, v = (
                np.ascontiguousarray(a.T)
                for a in np.moveaxis(self._huv.reshape(-1, self._nlev, 3), -1, 0)
            )
            self._by_level = (h, u, v, np.diff(h, axis=0), np.diff(u, axis=0), np.diff(v, axis=0))
        return self._by_level

    def _level(self, z_m: float):
        """u, v (n_columns,) [m s-1] of every column at one altitude and its above-top flag.

        The same arithmetic as :meth:`_vertical` (hence the same values), once per column: the
        fast path of :meth:`wind` when the points share one altitude (an altitude step of
        many trajectories) and outnumber the field's columns.
        """
        nlev = self._nlev
        h, u, v, dh, du, dv = self._level_major()
        z = np.float64(z_m)
        k_sure = int(np.searchsorted(self._h_max, z, side="right"))
        k_some = int(np.searchsorted(self._h_min, z, side="right"))
        first = min(max(k_sure - 1, 0), nlev - 2)
        last = min(max(k_some - 1, 0), nlev - 2)
        if last > first:  # columns differ in which layer holds z
            k = np.full(h.shape[1], k_sure, dtype=np.int64)
            for lev in range(k_sure, min(k_some, nlev)):
                k += h[lev] <= z
            lower = np.minimum(np.maximum(k - 1, 0), nlev - 2)
        out = None
        for c in range(first, last + 1):
            w = (z - h[c]) / dh[c]
            wv = np.minimum(np.maximum(w, 0.0), 1.0)
            layer = (u[c] + wv * du[c], v[c] + wv * dv[c], w > 1.0)
            if out is None:
                out = layer
            else:
                here = lower == c
                out = tuple(np.where(here, a, b) for a, b in zip(layer, out, strict=True))
        return out

    # ------------------------------------------------------------------ public sampling
    def _interpolate(self, t_s, alt_m, lat_deg, lon_deg, run):
        """Shared first half of :meth:`wind` and :meth:`sample` on flattened points."""
        t_s, alt_m, lat_deg, lon_deg = (
            np.asarray(a, dtype=np.float64).ravel()
            for a in np.broadcast_arrays(t_s, alt_m, lat_deg, lon_deg)
        )
        r = self._run(run, t_s.size)
        cols, weights, inside = self._columns(t_s, lat_deg, lon_deg, r)
        idx, lower, w, g0, g1 = self._vertical(cols, alt_m)
        inside &= ~np.any(w > 1.0, axis=-1)
        wv = np.minimum(np.maximum(w, 0.0), 1.0)
        uv = g0[..., 1:] + wv[..., None] * (g1[..., 1:] - g0[..., 1:])  # (n, 8, 2)
        u = np.einsum("nc,nc->n", weights, uv[..., 0])
        v = np.einsum("nc,nc->n", weights, uv[..., 1])
        return u, v, inside, (weights, idx, lower, w, wv)

    def wind(self, t_s, alt_m, lat_deg, lon_deg, run=None):
        """Eastward and northward wind [m s-1] and ``inside`` (flattened points; the fast
        path of :meth:`sample`, same arguments, same values, no NaN masking).

        With one altitude for all points and more corner columns (8 per point) than the
        field holds, the field is interpolated to that altitude once per column
        (:meth:`_level`) and only the horizontal and time weights are applied per point.
        """
        n = int(np.prod(np.broadcast_shapes(*(np.shape(a) for a in (t_s, lat_deg, lon_deg)))))
        if np.ndim(alt_m) != 0 or 8 * n < self._height.shape[0]:
            u, v, inside, _ = self._interpolate(t_s, alt_m, lat_deg, lon_deg, run)
            return u, v, inside
        t_s, lat_deg, lon_deg = (
            np.asarray(a, dtype=np.float64).ravel()
            for a in np.broadcast_arrays(t_s, lat_deg, lon_deg)
        )
        cols, weights, inside = self._columns(t_s, lat_deg, lon_deg, self._run(run, n))
        u_level, v_level, above = self._level(float(alt_m))
        if above.any():
            inside &= ~np.any(above[cols], axis=-1)
        u = np.einsum("nc,nc->n", weights, u_level[cols])
        v = np.einsum("nc,nc->n", weights, v_level[cols])
        return u, v, inside

    def sample(self, t_s, alt_m, lat_deg, lon_deg, run=None) -> FieldSample:
        """u, v [m s-1], T [K], p [Pa], rho [kg m-3] and ``inside`` at the points.

        t_s: seconds since 1970-01-01 UTC; alt_m: geometric altitude [m]; lat_deg, lon_deg
        [deg] (any longitude convention); run: index of each point's run (None if one run).
        Arrays broadcast to one shape; NaN values where ``inside`` is False.
        """
        shape = np.broadcast_shapes(*(np.shape(a) for a in (t_s, alt_m, lat_deg, lon_deg)))
        u, v, inside, (weights, idx, lower, w, wv) = self._interpolate(
            t_s, alt_m, lat_deg, lon_deg, run
        )
        t0, t1 = self._temp[idx], self._temp[idx + 1]
        temp = np.einsum("nc,nc->n", weights, t0 + wv * (t1 - t0))
        wp = np.minimum(w, 1.0)  # no clip below: ln p continues below the lowest level
        ln_p = self._ln_p[lower] + wp * (self._ln_p[lower + 1] - self._ln_p[lower])
        p = np.exp(np.einsum("nc,nc->n", weights, ln_p))
        rho = p / (R_DRY_AIR_J_KG_K * temp)
        u, v, temp, p, rho = (
            np.where(inside, a, np.nan).reshape(shape) for a in (u, v, temp, p, rho)
        )
        return FieldSample(u, v, temp, p, rho, inside.reshape(shape))


def _bracket(times_s: np.ndarray, start_s: np.ndarray, end_s: np.ndarray, what: str):
    """Indices of the last data time <= start and the first >= end, per window."""
    i0 = np.searchsorted(times_s, start_s, side="right") - 1
    i1 = np.searchsorted(times_s, end_s, side="left")
    bad = (i0 < 0) | (i1 >= times_s.size)
    if np.any(bad):
        j = int(np.argmax(bad))
        cover = (
            f"{to_datetime64(times_s[0])} .. {to_datetime64(times_s[-1])}"
            if times_s.size
            else "nothing"
        )
        raise DataError(
            f"{what}: no data around {to_datetime64(start_s[j])} .. {to_datetime64(end_s[j])} "
            f"(the data cover {cover})"
        )
    return i0, i1


def _window_indices(i0: np.ndarray, i1: np.ndarray):
    """(run, S) index matrix i0..i1 per run, the last index repeated as padding; counts."""
    counts = i1 - i0 + 1
    s = np.arange(int(counts.max()))
    return np.minimum(i0[:, None] + s[None, :], i1[:, None]), counts


_ANALYSIS_DIMS = ("time", "level", "lat", "lon")
_FORECAST_DIMS = ("init", "step", "level", "lat", "lon")


def _gather_runs(ds, dims: tuple[str, ...], index: np.ndarray) -> dict[str, np.ndarray]:
    """Load the snapshots ``index`` (run, S) along ``dims[0]``: arrays (run, S, *dims[1:])."""
    uniq, inverse = np.unique(index, return_inverse=True)
    data = load_snapshots(ds, dims[1:], **{dims[0]: uniq})
    inverse = inverse.reshape(index.shape)
    return {k: a[inverse] for k, a in data.items()}


def _as_runs(*values):
    arrays = [to_seconds(v) for v in values]
    return [np.atleast_1d(a) for a in np.broadcast_arrays(*arrays)]


class AnalysisField(_PressureLevelField):
    """Analyses (dims time, level, lat, lon), followed in time or frozen at one time."""

    @classmethod
    def from_dataset(cls, ds, t_start, t_end, frozen_at=None) -> AnalysisField:
        """A field over [t_start, t_end] (datetime64 or seconds since 1970) from a canonical
        analysis dataset (docs/ARCHITECTURE.md).

        Scalars give one run. Arrays of K values give K runs (a trajectory picks its run with
        ``sample(..., run=idx)``): the "actual" trajectories of K days in one call.
        ``frozen_at``: the run is the analysis at that time (interpolated linearly between the
        two nearest analyses if it falls between), constant in time over [t_start, t_end]:
        the "sounding" source. Raises DataError if the data do not cover the window.
        """
        ds = _canonical(ds, "analysis")
        times = to_seconds(ds["time"].values)
        if times.size > 1 and np.any(np.diff(times) <= 0):
            ds = ds.sortby("time")
            times = to_seconds(ds["time"].values)
        if frozen_at is None:
            start, end = _as_runs(t_start, t_end)
            i0, i1 = _bracket(times, start, end, "analysis")
            index, counts = _window_indices(i0, i1)
            arrays = _gather_runs(ds, _ANALYSIS_DIMS, index)
            times_s = times[index]
            span = np.stack([times_s[:, 0], times_s[np.arange(counts.size), counts - 1]], -1)
        else:
            start, end, frozen = _as_runs(t_start, t_end, frozen_at)
            i0, i1 = _bracket(times, frozen, frozen, "analysis (frozen)")
            pair = _gather_runs(ds, _ANALYSIS_DIMS, np.stack([i0, i1], axis=-1))
            dt = times[i1] - times[i0]
            w = np.where(dt > 0, (frozen - times[i0]) / np.where(dt > 0, dt, 1.0), 0.0)
            w = w.astype(np.float32)[:, None, None, None, None]
            arrays = {k: (1 - w) * a[:, :1] + w * a[:, 1:] for k, a in pair.items()}
            times_s = frozen[:, None]
            counts = np.ones(frozen.size, dtype=np.int64)
            span = np.stack([start, end], axis=-1)
        return cls(
            times_s=times_s,
            counts=counts,
            span_s=span,
            level_pa=ds["level"].values,
            lat_deg=ds["lat"].values,
            lon_deg=ds["lon"].values,
            arrays=arrays,
        )


class ForecastField(_PressureLevelField):
    """Forecast runs (dims init, step, level, lat, lon), each followed in valid time."""

    @classmethod
    def from_dataset(cls, ds, inits, valid_start=None, valid_end=None) -> ForecastField:
        """A field of the forecast runs initialised at ``inits`` (datetime64 or seconds; one
        run per entry, entries may repeat) from a canonical forecast dataset.

        Run r is sampled with ``sample(..., run=r)`` at valid times t_s. With ``valid_start``
        and ``valid_end`` (one per run) only the steps bracketing that window are loaded
        (all steps otherwise). Raises DataError for an init or a step window not in the data.
        """
        ds = _canonical(ds, "forecast")
        for dim in ("init", "step"):
            if dim not in ds.dims:
                raise DataError(f"forecast: dataset needs dim {dim!r}; dims are {tuple(ds.dims)}")
        ds = ds.sortby("init").sortby("step")
        init_all = to_seconds(ds["init"].values)
        step_all = step_seconds(ds["step"].values)
        init_s = np.atleast_1d(to_seconds(inits))
        pos = np.minimum(np.searchsorted(init_all, init_s), max(init_all.size - 1, 0))
        missing = (init_all.size == 0) | (init_all[pos] != init_s)
        if np.any(missing):
            bad = to_datetime64(init_s[np.argmax(missing)])
            raise DataError(f"forecast: init {bad} not in the data")
        if valid_start is None:
            i0 = np.zeros(init_s.size, dtype=np.int64)
            i1 = np.full(init_s.size, step_all.size - 1, dtype=np.int64)
        else:
            vs, ve = (
                np.broadcast_to(to_seconds(a), init_s.shape) for a in (valid_start, valid_end)
            )
            i0, i1 = _bracket(step_all, vs - init_s, ve - init_s, "forecast steps")
        index, counts = _window_indices(i0, i1)
        # Each (init, step) snapshot a run needs, loaded once, then numpy indexing.
        snapshot = pos[:, None] * step_all.size + index
        uniq, inverse = np.unique(snapshot, return_inverse=True)
        init_i, step_i = np.divmod(uniq, step_all.size)
        data = load_snapshots(ds, _FORECAST_DIMS[2:], init=init_i, step=step_i)
        arrays = {k: a[inverse.reshape(index.shape)] for k, a in data.items()}
        times_s = init_s[:, None] + step_all[index]
        span = np.stack([times_s[:, 0], times_s[np.arange(counts.size), counts - 1]], -1)
        return cls(
            times_s=times_s,
            counts=counts,
            span_s=span,
            level_pa=ds["level"].values,
            lat_deg=ds["lat"].values,
            lon_deg=ds["lon"].values,
            arrays=arrays,
        )
