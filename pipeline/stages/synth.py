"""`synth`: write the synthetic world where the config's [data] globs point (DESIGN 7).

Analyses go in ERA5 conventions (pipeline.io.writers.write_era5_analysis), forecasts in
ECMWF init_time conventions (write_forecast), one file per month (the glob's ``*`` becomes
YYYYMM; a glob without ``*`` is one file). Every file is written atomically; a marker file
``.synthetic_world.json`` beside the analyses, written last, lists the files and the
fingerprint of the parameters that made them, so an interrupted synth leaves a world that
:func:`ensure_world` treats as absent. Real data are never overwritten: `synth` refuses to
run unless ``[data] synthetic = true``.
"""

from __future__ import annotations

import fnmatch
import json
import os
import time
from pathlib import Path

import numpy as np
import xarray as xr

from pipeline.atmosphere.synthetic.layout import WorldParameters
from pipeline.atmosphere.synthetic.statistics import format_statistics, world_statistics
from pipeline.atmosphere.synthetic.world import World
from pipeline.config import section_values, sha256_of
from pipeline.days import all_days
from pipeline.errors import InputError
from pipeline.io.atomic import write_json_atomic
from pipeline.io.writers import write_era5_analysis, write_forecast
from pipeline.outputs import SYNTHETIC_WORLD

MARKER_NAME = ".synthetic_world.json"
GENERATOR_VERSION = 1
"""Bump when the generator changes what a given config produces (forces a rewrite)."""
STATS_LEVEL_PA = 25_000.0


def _template(cfg, key: str) -> Path:
    """The resolved path of [data] ``key`` with at most one ``*`` in its file name."""
    glob = getattr(cfg.data, key)
    path = cfg.resolve(glob).resolve()
    if (
        any(ch in str(path.parent) for ch in "*?[")
        or any(ch in path.name for ch in "?[")
        or (path.name.count("*") > 1)
    ):
        raise InputError(
            f"{cfg.path}: data.{key}: expected a path whose file name has at most one '*' "
            f"(replaced by YYYYMM when synth writes the world), got {glob!r}"
        )
    if path.suffix not in (".nc", ".nc4"):
        raise InputError(
            f"{cfg.path}: data.{key}: synth writes netCDF; expected a name ending in .nc, "
            f"got {glob!r}"
        )
    return path


def _file(template: Path, tag: str) -> Path:
    return template.with_name(template.name.replace("*", tag))


def _month_groups(times: np.ndarray, template: Path) -> list[tuple[Path, np.ndarray]]:
    """(file path, times) per calendar month of ``times``, or one file without ``*``."""
    if "*" not in template.name:
        return [(template, times)]
    months = times.astype("datetime64[M]")
    return [
        (_file(template, str(m).replace("-", "")), times[months == m]) for m in np.unique(months)
    ]


def world_parameters(cfg) -> WorldParameters:
    """The world's value object from the config: [synthetic], site, leads, every launch day."""
    return WorldParameters(
        synthetic=cfg.synthetic,
        site_name=cfg.site.name,
        site_lat=cfg.site.lat,
        site_lon=cfg.site.lon,
        sounding_lead_h=cfg.schedule.sounding_lead_h,
        forecast_leads_h=tuple(cfg.schedule.forecast_leads_h),
        days=all_days(cfg),
    )


WORLD_SECTIONS = ("site", "schedule", "synthetic", "data")
NOT_IN_WORLD = ("schedule.decision_lead_h", "data.soundings")
"""Fields of WORLD_SECTIONS that do not change the world's files (when the decision is
due; where radiosondes are kept)."""


def world_fingerprint(cfg) -> str:
    """Hash of everything that decides the world's content (not the balloon or the output)."""
    return sha256_of(
        {"version": GENERATOR_VERSION} | section_values(cfg, WORLD_SECTIONS, NOT_IN_WORLD)
    )


def _plan(cfg, world: World) -> tuple[list, list, Path]:
    a_tpl, f_tpl = _template(cfg, "analysis"), _template(cfg, "forecast")
    for name, tpl, other in (("analysis", a_tpl, f_tpl), ("forecast", f_tpl, a_tpl)):
        probe = _file(other, "200001")
        if fnmatch.fnmatch(str(probe), str(tpl)):
            raise InputError(
                f"{cfg.path}: data.{name}: glob {str(tpl)!r} also matches the "
                f"{'forecast' if name == 'analysis' else 'analysis'} files ({probe.name}); "
                "give analyses and forecasts different names"
            )
    analyses = _month_groups(world.spec.analysis_times, a_tpl)
    forecasts = _month_groups(world.spec.forecast_inits, f_tpl)
    return analyses, forecasts, a_tpl.parent / MARKER_NAME


def _read_marker(marker: Path) -> dict:
    try:
        return json.loads(marker.read_text())
    except (OSError, json.JSONDecodeError):
        return {}


def _marker_files(marker: Path, info: dict) -> list[Path]:
    """The files a marker lists (relative to its folder), resolved."""
    return [(marker.parent / p).resolve() for p in info.get("files", [])]


def _require_synthetic(cfg) -> None:
    if not cfg.data.synthetic:
        raise InputError(
            f"{cfg.path}: data.synthetic: expected true for `synth` (it refuses to overwrite "
            f"what the config says are real data: {cfg.data.analysis}, {cfg.data.forecast})"
        )


def run(cfg, rep, **options) -> list[Path]:
    """Write the whole synthetic world; return the files written (marker last)."""
    _require_synthetic(cfg)
    t0 = time.monotonic()
    world = World(world_parameters(cfg))
    analyses, forecasts, marker = _plan(cfg, world)
    previous = _read_marker(marker)
    marker.unlink(missing_ok=True)  # until the marker is back, the world counts as absent
    written, stats_a, stats_f = [], [], []
    spec = world.spec
    rep.info(
        f"synth: {SYNTHETIC_WORLD}, {len(spec.analysis_times)} analysis times, "
        f"{len(spec.forecast_inits)} forecast runs x {len(spec.forecast_steps_h)} steps, "
        f"{spec.lat.size} x {spec.lon.size} points, {spec.level_pa.size} levels"
    )
    for path, times in rep.progress(analyses, label="analyses"):
        ds = world.analysis_dataset(times)
        write_era5_analysis(ds, path, naming="old")
        stats_a.append(ds[["u", "v"]].sel(level=[STATS_LEVEL_PA]))
        written.append(path)
        rep.wrote(path)
    for path, inits in rep.progress(forecasts, label="forecasts"):
        ds = world.forecast_dataset(inits)
        write_forecast(ds, path, style="init_time")
        stats_f.append(ds[["u", "v"]].sel(level=[STATS_LEVEL_PA]))
        written.append(path)
        rep.wrote(path)
    for old in _marker_files(marker, previous):  # files of an earlier world this one lacks
        if old not in written and old.exists():
            old.unlink()
            rep.detail(f"removed {old} (not part of the new world)")
    stats = world_statistics(
        xr.concat(stats_a, "time"), xr.concat(stats_f, "init"), world_parameters(cfg)
    )
    size = sum(p.stat().st_size for p in written)
    write_json_atomic(
        marker,
        {
            "fingerprint": world_fingerprint(cfg),
            "config": cfg.path.name,
            "files": [os.path.relpath(p, marker.parent) for p in written],
            "statistics": stats,
        },
    )
    rep.wrote(marker)
    rep.result(format_statistics(stats))
    rep.info(f"synth: {len(written)} files, {size / 1e6:.1f} MB in {time.monotonic() - t0:.1f} s")
    return [*written, marker]


def world_present(cfg) -> bool:
    """True when the marker of a world made from this config exists with all its files."""
    marker = _template(cfg, "analysis").parent / MARKER_NAME
    info = _read_marker(marker)
    files = _marker_files(marker, info)
    return (
        info.get("fingerprint") == world_fingerprint(cfg)
        and bool(files)
        and all(p.exists() for p in files)
    )


def ensure_world(cfg, rep) -> bool:
    """Write the world if the config asks for one and it is absent or stale; True if written."""
    if not cfg.data.synthetic:
        return False
    if world_present(cfg):
        rep.detail(f"synth: the synthetic world of {cfg.path} is present")
        return False
    run(cfg, rep)
    return True
