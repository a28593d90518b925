"""A radiosonde profile as a wind field: horizontally uniform and constant in time.

This is what a "sounding" prediction uses when a real sounding is the wind source (Morani et
al. 2009, Sec. II.A and V.A): the measured wind at the balloon's altitude, wherever and
whenever the balloon is. Same ``sample`` signature as the gridded fields of
:mod:`pipeline.atmosphere.wind_field`.
"""

from __future__ import annotations

import numpy as np

from pipeline.atmosphere.wind_field import FieldSample
from pipeline.constants import R_DRY_AIR_J_KG_K
from pipeline.errors import DataError


class ProfileField:
    """Horizontally uniform, time-constant field from a profile: any object with arrays
    ``altitude_m``, ``u``, ``v``, ``temperature_k``, ``pressure_pa`` (the readers'
    :class:`~pipeline.io.soundings.Profile`).

    Linear in altitude (pressure log-linear); below the lowest level the lowest level's values;
    above the top level ``inside`` is False and the values are NaN.
    """

    def __init__(self, profile):
        z = np.asarray(profile.altitude_m, dtype=np.float64)
        if z.ndim != 1 or len(z) < 2 or np.any(np.diff(z) <= 0):
            raise DataError(
                "sounding profile: expected at least 2 levels with strictly increasing altitude_m"
            )
        self.profile = profile
        self.altitude_m = z
        self._u = np.asarray(profile.u, dtype=np.float64)
        self._v = np.asarray(profile.v, dtype=np.float64)
        self._t = np.asarray(profile.temperature_k, dtype=np.float64)
        self._log_p = np.log(np.asarray(profile.pressure_pa, dtype=np.float64))

    @property
    def top_m(self) -> float:
        """Highest level of the profile. [m]"""
        return float(self.altitude_m[-1])

    def sample(self, t_s, alt_m, lat_deg, lon_deg, run=None) -> FieldSample:
        """Wind and state at (time [s since 1970], altitude [m], lat, lon [deg]); ``t_s``,
        ``lat_deg``, ``lon_deg`` and ``run`` do not change the values (uniform, constant)."""
        t_s, alt, lat_deg, lon_deg = np.broadcast_arrays(
            np.asarray(t_s, dtype=np.float64),
            np.asarray(alt_m, dtype=np.float64),
            np.asarray(lat_deg, dtype=np.float64),
            np.asarray(lon_deg, dtype=np.float64),
        )
        inside = np.isfinite(alt) & (alt <= self.altitude_m[-1])
        z = np.where(inside, alt, self.altitude_m[0])

        def interp(y):
            return np.where(inside, np.interp(z, self.altitude_m, y), np.nan)

        temperature_k = interp(self._t)
        pressure_pa = np.exp(interp(self._log_p))
        return FieldSample(
            u=interp(self._u),
            v=interp(self._v),
            temperature_k=temperature_k,
            pressure_pa=pressure_pa,
            density_kg_m3=pressure_pa / (R_DRY_AIR_J_KG_K * temperature_k),
            inside=inside,
        )
