"""What the config's days need from an archive, from the one coverage rule (DESIGN 4.5).

For every launch day: the analysis hours from launch - sounding_lead_h to the end of the
slowest ascent (free_lift_min), the forecast runs fc-LL of every lead and their steps over
the flight (:mod:`pipeline.coverage`), the pressure levels from 1000 hPa to the first level
above ``stats.altitude_top_m``, and the region site +- ``fetch.half_width_deg``.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
from pathlib import Path

import numpy as np

from pipeline.atmosphere.standard import pressure_pa
from pipeline.atmosphere.wind_field import to_seconds
from pipeline.coverage import analysis_times_needed, forecast_steps_needed, iso
from pipeline.days import all_days, slowest_flight_s, window_launches
from pipeline.errors import ConfigError, DataError


@dataclasses.dataclass(frozen=True)
class Region:
    """Latitude and longitude bounds [deg]; longitudes in [-180, 180)."""

    lat_min: float
    lat_max: float
    lon_min: float
    lon_max: float


@dataclasses.dataclass(frozen=True)
class Needs:
    """The launch days, flight, leads, levels and region one fetch must cover."""

    launch_s: np.ndarray
    """Launch times (n,) [s since 1970]."""
    flight_s: float
    """Duration of the slowest ascent to stats.altitude_top_m [s]."""
    leads_h: tuple[int, ...]
    sounding_lead_h: float
    altitude_top_m: float
    region: Region
    analysis_pattern: Path
    """``[data] analysis`` resolved: a folder and a file name with one ``*``."""
    forecast_pattern: Path
    soundings_pattern: Path | None = None
    """``[data] soundings`` resolved (where fetch writes the ascents); None when empty."""

    def analysis_times_s(self, step_s: float) -> list[np.ndarray]:
        """Per launch day the analysis times [s] on a source's time grid."""
        return analysis_times_needed(self.launch_s, self.flight_s, self.sounding_lead_h, step_s)

    def forecast_runs(self, init_hours_utc, step_s: float) -> dict[float, np.ndarray]:
        """Forecast run init [s] -> steps [s] on a source's run hours and step grid."""
        return forecast_steps_needed(
            self.launch_s, self.flight_s, self.leads_h, init_hours_utc, step_s
        )

    def levels_hpa(self, source: str, available_hpa) -> list[float]:
        """The source's levels from 1000 hPa up to the first at or above altitude_top_m
        (standard atmosphere); ConfigError naming both heights if its top is lower."""
        levels = np.sort(np.asarray(available_hpa, dtype=float))[::-1]
        top_hpa = float(pressure_pa(self.altitude_top_m)) / 100.0
        above = levels[levels <= top_hpa]
        if above.size == 0:
            top_m = standard_altitude_m(levels[-1])
            raise ConfigError(
                f"[fetch] {source}: its top level {levels[-1]:g} hPa (about {top_m:.0f} m in "
                f"the standard atmosphere) is below stats.altitude_top_m = "
                f"{self.altitude_top_m:.0f} m ({top_hpa:.1f} hPa); lower stats.altitude_top_m "
                "or choose another source"
            )
        return [float(p) for p in levels[(levels <= 1000.0) & (levels >= above.max())]]


def standard_altitude_m(p_hpa: float) -> float:
    """Altitude of pressure ``p_hpa`` in the standard atmosphere [m] (:func:`pressure_pa`
    inverted on a 0.5 m grid)."""
    z = np.linspace(0.0, 80_000.0, 160_001)
    p = pressure_pa(z) / 100.0
    return float(np.interp(-p_hpa, -p, z))


def needs_of(cfg, day: dt.date | None = None, with_config_days: bool = False) -> Needs:
    """The needs of every history and campaign day of ``cfg``, or of ``day`` alone (every
    launch hour of its window), or of both (``with_config_days``)."""
    days = all_days(cfg) if day is None or with_config_days else np.array([], "datetime64[ns]")
    if day is not None:
        days = np.union1d(days, window_launches([day], cfg.schedule))
    hw = cfg.fetch.half_width_deg
    lon = (cfg.site.lon + 180.0) % 360.0 - 180.0
    region = Region(
        *(round(v, 6) for v in (cfg.site.lat - hw, cfg.site.lat + hw, lon - hw, lon + hw))
    )
    return Needs(
        launch_s=to_seconds(days),
        flight_s=slowest_flight_s(cfg),
        leads_h=tuple(cfg.schedule.forecast_leads_h),
        sounding_lead_h=float(cfg.schedule.sounding_lead_h),
        altitude_top_m=cfg.stats.altitude_top_m,
        region=region,
        analysis_pattern=_pattern(cfg, "analysis"),
        forecast_pattern=_pattern(cfg, "forecast"),
        soundings_pattern=cfg.resolve(cfg.data.soundings) if cfg.data.soundings else None,
    )


def _pattern(cfg, key: str) -> Path:
    """``[data] <key>`` resolved; ConfigError unless its file name holds exactly one ``*``
    and its folder none (fetch writes NAME-with-the-star-replaced there)."""
    path = cfg.resolve(getattr(cfg.data, key))
    if (
        path.name.count("*") != 1
        or any(c in str(path.parent) for c in "*?[")
        or not (path.name.endswith(".nc"))
    ):
        raise ConfigError(
            f"{cfg.path}: data.{key}: expected a folder and a file pattern with one '*' "
            f"ending in .nc (fetch writes its files there), got {getattr(cfg.data, key)!r}"
        )
    return path


def destination(pattern: Path, stem: str) -> Path:
    """The file of ``stem`` under a ``[data]`` pattern: its ``*`` replaced by ``stem``."""
    return pattern.parent / pattern.name.replace("*", stem, 1)


def stamp(t_s: float) -> str:
    """YYYYMMDDHH of a time [s since 1970] (file names of fetched runs and days)."""
    return np.datetime64(int(t_s), "s").astype(dt.datetime).strftime("%Y%m%d%H")


def check_span(source: str, first: dt.date, last: dt.date | None, times_s) -> None:
    """DataError naming the source's time span if a needed time lies outside it."""
    t = np.asarray(times_s, dtype=float)
    lo = to_seconds(np.datetime64(first.isoformat(), "ns"))
    hi = np.inf if last is None else to_seconds(np.datetime64(last.isoformat(), "ns")) + 86_400
    bad = t[(t < lo) | (t >= hi)]
    if bad.size:
        span = f"{first} to {'the present' if last is None else last}"
        raise DataError(f"{source}: {iso(bad.min())} is outside the archive's span ({span})")


@dataclasses.dataclass(frozen=True)
class Request:
    """One output file of one source, or several from one answer (``outputs``): what
    :func:`fetch` downloads and writes (a plan entry)."""

    source: str
    kind: str
    """"analysis", "forecast" or "soundings"."""
    dest: Path
    times_s: tuple[float, ...]
    """Analysis times, the forecast run's init (one value), or the launch times whose
    soundings are wanted (one per file) [s since 1970]."""
    steps_s: tuple[float, ...]
    """Forecast steps [s] (empty for analyses)."""
    levels_hpa: tuple[float, ...]
    variables: tuple[str, ...]
    """The source's names of u, v, t and z (or gh), in canonical order."""
    region: Region
    urls: tuple[str, ...]
    """The files read (GRIB files, one per step; a zarr store; a CDS dataset)."""
    messages: int
    """GRIB messages (or zarr chunks) read."""
    estimated_bytes: int
    """Bytes the download costs (known message sizes, or whole chunks) [bytes]."""
    grid_deg: float | None = None
    """The grid a regridding server (the CDS) is asked for [deg]; None: the source's own."""
    merge: bool = False
    """The steps or times are what a present file lacks: join them with its data."""
    outputs: tuple[Path, ...] = ()
    """The files one answer yields when it is more than ``dest`` (an IGRA2 station zip: one
    per launch day, in the order of ``times_s``); empty: ``dest`` alone."""
    station: str = ""
    """The observing station of a soundings request (an IGRA2 id, a WMO number)."""
    tolerance_s: float = 0.0
    """A sounding counts for a launch time if released within this of it [s]."""

    @property
    def files(self) -> tuple[Path, ...]:
        """Every file the request writes."""
        return self.outputs or (self.dest,)

    def only(self, keep) -> Request:
        """The request for the files at indices ``keep`` of :attr:`files` alone (its times
        with them; the answer, and so the bytes and messages, is the same)."""
        files = [self.files[i] for i in keep]
        return dataclasses.replace(
            self,
            dest=files[0],
            outputs=tuple(files) if self.outputs else (),
            times_s=tuple(self.times_s[i] for i in keep),
        )
