"""The synthetic world: a truth atmosphere and forecasts of it on a pressure-level grid (DESIGN 7).

Deterministic from a seed; every field derives from geopotential, so the winds (geostrophic),
temperatures (hydrostatic) and heights (hypsometric, integrated from each field's own 1000 hPa
height and temperatures) of every analysis and every forecast are mutually consistent.

Truth (the analyses) = the seasonal background jet with its thermal-wind temperature gradient,
dT/dy = -(f0 / R) dU0/dln(p0/p), around the reference temperature (``profiles``); plus two
plane-wave components (``plane_waves``): synoptic, amplitudes of second-order autoregressive
processes (smooth in time), and mesoscale, first-order (fast: it makes the analysis 6 h before
launch differ from the one at launch); plus a horizontally uniform air-mass temperature anomaly
and 1000 hPa height anomaly (no wind).

Forecasts: forecast(init I, valid V) = truth(V) + E(I, V), a plane-wave geopotential error
(``ERROR``) plus a uniform air-mass temperature error, with s = V - I and sigma(s) the 250 hPa
vector-wind error std (``forecast_error``):
    E(I, V) = sigma(s) [sqrt(phi) S(V) + sqrt(1 - phi) P_I(V)]
S(V) is one unit field shared by every run valid at V (the part of the atmosphere no run
predicts); P_I is the run's own unit field. Both evolve along V with a second-order
autoregressive process (Synthetic.forecast_error_decorrelation_h), so successive steps of a run
are correlated, and runs of different inits valid at the same time have error correlation phi
(Synthetic.forecast_error_shared_fraction).

Units: SI inside (Pa, K, m, m s-1, m2 s-2); levels are given in hPa in the config.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from pipeline.atmosphere.synthetic.attributes import VARIABLE_ATTRS, world_attrs
from pipeline.atmosphere.synthetic.autoregressive import autoregressive_series, seeded_rng
from pipeline.atmosphere.synthetic.balance import coriolis_s, hypsometric_heights_m
from pipeline.atmosphere.synthetic.forecast_error import (
    T_ERROR_PER_WIND_ERROR_K_S_M,
    error_std_m_s,
)
from pipeline.atmosphere.synthetic.layout import WorldParameters, WorldSpec, world_spec
from pipeline.atmosphere.synthetic.plane_waves import (
    ERROR,
    MESOSCALE,
    SYNOPTIC,
    PlaneWaves,
    vertical_profile,
)
from pipeline.atmosphere.synthetic.profiles import (
    AIRMASS_DECORRELATION_H,
    P_REF_PA,
    Z1000_ANOMALY_STD_M,
    Z1000_MEAN_M,
    airmass_profile,
    background_jet_m_s,
    reference_temperature_k,
)
from pipeline.constants import G0_M_S2, R_DRY_AIR_J_KG_K, R_EARTH_M


def _hours(n) -> np.timedelta64:
    return np.timedelta64(int(n), "h")


def _hours_since_epoch(times) -> np.ndarray:
    return (
        (np.asarray(times, dtype="datetime64[h]") - np.datetime64("1970-01-01T00", "h"))
        // np.timedelta64(1, "h")
    ).astype(np.int64)


class World:
    """The truth atmosphere and its forecasts; fields are evaluated only at requested times."""

    def __init__(self, params: WorldParameters, spec: WorldSpec | None = None):
        self.params = params
        self.sy = sy = params.synthetic
        self.spec = spec = spec if spec is not None else world_spec(params)
        self.f0 = coriolis_s(spec.site_lat)
        lon2, lat2 = np.meshgrid(spec.lon, spec.lat)
        self.y_m = (R_EARTH_M * np.deg2rad(lat2 - spec.site_lat)).ravel()
        self.x_m = (
            R_EARTH_M * np.cos(np.deg2rad(spec.site_lat)) * np.deg2rad(lon2 - spec.site_lon)
        ).ravel()
        self.x_lev = np.log(P_REF_PA / spec.level_pa)
        self.t_ref_k = reference_temperature_k(spec.level_pa)
        # one continuous hourly time axis covering every analysis and forecast valid time
        last_valid = spec.forecast_inits[-1] + _hours(spec.forecast_steps_h[-1])
        first = min(spec.analysis_times[0], spec.forecast_inits[0])
        last = max(spec.analysis_times[-1], last_valid)
        self.h0 = int(_hours_since_epoch(first))
        n = int(_hours_since_epoch(last)) - self.h0 + 1
        seed = sy.seed
        self.syn = PlaneWaves(
            seeded_rng(seed, 1), SYNOPTIC, self.x_m, self.y_m, self.f0, sy.synoptic_wind_std_m_s
        )
        self.meso = PlaneWaves(
            seeded_rng(seed, 2), MESOSCALE, self.x_m, self.y_m, self.f0, sy.mesoscale_wind_std_m_s
        )
        self.err = PlaneWaves(seeded_rng(seed, 3), ERROR, self.x_m, self.y_m, self.f0, 1.0)
        self.a_syn = autoregressive_series(
            seeded_rng(seed, 11), (n, SYNOPTIC.n_modes), sy.synoptic_decorrelation_h, 2
        )
        self.a_meso = autoregressive_series(
            seeded_rng(seed, 12), (n, MESOSCALE.n_modes), sy.mesoscale_decorrelation_h, 1
        )
        airmass = autoregressive_series(
            seeded_rng(seed, 13), (n, 2), AIRMASS_DECORRELATION_H, 2
        ).real
        self.t_airmass_k = airmass[:, 0] * np.sqrt(2.0) * sy.temperature_anomaly_std_k
        self.z1000_anomaly_m = airmass[:, 1] * np.sqrt(2.0) * Z1000_ANOMALY_STD_M
        self.a_err_shared = autoregressive_series(
            seeded_rng(seed, 14), (n, ERROR.n_modes + 1), sy.forecast_error_decorrelation_h, 2
        )
        self.leads_h = tuple(params.forecast_leads_h)

    # -- truth

    def _index(self, times) -> np.ndarray:
        idx = _hours_since_epoch(times) - self.h0
        if idx.min() < 0 or idx.max() >= len(self.a_syn):
            raise ValueError("time outside the synthetic world's span")  # programming error
        return idx

    def truth(self, times) -> dict[str, np.ndarray]:
        """u, v [m s-1], t [K], zg [m] of the truth at times (whole hours): (time, level, point)."""
        u, v, t_k, z_bottom = self._truth_below_heights(times)
        zg = hypsometric_heights_m(z_bottom, np.moveaxis(t_k, 1, -1), self.spec.level_pa)
        return {"u": u, "v": v, "t": t_k, "zg": np.moveaxis(zg, -1, 1)}

    def _truth_below_heights(self, times) -> tuple[np.ndarray, ...]:
        """u, v, t of the truth (time, level, point) and its bottom-level height (time, point)."""
        times = np.asarray(times, dtype="datetime64[ns]")
        idx = self._index(times)
        t_s = (idx + self.h0).astype(np.float64) * 3600.0
        x = self.x_lev
        doy = (times.astype("datetime64[D]") - times.astype("datetime64[Y]")).astype(int) + 1
        u0, du0 = background_jet_m_s(x, doy, self.sy)  # (time, level)
        phi = np.zeros((len(times), self.x_m.size))
        u = u0[:, :, None] + 0.0 * self.y_m
        v = np.zeros_like(u)
        t_k = (
            self.t_ref_k[None, :, None]
            - (self.f0 / R_DRY_AIR_J_KG_K) * du0[:, :, None] * self.y_m[None, None, :]
        )
        t_k += airmass_profile(x)[None, :, None] * self.t_airmass_k[idx][:, None, None]
        for modes, comp, a in (
            (self.syn, SYNOPTIC, self.a_syn),
            (self.meso, MESOSCALE, self.a_meso),
        ):
            g, gu, gv = modes.fields(a[idx] * modes.drift(t_s))
            prof, dprof = vertical_profile(comp, x)
            u += prof[None, :, None] * gu[:, None, :]
            v += prof[None, :, None] * gv[:, None, :]
            t_k += (dprof[None, :, None] / R_DRY_AIR_J_KG_K) * g[:, None, :]
            phi += prof[0] * g
        # 1000 hPa height (bottom level; the profile's x may not be 0 when levels start higher)
        z_bottom = (
            Z1000_MEAN_M
            + self.z1000_anomaly_m[idx][:, None]
            + (phi - self.f0 * u0[:, :1] * self.y_m[None, :]) / G0_M_S2
        )
        return u, v, t_k, z_bottom

    # -- forecasts

    def error_std_m_s(self, steps_h) -> np.ndarray:
        return error_std_m_s(steps_h, self.leads_h, self.sy.forecast_error_jet_m_s)

    def _own_error_coefficients(self, inits: np.ndarray) -> np.ndarray:
        """Each run's own error coefficients P_I at the spec steps, (init, step, modes + 1).

        Drawn along hourly steps for all spec runs of one calendar month at once (seeded by
        the month), so a run's error does not depend on which runs are generated with it. The
        last column is the uniform air-mass temperature error.
        """
        steps = self.spec.forecast_steps_h
        every = self.spec.forecast_inits
        if not np.isin(inits, every).all():
            raise ValueError("forecast init not in the world's spec")  # programming error
        months, every_months = inits.astype("datetime64[M]"), every.astype("datetime64[M]")
        out = np.empty((inits.size, steps.size, ERROR.n_modes + 1), dtype=np.complex128)
        for month in np.unique(months):  # one draw per calendar month
            members = every[every_months == month]
            series = autoregressive_series(
                seeded_rng(self.sy.seed, 21, int(month.astype(np.int64))),
                (members.size, int(steps.max()) + 1, ERROR.n_modes + 1),
                self.sy.forecast_error_decorrelation_h,
                2,
            )
            want = months == month
            out[want] = series[np.searchsorted(members, inits[want])][:, steps]
        return out

    def forecast(self, inits) -> dict[str, np.ndarray]:
        """u, v, t, zg of forecasts from inits at every spec step: (init, step, level, point)."""
        inits = np.asarray(inits, dtype="datetime64[ns]")
        steps = self.spec.forecast_steps_h
        n_i, n_s = len(inits), len(steps)
        valid = (inits[:, None] + steps[None, :].astype("timedelta64[h]")).ravel()
        u, v, t_k, z_truth = self._truth_below_heights(valid)
        vidx = self._index(valid)
        phi = self.sy.forecast_error_shared_fraction
        own = self._own_error_coefficients(inits)
        coeff = (
            np.sqrt(phi) * self.a_err_shared[vidx].reshape(n_i, n_s, -1) + np.sqrt(1.0 - phi) * own
        )
        coeff = (coeff * self.error_std_m_s(steps)[None, :, None]).reshape(n_i * n_s, -1)
        g, gu, gv = self.err.fields(coeff[:, :-1])
        t_uniform_k = coeff[:, -1].real * np.sqrt(2.0) * T_ERROR_PER_WIND_ERROR_K_S_M
        prof, dprof = vertical_profile(ERROR, self.x_lev)
        u += prof[None, :, None] * gu[:, None, :]
        v += prof[None, :, None] * gv[:, None, :]
        t_k += (dprof[None, :, None] / R_DRY_AIR_J_KG_K) * g[:, None, :]
        t_k += airmass_profile(self.x_lev)[None, :, None] * t_uniform_k[:, None, None]
        z_bottom = z_truth + prof[0] * g / G0_M_S2
        zg = np.moveaxis(
            hypsometric_heights_m(z_bottom, np.moveaxis(t_k, 1, -1), self.spec.level_pa), -1, 1
        )
        out = {"u": u, "v": v, "t": t_k, "zg": zg}
        return {k: a.reshape(n_i, n_s, *a.shape[1:]) for k, a in out.items()}

    # -- canonical datasets (docs/ARCHITECTURE.md)

    def _grid(self, arr: np.ndarray) -> np.ndarray:
        return arr.reshape(*arr.shape[:-1], self.spec.lat.size, self.spec.lon.size).astype(
            np.float32
        )

    def analysis_dataset(self, times) -> xr.Dataset:
        """Canonical analysis (time, level, lat, lon) at times."""
        f = self.truth(times)
        dims = ("time", "level", "lat", "lon")
        ds = xr.Dataset(
            {k: (dims, self._grid(f[k]), VARIABLE_ATTRS[k]) for k in ("u", "v", "t", "zg")},
            coords={"time": np.asarray(times, dtype="datetime64[ns]"), **self._coords()},
            attrs=self.attrs("analysis"),
        )
        return ds

    def forecast_dataset(self, inits) -> xr.Dataset:
        """Canonical forecast (init, step, level, lat, lon) from inits at every spec step."""
        f = self.forecast(inits)
        inits = np.asarray(inits, dtype="datetime64[ns]")
        steps = self.spec.forecast_steps_h.astype("timedelta64[h]").astype("timedelta64[ns]")
        dims = ("init", "step", "level", "lat", "lon")
        ds = xr.Dataset(
            {k: (dims, self._grid(f[k]), VARIABLE_ATTRS[k]) for k in ("u", "v", "t", "zg")},
            coords={
                "init": inits,
                "step": steps,
                "valid_time": (("init", "step"), inits[:, None] + steps[None, :]),
                **self._coords(),
            },
            attrs=self.attrs("forecast"),
        )
        return ds

    def _coords(self) -> dict:
        return {
            "level": ("level", self.spec.level_pa, {"units": "Pa", "long_name": "pressure"}),
            "lat": ("lat", self.spec.lat, {"units": "degrees_north", "standard_name": "latitude"}),
            "lon": ("lon", self.spec.lon, {"units": "degrees_east", "standard_name": "longitude"}),
        }

    def attrs(self, kind: str) -> dict:
        """Global attributes: the loud synthetic label and every generating parameter."""
        return world_attrs(self.params, kind)
