"""Configuration: TOML into frozen dataclasses, validated at load (DESIGN 4.2).

Every problem is a :class:`ConfigError` naming the file, the key path and what was expected.
The generic machinery (:func:`load_dataclass`) is shared with the hot-air planner's config.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import hashlib
import json
import os
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pipeline.errors import ConfigError


@dataclass(frozen=True)
class Site:
    """Launch base. [deg]"""

    name: str
    lat: float
    lon: float
    altitude_m: float = 0.0

    def validate(self, where: str) -> None:
        """ConfigError naming the first ``site.*`` value out of range."""
        require(
            -90 <= self.lat <= 90, where, "site.lat", "a latitude in [-90, 90] degrees", self.lat
        )
        require(
            -180 <= self.lon <= 360,
            where,
            "site.lon",
            "a longitude in [-180, 360] degrees",
            self.lon,
        )


@dataclass(frozen=True)
class Schedule:
    """Launch hour, forecast leads and the date ranges of history and campaign."""

    history_start: dt.date
    history_end: dt.date
    campaign_start: dt.date
    campaign_end: dt.date
    launch_hour_utc: int = 6
    sounding_lead_h: int = 6
    forecast_leads_h: tuple[int, ...] = (66, 54, 42, 30, 18, 6)
    season_months: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12)
    """History days are kept only in these months (the campaign season)."""
    decision_lead_h: float = 3.0
    """The launch decision is due this long before launch (time for inflation). [h]"""
    launch_hours_utc: tuple[int, ...] = ()
    """The launch window, hours UTC (DESIGN 4.8); () = ``(launch_hour_utc,)``, one hour."""

    @property
    def leads_longest_first(self) -> tuple[int, ...]:
        """``forecast_leads_h`` from the longest lead to the shortest, the order of every
        per-lead output. [h]"""
        return tuple(sorted(self.forecast_leads_h, reverse=True))

    @property
    def window_hours(self) -> tuple[int, ...]:
        """The launch hours of the window, ascending. [h UTC]"""
        return tuple(sorted(self.launch_hours_utc)) or (self.launch_hour_utc,)

    @property
    def windowed(self) -> bool:
        """True when ``launch_hours_utc`` is given: the outputs carry a launch hour."""
        return bool(self.launch_hours_utc)

    def check_window(self, where: str) -> None:
        """ConfigError unless the window's hours are distinct hours 0..23 that the forecast
        leads can serve (a run out before the decision is due: a lead > decision_lead_h)."""
        key = "schedule.launch_hours_utc"
        hours = list(self.launch_hours_utc)
        for i, h in enumerate(hours):
            require(0 <= h <= 23, where, f"{key}[{i}]", "an hour 0..23", h)
        require(len(set(hours)) == len(hours), where, key, "distinct hours", hours)
        require(
            max(self.forecast_leads_h, default=0) > self.decision_lead_h,
            where,
            key,
            f"hours the forecast leads can serve (a lead longer than decision_lead_h = "
            f"{self.decision_lead_h:g} h, so that a run is out before the decision is due); "
            f"forecast_leads_h are",
            list(self.forecast_leads_h),
        )

    def validate(self, where: str) -> None:
        """ConfigError naming the first ``schedule.*`` value out of range or out of order."""
        w = where
        require(
            0 <= self.launch_hour_utc <= 23,
            w,
            "schedule.launch_hour_utc",
            "0..23",
            self.launch_hour_utc,
        )
        self.check_window(w)
        require(
            self.sounding_lead_h > 0,
            w,
            "schedule.sounding_lead_h",
            "> 0 hours",
            self.sounding_lead_h,
        )
        leads = self.forecast_leads_h
        require(len(leads) > 0, w, "schedule.forecast_leads_h", "at least one lead", [])
        for i, lead in enumerate(leads):
            require(
                lead > 0, w, f"schedule.forecast_leads_h[{i}]", "a positive lead in hours", lead
            )
        require(
            len(set(leads)) == len(leads),
            w,
            "schedule.forecast_leads_h",
            "distinct leads",
            list(leads),
        )
        for i, m in enumerate(self.season_months):
            require(1 <= m <= 12, w, f"schedule.season_months[{i}]", "a month 1..12", m)
        require(
            self.history_end >= self.history_start,
            w,
            "schedule.history_end",
            f"on or after history_start ({self.history_start})",
            str(self.history_end),
        )
        require(
            self.campaign_end >= self.campaign_start,
            w,
            "schedule.campaign_end",
            f"on or after campaign_start ({self.campaign_start})",
            str(self.campaign_end),
        )
        require(
            self.decision_lead_h >= 0,
            w,
            "schedule.decision_lead_h",
            ">= 0 hours",
            self.decision_lead_h,
        )


@dataclass(frozen=True)
class Data:
    """Where the gridded inputs are (globs, relative to the config file's folder or absolute)."""

    analysis: str
    forecast: str
    synthetic: bool = False
    soundings: str = ""
    """Glob of the radiosonde files: where `fetch --what soundings` writes them and where
    `verify-sounding` reads them when no --sounding is given; "" = none."""


@dataclass(frozen=True)
class Synthetic:
    """Generating parameters of the synthetic world (`synth`); used only when data.synthetic."""

    seed: int = 20070224
    analysis_step_h: int = 1
    """Hours between analyses (1 like ERA5, or 6)."""
    half_width_deg: float = 4.0
    """Region = site +- this in latitude and longitude. [deg]"""
    grid_step_deg: float = 0.5
    forecast_inits_utc: tuple[int, ...] = (0, 12)
    forecast_error_jet_m_s: tuple[float, ...] = ()
    """Vector-wind error std at 250 hPa per lead in forecast_leads_h order [m s-1]; () = default."""
    levels_hpa: tuple[float, ...] = (
        1000.0,
        925.0,
        850.0,
        700.0,
        600.0,
        500.0,
        400.0,
        300.0,
        250.0,
        200.0,
        150.0,
        100.0,
        70.0,
        50.0,
        30.0,
        20.0,
    )
    """Pressure levels, bottom to top (must include 1000 and 250 hPa). [hPa]"""
    forecast_step_h: int = 3
    """Hours between forecast steps (3 like the ECMWF archive of 2004-2007, or 1)."""
    ascent_window_h: int = 3
    """Analyses and forecast steps cover launch .. launch + this (a 3-hour ascent). [h]"""
    jet_speed_mean_m_s: float = 30.0
    """Annual mean of the background 250 hPa zonal wind at the site. [m s-1]"""
    jet_seasonal_amplitude_m_s: float = 10.0
    """Seasonal amplitude of the background jet (cosine of the day of year). [m s-1]"""
    jet_peak_day_of_year: int = 20
    """Day of year of the strongest background jet (20 January at mid-latitudes)."""
    synoptic_wind_std_m_s: float = 15.0
    """Vector-wind std at 250 hPa of the synoptic perturbations. [m s-1]"""
    synoptic_decorrelation_h: float = 30.0
    """Time constant of the synoptic perturbations (second-order autoregressive). [h]"""
    mesoscale_wind_std_m_s: float = 5.0
    """Vector-wind std at 250 hPa of the fast, smaller-scale perturbations. [m s-1]"""
    mesoscale_decorrelation_h: float = 6.0
    """Time constant of the fast perturbations (first-order autoregressive). [h]"""
    temperature_anomaly_std_k: float = 3.0
    """Std of the horizontally uniform air-mass temperature anomaly in the lower troposphere. [K]"""
    forecast_error_shared_fraction: float = 0.5
    """Fraction of the forecast-error variance shared by all runs with the same valid time."""
    forecast_error_decorrelation_h: float = 18.0
    """Time constant of the forecast-error fields along valid time. [h]"""

    def validate(self, where: str, schedule: Schedule, site: Site, enabled: bool) -> None:
        """ConfigError naming the first ``synthetic.*`` value out of range (one error std per
        lead of ``schedule``); when the world is ``enabled``, also a ``site`` it cannot have."""
        w = where
        require(
            self.analysis_step_h in (1, 2, 3, 6),
            w,
            "synthetic.analysis_step_h",
            "1, 2, 3 or 6",
            self.analysis_step_h,
        )
        require(self.half_width_deg > 0, w, "synthetic.half_width_deg", "> 0", self.half_width_deg)
        require(self.grid_step_deg > 0, w, "synthetic.grid_step_deg", "> 0", self.grid_step_deg)
        require(
            len(self.forecast_error_jet_m_s) in (0, len(schedule.forecast_leads_h)),
            w,
            "synthetic.forecast_error_jet_m_s",
            "one value per forecast lead (or none)",
            list(self.forecast_error_jet_m_s),
        )
        for i, e in enumerate(self.forecast_error_jet_m_s):
            require(e > 0, w, f"synthetic.forecast_error_jet_m_s[{i}]", "> 0 m/s", e)
        lv = self.levels_hpa
        require(
            len(lv) >= 2 and all(a > b for a, b in zip(lv, lv[1:], strict=False)) and lv[-1] > 0,
            w,
            "synthetic.levels_hpa",
            "positive pressures strictly decreasing (bottom to top)",
            list(lv),
        )
        require(
            1000.0 in lv and 250.0 in lv,
            w,
            "synthetic.levels_hpa",
            "a list including 1000 and 250 hPa",
            list(lv),
        )
        require(
            self.forecast_step_h in (1, 2, 3, 6),
            w,
            "synthetic.forecast_step_h",
            "1, 2, 3 or 6",
            self.forecast_step_h,
        )
        require(
            self.ascent_window_h >= 1,
            w,
            "synthetic.ascent_window_h",
            ">= 1 hour",
            self.ascent_window_h,
        )
        require(
            1 <= self.jet_peak_day_of_year <= 366,
            w,
            "synthetic.jet_peak_day_of_year",
            "1..366",
            self.jet_peak_day_of_year,
        )
        for name in (
            "synoptic_wind_std_m_s",
            "mesoscale_wind_std_m_s",
            "temperature_anomaly_std_k",
            "jet_seasonal_amplitude_m_s",
        ):
            require(getattr(self, name) >= 0, w, f"synthetic.{name}", ">= 0", getattr(self, name))
        for name in (
            "synoptic_decorrelation_h",
            "mesoscale_decorrelation_h",
            "forecast_error_decorrelation_h",
        ):
            value = getattr(self, name)
            require(value > 0, w, f"synthetic.{name}", "> 0 hours", value)
        require(
            0 <= self.forecast_error_shared_fraction <= 1,
            w,
            "synthetic.forecast_error_shared_fraction",
            "in [0, 1]",
            self.forecast_error_shared_fraction,
        )
        require(
            all(0 <= h <= 23 for h in self.forecast_inits_utc) and len(self.forecast_inits_utc) > 0,
            w,
            "synthetic.forecast_inits_utc",
            "hours 0..23",
            list(self.forecast_inits_utc),
        )
        if enabled:
            require(
                15 <= abs(site.lat) <= 75,
                w,
                "site.lat",
                "|lat| in [15, 75] for the synthetic world (its winds are geostrophic)",
                site.lat,
            )


@dataclass(frozen=True)
class Balloon:
    """Zero-pressure balloon (Morani Eqs. 8-13, 20-24)."""

    payload_mass_kg: float
    ballast_mass_kg: float
    drag_coefficient: float
    volume_max_m3: float
    reference_free_lift: float
    free_lift_min: float
    free_lift_max: float
    gas: Literal["helium", "hydrogen"] = "helium"
    model: Literal["steady", "thermal"] = "steady"
    gas_temperature_ratio: float = 1.0
    """tau_bar = T_air / T_gas, assumed constant during the ascent (Eq. 9)."""
    free_lift_steps: int = 201
    """Points of the free-lift grid of `optimize` (the reference free lift is added)."""

    def validate(self, where: str, site_altitude_m: float) -> None:
        """ConfigError naming the first ``balloon.*`` value out of range, or ``balloon: ...``
        when the balloon cannot rise from ``site_altitude_m`` [m]: no net lift at free_lift_min
        or at the reference free lift (Eqs. 9, 11), or (thermal model) no lift-off."""
        from pipeline.balloon.ascent import check_lift_off, scale_factor

        w = where
        for name in ("payload_mass_kg", "drag_coefficient", "volume_max_m3"):
            require(getattr(self, name) > 0, w, f"balloon.{name}", "> 0", getattr(self, name))
        require(
            self.ballast_mass_kg >= 0, w, "balloon.ballast_mass_kg", ">= 0", self.ballast_mass_kg
        )
        require(
            self.free_lift_min > 0,
            w,
            "balloon.free_lift_min",
            "> 0 (a balloon must rise)",
            self.free_lift_min,
        )
        require(
            self.free_lift_min < self.free_lift_max,
            w,
            "balloon.free_lift_min",
            f"< free_lift_max ({self.free_lift_max})",
            self.free_lift_min,
        )
        require(
            self.free_lift_min <= self.reference_free_lift <= self.free_lift_max,
            w,
            "balloon.reference_free_lift",
            f"within [free_lift_min, free_lift_max] = [{self.free_lift_min}, {self.free_lift_max}]",
            self.reference_free_lift,
        )
        require(
            0 < self.gas_temperature_ratio,
            w,
            "balloon.gas_temperature_ratio",
            "> 0",
            self.gas_temperature_ratio,
        )
        require(
            self.free_lift_steps >= 3, w, "balloon.free_lift_steps", ">= 3", self.free_lift_steps
        )
        try:
            scale_factor(self.free_lift_min, self.reference_free_lift, self)
            if self.model == "thermal":
                check_lift_off(self, site_altitude_m)
        except ValueError as err:
            raise ConfigError(f"{where}: balloon: {err}") from None


@dataclass(frozen=True)
class Zone:
    """One release-zone rectangle. [deg]"""

    lat_min: float
    lat_max: float
    lon_min: float
    lon_max: float

    def validate(self, where: str, key: str) -> None:
        """ConfigError naming the first value of zone ``key`` (``target.zones[i]``) out of range."""
        for name in ("lat_min", "lat_max"):
            value = getattr(self, name)
            require(-90 <= value <= 90, where, f"{key}.{name}", "a latitude in [-90, 90]", value)
        require(
            self.lat_min < self.lat_max,
            where,
            f"{key}.lat_min",
            f"< lat_max ({self.lat_max})",
            self.lat_min,
        )
        require(
            self.lon_min < self.lon_max,
            where,
            f"{key}.lon_min",
            f"< lon_max ({self.lon_max})",
            self.lon_min,
        )

    def overlaps(self, other: Zone) -> bool:
        """Whether the two rectangles share an area (touching edges do not)."""
        return (
            self.lat_min < other.lat_max
            and other.lat_min < self.lat_max
            and self.lon_min < other.lon_max
            and other.lon_min < self.lon_max
        )


@dataclass(frozen=True)
class Target:
    """Release zone: union of non-overlapping rectangles between h1 and h2."""

    altitude_min_m: float
    altitude_max_m: float
    zones: tuple[Zone, ...]

    def validate(self, where: str) -> None:
        """ConfigError naming the first ``target.*`` value out of range, or two zones that
        overlap (P_good sums over rectangles, Eq. 15)."""
        w = where
        require(self.altitude_min_m >= 0, w, "target.altitude_min_m", ">= 0", self.altitude_min_m)
        require(
            self.altitude_min_m <= self.altitude_max_m,
            w,
            "target.altitude_min_m",
            f"<= altitude_max_m ({self.altitude_max_m})",
            self.altitude_min_m,
        )
        require(len(self.zones) > 0, w, "target.zones", "at least one rectangle", [])
        for i, z in enumerate(self.zones):
            key = f"target.zones[{i}]"
            z.validate(w, key)
            for j in range(i):
                require(
                    not self.zones[j].overlaps(z),
                    w,
                    key,
                    f"a rectangle not overlapping target.zones[{j}] (P_good sums over rectangles)",
                    dataclasses.astuple(z),
                )


@dataclass(frozen=True)
class Stats:
    """Altitude grid of trajectories and statistics: step, 2 step, ..., top above the site. [m]"""

    altitude_step_m: float = 250.0
    altitude_top_m: float = 25000.0
    delta: float = 0.1
    """Confidence parameter of the Hoeffding accuracy eps = sqrt(ln(2/delta)/(2n))."""
    min_count: int = 5
    """Fewer conditioning cases than this: an index is reported as undefined."""
    centre: Literal["prediction", "bias_corrected"] = "bias_corrected"
    """Centre of P_good, f_opt, every dispersion ellipse, the campaign coverage and
    verify-sounding: the raw prediction, or the prediction shifted by the fitted mean error
    (DESIGN 4.2). The default is the one whose out-of-sample ellipse coverage is closer to
    nominal on the default world (fit-stats writes both into error_stats.nc, ``centre_*``)."""

    def validate(self, where: str, target: Target) -> None:
        """ConfigError naming the first ``stats.*`` value out of range (the grid must reach
        ``target``'s top)."""
        w = where
        require(self.altitude_step_m > 0, w, "stats.altitude_step_m", "> 0", self.altitude_step_m)
        require(
            self.altitude_top_m >= target.altitude_max_m,
            w,
            "stats.altitude_top_m",
            f">= target.altitude_max_m ({target.altitude_max_m})",
            self.altitude_top_m,
        )
        require(0 < self.delta < 1, w, "stats.delta", "in (0, 1)", self.delta)
        require(self.min_count >= 1, w, "stats.min_count", ">= 1", self.min_count)


@dataclass(frozen=True)
class Decision:
    """Launch-decision procedure (Sec. IV)."""

    p0: float = 0.5
    stop_probability: float = 1e-6
    """P_opt below this counts as zero ("stop")."""

    def validate(self, where: str) -> None:
        """ConfigError naming the first ``decision.*`` value out of range."""
        require(0 <= self.p0 <= 1, where, "decision.p0", "a probability in [0, 1]", self.p0)
        require(
            0 <= self.stop_probability < 1,
            where,
            "decision.stop_probability",
            "in [0, 1)",
            self.stop_probability,
        )


@dataclass(frozen=True)
class Fetch:
    """Public archives that `fetch` reads (DESIGN 4.5); URLs may name a mirror or a test server."""

    analysis: Literal["cds", "arco", "ncei", "none"] = "cds"
    forecast: Literal["gfs", "ecmwf-open", "ncei", "rda", "none"] = "gfs"
    soundings: Literal["igra2", "wyoming", "none"] = "none"
    station: str = ""
    """Radiosonde station for soundings (IGRA2 id such as "ITM00016560", or WMO number)."""
    half_width_deg: float = 4.0
    """Region fetched: site +- this in latitude and longitude, cropped on arrival. [deg]"""
    gfs_resolution_deg: float = 0.25
    """GFS grid: 0.25, 0.5 or 1.0 degrees (the history's download volume: 1, 1/4, 1/16)."""
    gfs_url: str = "https://noaa-gfs-bdp-pds.s3.amazonaws.com"
    ecmwf_url: str = "https://data.ecmwf.int/forecasts"
    arco_url: str = "gs://gcp-public-data-arco-era5/ar/full_37-1h-0p25deg-chunk-1.zarr-v3"
    cds_url: str = "https://cds.climate.copernicus.eu/api"
    cds_grid_deg: float = 0.25
    """ERA5 grid asked of the CDS: 0.25 (native), 0.5 or 1.0 [deg] (download 1, 1/4, 1/16)."""
    ncei_url: str = "https://www.ncei.noaa.gov/thredds"
    """NCEI's THREDDS base (DESIGN 4.6): NCSS answers GFS 0.5 deg forecasts and analyses."""
    rda_url: str = "https://tds.gdex.ucar.edu/thredds"
    """NCAR's THREDDS base (ds084.1): NCSS answers GFS 0.25 deg forecasts since 2015."""
    ncei_accept: Literal["netcdf4", "netcdf"] = "netcdf4"
    """The format NCSS is asked for (netCDF-4, or netCDF-3 where a server lacks it)."""
    igra2_url: str = "https://www1.ncdc.noaa.gov/pub/data/igra"
    """IGRA v2 root (siphon's): station files at data/data-por/<id>-data.txt.zip."""
    wyoming_url: str = "https://weather.uwyo.edu/wsgi"
    """University of Wyoming service (siphon's): sounding?type=TEXT:CSV&datetime=...&id=..."""
    dissemination_delay_h: float = 6.0
    """A forecast run is usable this many hours after its init time. [h]"""
    sounding_tolerance_h: float = 3.0
    """A sounding counts for a launch day if released within this of the launch hour. [h]"""

    def validate(self, where: str) -> None:
        """ConfigError naming the first ``fetch.*`` value out of range."""
        w = where
        require(self.half_width_deg > 0, w, "fetch.half_width_deg", "> 0", self.half_width_deg)
        require(
            self.cds_grid_deg in (0.25, 0.5, 1.0),
            w,
            "fetch.cds_grid_deg",
            "0.25, 0.5 or 1.0",
            self.cds_grid_deg,
        )
        require(
            self.gfs_resolution_deg in (0.25, 0.5, 1.0),
            w,
            "fetch.gfs_resolution_deg",
            "0.25, 0.5 or 1.0",
            self.gfs_resolution_deg,
        )
        require(
            self.dissemination_delay_h >= 0,
            w,
            "fetch.dissemination_delay_h",
            ">= 0 hours",
            self.dissemination_delay_h,
        )
        require(
            self.sounding_tolerance_h > 0,
            w,
            "fetch.sounding_tolerance_h",
            "> 0 hours",
            self.sounding_tolerance_h,
        )


@dataclass(frozen=True)
class Climatology:
    """The planning climatology (`climatology`, DESIGN 4.8)."""

    free_lift_steps: int = 8
    """Free lifts flown per launch: this many on [free_lift_min, free_lift_max], plus the
    reference one."""

    def validate(self, where: str) -> None:
        """ConfigError unless at least two free lifts are flown."""
        steps = self.free_lift_steps
        require(steps >= 2, where, "climatology.free_lift_steps", ">= 2", steps)


@dataclass(frozen=True)
class Output:
    dir: str = "out"


@dataclass(frozen=True)
class Compute:
    scheduler: str = "in-process"
    """"in-process" or "tcp://HOST:PORT" of a dask.distributed scheduler."""

    def validate(self, where: str) -> None:
        """ConfigError unless the scheduler is "in-process" or a tcp:// address."""
        require(
            self.scheduler == "in-process" or self.scheduler.startswith("tcp://"),
            where,
            "compute.scheduler",
            '"in-process" or "tcp://HOST:PORT"',
            self.scheduler,
        )


@dataclass(frozen=True)
class Config:
    """The whole pipeline configuration."""

    site: Site
    schedule: Schedule
    data: Data
    balloon: Balloon
    target: Target
    stats: Stats = field(default_factory=Stats)
    decision: Decision = field(default_factory=Decision)
    output: Output = field(default_factory=Output)
    compute: Compute = field(default_factory=Compute)
    synthetic: Synthetic = field(default_factory=Synthetic)
    fetch: Fetch = field(default_factory=Fetch)
    climatology: Climatology = field(default_factory=Climatology)
    path: Path = Path("config.toml")
    """The file it was read from (not a TOML key)."""
    sha256: str = ""
    """Hash of the file's bytes (not a TOML key)."""

    @property
    def base_dir(self) -> Path:
        """Folder that relative paths in the config are resolved against."""
        return self.path.parent

    def resolve(self, p: str | Path) -> Path:
        """A path from the config, relative to the config file's folder unless absolute."""
        p = Path(p)
        return Path(os.path.normpath(p if p.is_absolute() else self.base_dir / p))

    @property
    def out_dir(self) -> Path:
        return self.resolve(self.output.dir)

    def with_out(self, out: str | Path | None) -> Config:
        """The same config writing under ``out`` (the `--out` option), or itself."""
        if out is None:
            return self
        out_abs = str(Path(out).resolve())
        return dataclasses.replace(self, output=Output(dir=out_abs))

    def with_scheduler(self, scheduler: str | None) -> Config:
        if scheduler is None:
            return self
        return dataclasses.replace(self, compute=Compute(scheduler=scheduler))

    def validate(self) -> Config:
        """Check what types cannot (ranges, orderings, a balloon that rises), section by
        section, each with the sections it depends on; return ``self`` unchanged."""
        w = str(self.path)
        self.site.validate(w)
        self.schedule.validate(w)
        self.balloon.validate(w, self.site.altitude_m)
        self.climatology.validate(w)
        self.target.validate(w)
        self.stats.validate(w, self.target)
        self.decision.validate(w)
        self.fetch.validate(w)
        self.compute.validate(w)
        self.synthetic.validate(w, self.schedule, self.site, enabled=self.data.synthetic)
        return self


_INTERNAL = {"path", "sha256"}


# ----------------------------------------------------------------------------- generic loader


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin is tuple:
        return f"a list of {_type_name(typing.get_args(tp)[0])}"
    if dataclasses.is_dataclass(tp):
        return "a table"
    return {
        str: "a string",
        int: "an integer",
        float: "a number",
        bool: "true or false",
        dt.date: "a date (YYYY-MM-DD)",
    }.get(tp, str(tp))


def _convert(value: Any, tp: Any, key: str, where: str) -> Any:
    """Check and convert one TOML value to type ``tp``; raise ConfigError naming ``key``."""

    def fail() -> typing.NoReturn:
        raise ConfigError(f"{where}: {key}: expected {_type_name(tp)}, got {value!r}")

    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _convert(value, args[0], key, where)
    if origin is Literal:
        if value not in typing.get_args(tp):
            fail()
        return value
    if origin is tuple:
        if not isinstance(value, list):
            fail()
        (item_tp, *_rest) = typing.get_args(tp)
        return tuple(_convert(v, item_tp, f"{key}[{i}]", where) for i, v in enumerate(value))
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            fail()
        return _build(tp, value, key, where)
    if tp is bool:
        if not isinstance(value, bool):
            fail()
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail()
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            fail()
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            fail()
        return value
    if tp is dt.date:
        if isinstance(value, dt.datetime):
            fail()
        if isinstance(value, dt.date):
            return value
        if isinstance(value, str):
            try:
                return dt.date.fromisoformat(value)
            except ValueError:
                fail()
        fail()
    if tp is Path:
        if not isinstance(value, str):
            fail()
        return Path(value)
    raise TypeError(f"unsupported config type {tp!r} for {key}")  # programming error


def _build(cls: type, table: dict, prefix: str, where: str) -> Any:
    """Build dataclass ``cls`` from a TOML table; unknown or missing keys are errors."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.name not in _INTERNAL}
    for k in table:
        if k not in fields:
            raise ConfigError(
                f"{where}: {prefix + '.' if prefix else ''}{k}: unknown key "
                f"(valid keys here: {', '.join(fields)})"
            )
    kwargs = {}
    for name, f in fields.items():
        key = f"{prefix}.{name}" if prefix else name
        if name in table:
            kwargs[name] = _convert(table[name], hints[name], key, where)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{where}: {key}: missing (expected {_type_name(hints[name])})")
    return cls(**kwargs)


def read_toml(path: str | Path) -> tuple[dict, bytes]:
    """Parse a TOML file; a missing or malformed file is a ConfigError."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise ConfigError(f"{path}: cannot read config ({err.strerror or err})") from None
    try:
        return tomllib.loads(raw.decode("utf-8")), raw
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ConfigError(f"{path}: not valid TOML ({err})") from None


def load_dataclass(path: str | Path, cls: type) -> Any:
    """Load a TOML file into dataclass ``cls`` (with ``path`` and ``sha256`` set if it has them)."""
    table, raw = read_toml(path)
    obj = _build(cls, table, "", str(path))
    names = {f.name for f in dataclasses.fields(cls)}
    extra: dict[str, Path | str] = {}
    if "path" in names:
        extra["path"] = Path(path).resolve()
    if "sha256" in names:
        extra["sha256"] = hashlib.sha256(raw).hexdigest()
    return dataclasses.replace(obj, **extra) if extra else obj


# ----------------------------------------------------------------------------- value checks


def require(ok: bool, where: str, key: str, expected: str, got: Any) -> None:
    """Raise ConfigError ``"{where}: {key}: expected {expected}, got {got}"`` unless ``ok``."""
    if not ok:
        raise ConfigError(f"{where}: {key}: expected {expected}, got {got!r}")


def section_values(cfg: Config, sections, excluded=()) -> dict:
    """``{section: {field: value}}`` for ``sections`` of ``cfg``, without the fields named
    ``"section.field"`` in ``excluded``: what a cache key or a fingerprint hashes, derived from
    the dataclasses so that a new field is in it unless excluded on purpose."""
    return {
        name: {
            f.name: getattr(getattr(cfg, name), f.name)
            for f in dataclasses.fields(getattr(cfg, name))
            if f"{name}.{f.name}" not in excluded
        }
        for name in sections
    }


def sha256_of(parts) -> str:
    """Hash of ``parts`` as sorted JSON (dates and paths as text)."""
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()


def load_config(path: str | Path) -> Config:
    """Read and validate a pipeline config (DESIGN 4.2)."""
    return load_dataclass(path, Config).validate()
