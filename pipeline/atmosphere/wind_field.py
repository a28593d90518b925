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
Each snapshot is stored once, whatever the number of runs that share it (the forecast
runs of one init, the windows of a launch window's hours); a run is a list of snapshots. The
hot arrays are float32, C-contiguous, laid out (snapshot, lat, lon, level) so that a column
is contiguous; sampling and ascents run compiled, point by point
(:mod:`pipeline.atmosphere.level_kernels`), and touch no xarray object.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pipeline.atmosphere.level_kernels import interpolate_points, midpoint_ascents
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


def _kernel_array(a, dtype=np.float64) -> np.ndarray:
    """``a`` as the compiled kernels take it (C-contiguous, writable: one compiled version)."""
    return np.require(a, dtype=dtype, requirements=["C_CONTIGUOUS", "WRITEABLE"])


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
        snapshot: np.ndarray,
    ):
        """Arrays (snapshot, level, lat, lon), each snapshot stored once; ``snapshot`` and
        times_s (run, time): a run's snapshots and their times, the last repeated past
        ``counts``; span_s (run, 2) the time span where the run is defined."""
        nrun = times_s.shape[0]
        snapshot = _kernel_array(snapshot, np.int64)
        self.times_s = np.ascontiguousarray(times_s, dtype=np.float64)
        self.counts = np.asarray(counts, dtype=np.int64)
        self.span_s = np.ascontiguousarray(span_s, dtype=np.float64)
        self.level_pa = np.asarray(level_pa, dtype=np.float64)
        lat = np.ascontiguousarray(lat_deg, dtype=np.float64)
        lon = np.ascontiguousarray(lon_deg, dtype=np.float64)
        height = geometric_altitude_m(arrays["zg"]).astype(np.float32)
        u, v, temp = arrays["u"], arrays["v"], arrays["t"]
        finite = np.all(
            np.isfinite(height) & np.isfinite(u) & np.isfinite(v) & np.isfinite(temp),
            axis=(1, 2, 3),
        )  # (snapshot,)
        self.finite_run = finite[snapshot].all(axis=1)
        """(run,) True where every value of the run is finite (NaN holes: skip that run)."""
        dlon = np.diff(lon)
        if lon.size > 2 and np.allclose(dlon, dlon[0]) and abs(lon.size * dlon[0] - 360) < 1e-6:
            lon = np.append(lon, lon[0] + 360.0)  # global grid: wrap column
            height, u, v, temp = (
                np.concatenate([a, a[..., :1]], axis=-1) for a in (height, u, v, temp)
            )
        self.lat_deg, self.lon_deg = lat, lon
        if not np.all(np.diff(height[np.unique(snapshot[self.finite_run])], axis=1) > 0):
            raise DataError(
                "geopotential height does not increase with level in every column "
                "(levels must be ordered by pressure)"
            )

        def columns(a):  # (snapshot, level, lat, lon) -> (snapshot*lat*lon, level)
            return np.ascontiguousarray(np.moveaxis(a, 1, -1).reshape(-1, a.shape[1]))

        h_col = columns(height)
        finite_h = (
            h_col if np.isfinite(h_col).all() else np.where(np.isfinite(h_col), h_col, np.nan)
        )
        huv = np.empty((*h_col.shape, 3), np.float32)  # (column, level, 3), filled in place
        huv[..., 0] = h_col
        for k, a in ((1, u), (2, v)):
            huv.reshape(*np.moveaxis(a, 1, -1).shape, 3)[..., k] = np.moveaxis(a, 1, -1)
        t0 = float(self.times_s.min())
        t_off = float(self.times_s.max() - t0) + 1.0
        self._kernel_arrays = tuple(
            a if isinstance(a, float) else _kernel_array(a, a.dtype)
            for a in (
                self.times_s,
                self.span_s,
                # run times offset per run, flattened: one searchsorted finds run and snapshot
                ((self.times_s - t0) + np.arange(nrun)[:, None] * t_off).ravel(),
                np.maximum(self.counts - 2, 0),
                (self.counts > 1).astype(np.int64),
                self.times_s[:, 0],
                self.times_s[np.arange(nrun), self.counts - 1],
                t0,
                t_off,
                snapshot,
                lat,
                lon,
                np.nanmin(finite_h, axis=0).astype(np.float64),
                np.nanmax(finite_h, axis=0).astype(np.float64),
                h_col,
                huv,
                columns(temp).astype(np.float32, copy=False),
                np.log(self.level_pa),
            )
        )
        """The field as :mod:`pipeline.atmosphere.level_kernels` takes it."""

    @property
    def n_runs(self) -> int:
        return self.times_s.shape[0]

    def _run(self, run, n: int) -> np.ndarray:
        if run is None:
            if self.n_runs != 1:
                raise ValueError(f"this field holds {self.n_runs} runs: pass run=index")
            return np.zeros(n, dtype=np.int64)
        r = _kernel_array(np.broadcast_to(np.asarray(run), (n,)), np.int64)
        if r.size and (r.min() < 0 or r.max() >= self.n_runs):
            raise ValueError(f"run index out of range 0..{self.n_runs - 1}")
        return r

    def _points(self, t_s, alt_m, lat_deg, lon_deg, run, full: bool):
        """u, v, T, ln p and inside at the flattened points; the broadcast shape."""
        arrays = np.broadcast_arrays(t_s, alt_m, lat_deg, lon_deg)
        t_s, alt_m, lat_deg, lon_deg = (np.array(a, dtype=np.float64).ravel() for a in arrays)
        n = t_s.size
        out = np.empty((4, n))
        inside = np.empty(n, dtype=bool)
        interpolate_points(
            self._kernel_arrays, t_s, alt_m, lat_deg, lon_deg, self._run(run, n), full,
            *out, inside,
        )  # fmt: skip
        return out, inside, arrays[0].shape

    # ------------------------------------------------------------------ public sampling
    def wind(self, t_s, alt_m, lat_deg, lon_deg, run=None):
        """Eastward and northward wind [m s-1] and ``inside`` (flattened points; the fast
        path of :meth:`sample`, same arguments, same values, no NaN masking)."""
        (u, v, _, _), inside, _ = self._points(t_s, alt_m, lat_deg, lon_deg, run, False)
        return u, v, inside

    def sample(self, t_s, alt_m, lat_deg, lon_deg, run=None) -> FieldSample:
        """u, v [m s-1], T [K], p [Pa], rho [kg m-3] and ``inside`` at the points.

        t_s: seconds since 1970-01-01 UTC; alt_m: geometric altitude [m]; lat_deg, lon_deg
        [deg] (any longitude convention); run: index of each point's run (None if one run).
        Arrays broadcast to one shape; NaN values where ``inside`` is False.
        """
        (u, v, temp, ln_p), inside, shape = self._points(t_s, alt_m, lat_deg, lon_deg, run, True)
        p = np.exp(ln_p)
        rho = p / (R_DRY_AIR_J_KG_K * temp)
        u, v, temp, p, rho = (
            np.where(inside, a, np.nan).reshape(shape) for a in (u, v, temp, p, rho)
        )
        return FieldSample(u, v, temp, p, rho, inside.reshape(shape))

    def ascents(self, launch_s, lat0, lon0, run, z_nodes, t_nodes, substeps: int):
        """:func:`pipeline.trajectory.integrate_ascents` through this field, compiled: lat,
        lon (n, m) [deg] and the (n,) left-data flags; t_nodes (n, m + 1) [s] at z_nodes."""
        n, m = t_nodes.shape[0], z_nodes.size - 1
        out_lat, out_lon = np.full((n, m), np.nan), np.full((n, m), np.nan)
        launch_s, lat0, lon0, z_nodes, t_nodes = (
            _kernel_array(a) for a in (launch_s, lat0, lon0, z_nodes, t_nodes)
        )
        left = midpoint_ascents(
            self._kernel_arrays, launch_s, lat0, lon0, self._run(run, n), z_nodes, t_nodes,
            int(substeps), out_lat, out_lon,
        )  # fmt: skip
        return out_lat, out_lon, left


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


def _gather_runs(ds, dims: tuple[str, ...], index: np.ndarray):
    """Load the snapshots ``index`` (run, S) along ``dims[0]``, each once: arrays
    (snapshot, *dims[1:]) and the (run, S) snapshot of each entry."""
    uniq, inverse = np.unique(index, return_inverse=True)
    return load_snapshots(ds, dims[1:], **{dims[0]: uniq}), inverse.reshape(index.shape)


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
            arrays, snapshot = _gather_runs(ds, _ANALYSIS_DIMS, index)
            times_s = times[index]
            span = np.stack([times_s[:, 0], times_s[np.arange(counts.size), counts - 1]], -1)
        else:
            start, end, frozen = _as_runs(t_start, t_end, frozen_at)
            i0, i1 = _bracket(times, frozen, frozen, "analysis (frozen)")
            pair, which = _gather_runs(ds, _ANALYSIS_DIMS, np.stack([i0, i1], axis=-1))
            dt = times[i1] - times[i0]
            w = np.where(dt > 0, (frozen - times[i0]) / np.where(dt > 0, dt, 1.0), 0.0)
            w = w.astype(np.float32)[:, None, None, None]
            arrays = {k: (1 - w) * a[which[:, 0]] + w * a[which[:, 1]] for k, a in pair.items()}
            snapshot = np.arange(frozen.size)[:, None]  # one blended snapshot per run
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
            snapshot=snapshot,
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
        for dim in ("init", "step"):  # sortby builds graph layers: only when needed
            values = ds[dim].values
            if not np.all(values[1:] > values[:-1]):
                ds = ds.sortby(dim)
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
        # Each (init, step) snapshot the runs need, loaded and stored once.
        uniq, inverse = np.unique(pos[:, None] * step_all.size + index, return_inverse=True)
        init_i, step_i = np.divmod(uniq, step_all.size)
        arrays = load_snapshots(ds, _FORECAST_DIMS[2:], init=init_i, step=step_i)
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
            snapshot=inverse.reshape(index.shape),
        )
