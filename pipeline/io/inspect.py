"""`balloon-pipeline inspect FILE... [--config C]`: what the readers make of each file.

For each file: the kind (analysis, forecast, radiosonde and its format), a SYNTHETIC label,
the variables with their units (canonical and as stored), the levels [hPa], the region, the
times or init times and steps, the records or messages left out and why, and what a file
the readers know lacks for which use; with ``--config`` whether the region holds the launch
base. A glob of forecast files also shows the runs they assemble into.

Errors: every file is inspected; a bad file's one-line error is printed (stderr) and the
others are still described. The command then ends with exit 2: with one bad file its own
error is the final line, with several a summary line naming them.

Kinds are tried in the order of :data:`DESCRIBERS`; to add a kind, insert a function
``describe(path, site) -> str | None`` that returns None for files that are not of its kind.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import xarray as xr

from pipeline.errors import DataError, InputError
from pipeline.io.readers import (
    KINDS_READ,
    check_region,
    expand_paths,
    grid_spacing_deg,
    open_dataset_any,
    open_forecast,
)
from pipeline.io.soundings import detect_format, path_length_m, read_soundings
from pipeline.outputs import SYNTHETIC_WORLD
from pipeline.report import Reporter
from pipeline.timeaxis import step_seconds


class Unusable(DataError):
    """A file the readers read but the stages cannot use; ``description`` says what it is."""

    def __init__(self, message: str, description: str):
        super().__init__(message)
        self.description = description


MAX_LISTED = 12
"""Coordinates with more values than this are shown as first..last."""


def _hours(delta: np.ndarray) -> str:
    return f"{float(delta / np.timedelta64(1, 'h')):g} h"


def _times(values: np.ndarray) -> str:
    """'n, first .. last, every dt' for datetimes."""
    text = np.datetime_as_string(values, unit="m")
    if values.size == 1:
        return f"1, {text[0]}"
    gaps = np.unique(np.diff(values))
    every = ", ".join(_hours(g) for g in gaps[:3]) + (" ..." if gaps.size > 3 else "")
    return f"{values.size}, {text[0]} .. {text[-1]}, every {every}"


def _axis(values: np.ndarray, fmt: str = "{:g}") -> str:
    shown = [fmt.format(v) for v in values]
    if len(shown) > MAX_LISTED:
        shown = [*shown[:3], "...", *shown[-3:]]
    return f"{len(values)} ({', '.join(shown)})"


def _range(values: np.ndarray, name: str) -> str:
    step = grid_spacing_deg(values)
    spacing = f" step {step:g}" if step is not None else ""
    return f"{name} {values[0]:g}..{values[-1]:g}{spacing} ({values.size})"


def _variable(ds: xr.Dataset, name: str) -> str:
    var = ds[name]
    raw, units = var.attrs.get("source_variable"), var.attrs.get("source_units")
    stored = f" from '{raw}' [{units}]" if raw is not None else ""
    return f"{name} [{var.attrs.get('units', '?')}]{stored}"


def describe_gridded(path: Path, site=None) -> str:
    """Description of a netCDF/GRIB analysis or forecast; DataError for an unusable file."""
    kind, ds = open_dataset_any(path)
    label = f" {SYNTHETIC_WORLD}" if ds.attrs.get("synthetic") else ""
    lines = [f"{path}: {kind}{label}"]
    if label:
        params = {k: v for k, v in ds.attrs.items() if k not in ("synthetic", "Conventions")}
        text = ", ".join(f"{k}={v}" for k, v in params.items())
        lines.append(f"  generating parameters: {text[:200]}{'...' if len(text) > 200 else ''}")
    lines += [
        "  variables: " + ", ".join(_variable(ds, str(n)) for n in ds.data_vars),
        "  levels [hPa]: " + _axis(ds["level"].values / 100.0),
        *([f"  not read: {ds.attrs['dropped']}"] if ds.attrs.get("dropped") else []),
        "  region: " + _range(ds["lat"].values, "lat") + ", " + _range(ds["lon"].values, "lon"),
    ]
    if kind == "analysis":
        lines.append("  times: " + _times(ds["time"].values))
    else:
        steps = ds["step"].values / np.timedelta64(1, "h")
        lines.append("  init times: " + _times(ds["init"].values))
        lines.append("  steps [h]: " + _axis(steps))
    if ds.attrs.get("skipped"):
        lines.append(f"  damaged, left out: {ds.attrs['skipped']}")
    if ds.attrs.get("not_read"):
        lines.append(f"  other fields (not read): {ds.attrs['not_read']}")
    lacking = unusable_because(ds)
    if lacking:
        lines.append(f"  not usable: {lacking}")
        raise Unusable(f"{path}: not usable: {lacking}", "\n".join(lines))
    if site is not None:
        check_region(ds, site.lat, site.lon, path)
        lines.append(f"  launch base {site.name} ({site.lat:g}, {site.lon:g}): inside the region")
    return "\n".join(lines)


def unusable_because(ds: xr.Dataset) -> str:
    """What a canonical dataset lacks for the stages (build-db, optimize, verify-sounding
    interpolate in a column of pressure levels and bilinearly in lat/lon); "" if nothing."""
    short = [
        f"{ds.sizes[dim]} {what}"
        for dim, what in (("level", "pressure level"), ("lat", "latitude"), ("lon", "longitude"))
        if ds.sizes[dim] < 2
    ]
    if not short:
        return ""
    return (
        f"{', '.join(short)}: build-db, optimize and verify-sounding need at least 2 pressure "
        "levels and a grid of at least 2 x 2 points"
    )


def describe_sounding(path: str | Path) -> str | None:
    """One-paragraph description of a sounding file for `inspect`, or None if not a sounding."""
    if detect_format(path) is None:
        return None
    skipped: list[str] = []
    soundings = read_soundings(path, skipped)
    s = soundings[0]
    p = s.profile
    removed = ", ".join(f"{k} {v}" for k, v in s.removed.items() if v) or "none"
    where = (
        f"station {s.station_lat:.4f}, {s.station_lon:.4f}"
        if s.station_lat is not None
        else "no station position"
    )
    lines = [
        f"{Path(path)}: radiosonde, {s.format}"
        + (f", {len(soundings)} soundings (first shown)" if len(soundings) > 1 else ""),
        f"  station {s.station or '?'}; launch "
        f"{np.datetime_as_string(s.launch_time, 'm') if s.launch_time is not None else '?'}"
        f" UTC; {where}",
        f"  profile: {len(p.altitude_m)} levels of {s.n_rows} rows, "
        f"{p.altitude_m[0]:.0f}-{p.altitude_m[-1]:.0f} m, "
        f"{p.pressure_pa[0] / 100:.1f}-{p.pressure_pa[-1] / 100:.1f} hPa, "
        f"max wind {np.hypot(p.u, p.v).max():.1f} m/s; removed: {removed}"
        + (f"; filled p/T {s.filled}" if s.filled else ""),
    ]
    if skipped:
        shown = "; ".join(skipped[:3]) + (
            f"; ... ({len(skipped) - 3} more)" if len(skipped) > 3 else ""
        )
        lines.append(f"  bad records left out: {len(skipped)}: {shown}")
    if s.track is not None:
        t = s.track
        dur = float(step_seconds(t.time[-1] - t.time[0]))
        lines.append(
            f"  track: {len(t.time)} "
            + ("GPS fixes" if s.positions == "measured" else f"positions ({s.positions})")
            + f" over {dur / 60:.0f} min, "
            f"path {path_length_m(t.lat, t.lon)[-1] / 1e3:.1f} km"
        )
    else:
        lines.append("  track: none (no positions in this format)")
    return "\n".join(lines)


def _describe_sounding(path: Path, site=None) -> str | None:
    return describe_sounding(path)


DESCRIBERS: list[Callable[[Path, object], str | None]] = [_describe_sounding, describe_gridded]
"""Tried in order; the first that does not return None describes the file."""


def describe(path: Path, site=None) -> str:
    """What the readers make of one file (the first describer that claims it)."""
    for describer in DESCRIBERS:
        text = describer(path, site)
        if text is not None:
            return text
    raise DataError(f"{path}: no reader recognises this file; {KINDS_READ}")


def describe_runs(item: str, paths: list[Path]) -> str | None:
    """The forecast runs the gridded files of a glob assemble into, or None when they are not
    forecasts (an analysis glob, radiosondes)."""
    gridded = [p for p in paths if detect_format(p) is None]
    if len(gridded) < 2:
        return None
    try:
        ds = open_forecast(gridded, check=False)
    except DataError as err:
        if "is an analysis" in str(err):
            return None
        raise
    inits = np.datetime_as_string(ds["init"].values, unit="m")
    steps = ds["step"].values / np.timedelta64(1, "h")
    complete = ds["u"].isel(level=0, lat=0, lon=0).notnull().values
    lines = [f"{item}: {len(gridded)} files -> {len(inits)} forecast run(s)"]
    for i, init in enumerate(inits):
        have = steps[complete[i]]
        lines.append(f"  run {init}: steps [h] {_axis(have)}")
    return "\n".join(lines)


def run(files, rep: Reporter, config_path: str | None = None) -> list[Path]:
    """Describe every file (rep.result); raise DataError at the end if any was bad."""
    site = None
    if config_path is not None:
        from pipeline.config import load_config

        site = load_config(config_path).site
    errors: list[InputError] = []
    groups: list[tuple[str, list[Path]]] = []
    for item in files:
        try:
            groups.append((str(item), expand_paths(item)))
        except InputError as err:
            errors.append(err)
    total = sum(len(paths) for _, paths in groups) + len(errors)
    for item, paths in groups:
        for path in paths:
            try:
                rep.result(describe(path, site))
            except Unusable as err:
                rep.result(err.description)
                errors.append(err)
            except InputError as err:
                errors.append(err)
        try:
            runs = describe_runs(item, paths) if len(paths) > 1 else None
        except InputError as err:
            errors.append(err)
            continue
        if runs is not None:
            rep.result(runs)
    if len(errors) == 1:
        raise errors[0]
    if errors:
        for error in errors:
            print(f"error: {error}", file=rep.stream, flush=True)
        raise DataError(f"inspect: {len(errors)} of {total} inputs are not usable (errors above)")
    return []
