"""`build-db`: ascent trajectories of every source and day -> OUT/trajectories.nc (DESIGN 4.4).

For each launch day of the history and the campaign (pipeline.days.all_days) and the
reference ascent profile t_h(h) (pipeline.balloon.ascent, Morani Eqs. 6-11), the sources:

- "sounding": the analysis at launch - sounding_lead_h, frozen in time;
- "fc-LL": the forecast run available LL hours before launch (the latest init, on the
  data's init hours, at or before launch - LL), followed in valid time;
- "actual": the analyses, followed in time.

A day whose data are incomplete (the sounding analysis, an analysis hour of the ascent, a
forecast init or a step of the ascent missing, or NaN in any of them) is skipped and listed
with its reason in manifest.json. Days are integrated in blocks of dates (BLOCK_DAYS, or
BLOCK_LAUNCHES launches in a window) through
pipeline.compute (dask), every source of a block in three vectorised calls. A re-run keeps
the days already in trajectories.nc when the parts of the configuration that shape the
trajectories are unchanged (:mod:`pipeline.build_key`) and computes only the
missing days.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import partial
from importlib import metadata
from pathlib import Path

import numpy as np
import xarray as xr

from pipeline.atmosphere.wind_field import AnalysisField, ForecastField
from pipeline.balloon.ascent import AscentProfile, flight_duration_s
from pipeline.build_key import build_sha256
from pipeline.compute import map_blocks
from pipeline.config import Config
from pipeline.coverage import data_availability
from pipeline.days import (
    all_days,
    altitude_grid,
    date_blocks,
    on_dates,
    reference_ascent,
    source_names,
)
from pipeline.io.atomic import write_netcdf_atomic
from pipeline.io.inputs import input_paths
from pipeline.io.manifest import describe_inputs, update_manifest
from pipeline.io.products import is_synthetic
from pipeline.io.readers import check_region, open_cached
from pipeline.outputs import TRAJECTORIES_NAME, lead_source, product_attrs, synthetic_label
from pipeline.timeaxis import iso, launch_label, to_seconds
from pipeline.trajectory import integrate_ascents

BLOCK_DAYS = 32
"""Days per dask task (every source of a block goes through three vectorised calls)."""
BLOCK_LAUNCHES = 96
"""Launches per dask task in a launch window (4 days of 24 hours): a block's runs share
their snapshots, which are read once per block."""
SUBSTEPS = 1
"""Integration steps per altitude-grid interval (pipeline.trajectory)."""
SCHEME = "explicit midpoint in altitude, one wind evaluation per step, pipeline.trajectory"


@dataclass
class BlockResult:
    """Trajectories of the days of one block that could be built, and why others were not."""

    days: np.ndarray
    """Launch datetimes (d,) datetime64[ns]."""
    lat: np.ndarray
    """(d, source, altitude) [deg]."""
    lon: np.ndarray
    left_data: np.ndarray
    """(d, source) bool: the trajectory left the data before the top."""
    skipped: dict[str, str]
    """{YYYY-MM-DD: reason}"""


# ----------------------------------------------------------------------------- inputs


# ----------------------------------------------------------------------------- one block


def build_block(
    days, *, config: Config, profile: AscentProfile, analysis_paths, forecast_paths
) -> BlockResult:
    """Trajectories of every source for the launch ``days`` (one dask task)."""
    sc = config.schedule
    leads = [int(s[3:]) for s in source_names(sc) if s.startswith("fc-")]
    n_src, m = len(leads) + 2, profile.altitude_m.size
    ana, fc = open_cached("analysis", analysis_paths), open_cached("forecast", forecast_paths)
    launch_s = to_seconds(np.asarray(days, dtype="datetime64[ns]"))
    top_s = flight_duration_s(profile.t_h_s)  # build-db flies the reference free lift
    reason, inits = data_availability(
        launch_s, top_s, ana, fc, leads, sounding_lead_h=sc.sounding_lead_h
    )
    ok = np.flatnonzero(reason == "")
    k = ok.size
    lat = np.full((k, n_src, m), np.nan)
    lon = np.full((k, n_src, m), np.nan)
    left = np.zeros((k, n_src), dtype=bool)
    if k:
        t0, t1 = launch_s[ok], launch_s[ok] + top_s
        lat0 = np.full(k, config.site.lat)
        lon0 = np.full(k, config.site.lon)
        integrate = partial(
            integrate_ascents, launch_altitude_m=config.site.altitude_m, substeps=SUBSTEPS
        )
        alt, t_h = profile.altitude_m, profile.t_h_s
        runs = np.arange(k)
        fields = {
            0: AnalysisField.from_dataset(ana, t0, t1, frozen_at=t0 - sc.sounding_lead_h * 3600.0),
            n_src - 1: AnalysisField.from_dataset(ana, t0, t1),
        }
        for j, f in fields.items():
            tr = integrate(f, t0, lat0, lon0, alt, t_h, run=runs)
            lat[:, j], lon[:, j], left[:, j] = tr.lat, tr.lon, tr.left_data
            for i in np.flatnonzero(~f.finite_run):
                reason[ok[i]] = f"NaN in the analyses ({'sounding' if j == 0 else 'actual'})"
        fc_inits = np.concatenate([inits[lead][ok] for lead in leads])
        fcf = ForecastField.from_dataset(
            fc, fc_inits, np.tile(t0, len(leads)), np.tile(t1, len(leads))
        )
        tr = integrate(
            fcf,
            np.tile(t0, len(leads)),
            np.tile(lat0, len(leads)),
            np.tile(lon0, len(leads)),
            alt,
            t_h,
            run=np.arange(k * len(leads)),
        )
        shape = (len(leads), k, m)
        lat[:, 1:-1] = np.moveaxis(tr.lat.reshape(shape), 0, 1)
        lon[:, 1:-1] = np.moveaxis(tr.lon.reshape(shape), 0, 1)
        left[:, 1:-1] = tr.left_data.reshape(len(leads), k).T
        for r in np.flatnonzero(~fcf.finite_run):
            lead, i = leads[r // k], r % k
            if reason[ok[i]] == "":
                reason[ok[i]] = f"NaN in forecast {iso(fc_inits[r])} ({lead_source(lead)})"
    good = reason[ok] == ""
    days = np.asarray(days, dtype="datetime64[ns]")
    skipped = {
        launch_label(days[i], sc.windowed): str(reason[i]) for i in np.flatnonzero(reason != "")
    }
    return BlockResult(days[ok][good], lat[good], lon[good], left[good], skipped)


# ----------------------------------------------------------------------------- the stage


def _existing(path: Path, build_hash: str, days: np.ndarray, rep) -> xr.Dataset | None:
    """The days of an earlier trajectories.nc worth keeping (same build hash, still wanted)."""
    if not path.exists():
        return None
    try:
        with xr.open_dataset(path) as old:
            old = old.load()
    except (OSError, ValueError) as err:
        rep.warn(f"{path}: cannot read the existing database ({err}); rebuilding it")
        return None
    if old.attrs.get("build_sha256") != build_hash:
        rep.info(f"{path}: built with other trajectory settings; rebuilding every day")
        return None
    return old.sel(day=old["day"].values[np.isin(old["day"].values, days)])


def _dataset(days, lat, lon, left, sources, profile: AscentProfile, attrs: dict) -> xr.Dataset:
    deg = {"north": "degrees_north", "east": "degrees_east"}
    ds = xr.Dataset(
        {
            "lat": (
                ("day", "source", "altitude"),
                lat,
                {
                    "units": deg["north"],
                    "standard_name": "latitude",
                    "long_name": "balloon latitude when reaching the altitude",
                },
            ),
            "lon": (
                ("day", "source", "altitude"),
                lon,
                {
                    "units": deg["east"],
                    "standard_name": "longitude",
                    "long_name": "balloon longitude when reaching the altitude "
                    "(continuous from the launch longitude)",
                },
            ),
            "t_h": (
                ("altitude",),
                profile.t_h_s,
                {
                    "units": "s",
                    "long_name": "time since launch at which the reference "
                    "ascent reaches the altitude (the same for every day and source: Morani "
                    "Eqs. 6-11); NaN above the ceiling",
                },
            ),
            "rate_of_climb": (
                ("altitude",),
                profile.rate_of_climb_m_s,
                {"units": "m s-1", "long_name": "reference rate of climb"},
            ),
            "left_data": (
                ("day", "source"),
                left.astype(np.int8),
                {
                    "long_name": "1 where the trajectory left the wind data (above the "
                    "top level, outside the region or time span)",
                    "flag_values": np.array([0, 1], np.int8),
                    "flag_meanings": "complete left_data",
                },
            ),
        },
        coords={
            "day": ("day", days, {"long_name": "launch time (UTC)", "standard_name": "time"}),
            "source": (
                "source",
                np.array(sources, dtype=object),
                {"long_name": "wind source of the trajectory"},
            ),
            "altitude": (
                "altitude",
                profile.altitude_m,
                {
                    "units": "m",
                    "standard_name": "altitude",
                    "positive": "up",
                    "long_name": "geometric altitude above mean sea level",
                },
            ),
        },
        attrs=attrs,
    )
    return ds


def _encoding(ds: xr.Dataset) -> dict:
    enc: dict[str, dict[str, object]] = {
        v: {"zlib": True, "complevel": 1, "_FillValue": np.nan}
        for v in ("lat", "lon", "t_h", "rate_of_climb")
    }
    enc["left_data"] = {"_FillValue": None}
    return enc


def run(cfg: Config, rep, **options) -> list[Path]:
    """Build (or bring up to date) OUT/trajectories.nc; returns [its path, manifest]."""
    t_start = time.monotonic()
    out_path = cfg.out_dir / TRAJECTORIES_NAME
    sources = source_names(cfg.schedule)
    alt = altitude_grid(cfg.stats, cfg.site.altitude_m)
    profile = reference_ascent(cfg, alt)
    build_hash = build_sha256(cfg, [SCHEME, SUBSTEPS])
    days = all_days(cfg)
    a_paths, f_paths = input_paths(cfg)
    ana, fc = open_cached("analysis", a_paths), open_cached("forecast", f_paths)
    for ds, paths in ((ana, a_paths), (fc, f_paths)):
        check_region(ds, cfg.site.lat, cfg.site.lon, paths[0])
        if "damaged" in ds.attrs:
            rep.warn(f"build-db: damaged records left out: {ds.attrs['damaged']}")
    kept = _existing(out_path, build_hash, days, rep)
    todo = days if kept is None else days[~np.isin(days, kept["day"].values)]
    rep.info(
        f"build-db: {todo.size} day(s) to compute"
        + (f", {kept.sizes['day']} kept from {out_path}" if kept is not None else "")
    )
    blocks = [on_dates(todo, d) for d in date_blocks([todo], BLOCK_DAYS, BLOCK_LAUNCHES)]
    results = map_blocks(
        build_block,
        blocks,
        cfg,
        rep,
        label="build-db",
        config=cfg,
        profile=profile,
        analysis_paths=tuple(a_paths),
        forecast_paths=tuple(f_paths),
    )
    n_src, m = len(sources), alt.size
    pieces = [(r.days, r.lat, r.lon, r.left_data) for r in results]
    if kept is not None:
        pieces.append(
            (
                kept["day"].values,
                kept["lat"].values,
                kept["lon"].values,
                kept["left_data"].values > 0,
            )
        )
    pieces.append(
        (
            np.array([], "datetime64[ns]"),
            np.empty((0, n_src, m)),
            np.empty((0, n_src, m)),
            np.zeros((0, n_src), bool),
        )
    )
    built, lat, lon, left = (np.concatenate(p) for p in zip(*pieces, strict=True))
    order = np.argsort(built, kind="stable")
    built, lat, lon, left = built[order], lat[order], lon[order], left[order]
    skipped = {d: why for r in results for d, why in r.skipped.items()}
    synthetic = int(is_synthetic(cfg, ana, fc))
    version = metadata.version("balloon-pipeline")
    attrs = product_attrs(
        cfg,
        title="Balloon ascent trajectories per launch day and wind source",
        history=f"balloon-pipeline {version} build-db --config {cfg.path.name}",
        source=f"analyses {cfg.data.analysis}, forecasts {cfg.data.forecast}"
        + synthetic_label(bool(synthetic)),
        build_sha256=build_hash,
        synthetic=synthetic,
        ascent_model=cfg.balloon.model,
        reference_free_lift=cfg.balloon.reference_free_lift,
        ceiling_m=profile.ceiling_m,
        integration_scheme=f"{SCHEME}; {SUBSTEPS} step(s) per altitude interval",
        launch_lat=cfg.site.lat,
        launch_lon=cfg.site.lon,
        launch_altitude_m=cfg.site.altitude_m,
    )
    ds = _dataset(built, lat, lon, left, sources, profile, attrs)
    write_netcdf_atomic(ds, out_path, encoding=_encoding(ds))
    rep.wrote(out_path)
    left_counts = {s: int(n) for s, n in zip(sources, left.sum(axis=0).tolist(), strict=True)}
    manifest = update_manifest(
        cfg,
        "build-db",
        timing_s=time.monotonic() - t_start,
        inputs=describe_inputs([*a_paths, *f_paths]),
        skipped=skipped,
        extra={
            "days_built": int(built.size),
            "days_computed": int(todo.size - len(skipped)),
            "days_kept": 0 if kept is None else int(kept.sizes["day"]),
            "left_data": left_counts,
            "damaged_records": [ds.attrs["damaged"] for ds in (ana, fc) if "damaged" in ds.attrs],
        },
    )
    _report(rep, built.size, todo.size - len(skipped), skipped, left_counts)
    return [out_path, manifest]


def _report(rep, n_built: int, n_new: int, skipped: dict, left_counts: dict) -> None:
    lines = [
        f"build-db: {n_built} day(s) in the database ({n_new} computed now), {len(skipped)} skipped"
    ]
    for day, why in list(skipped.items())[:20]:
        lines.append(f"  skipped {day}: {why}")
    if len(skipped) > 20:
        lines.append(f"  ... and {len(skipped) - 20} more (manifest.json lists all)")
    stopped = {s: n for s, n in left_counts.items() if n}
    lines.append(
        "  trajectories that left the data: "
        + (", ".join(f"{s} {n}" for s, n in stopped.items()) if stopped else "none")
    )
    rep.result("\n".join(lines))
