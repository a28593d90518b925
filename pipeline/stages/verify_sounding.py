"""`verify-sounding`: predictions against real radiosonde ascents (Morani et al. 2009, Sec. V.A;
the method is :mod:`pipeline.verification.sounding`), with the 99.73 % ellipses of Eq. (12)
built from OUT/error_stats.nc. Writes OUT/verify/<stem>.csv per sounding,
OUT/verify/summary.csv for a glob, and OUT/recordings/verify-<stem>.rrd. In a glob, a sounding
that cannot be read or that the chosen gridded data do not cover is skipped (a warning, and
listed in the manifest); a single file is an error (exit 2).
"""

from __future__ import annotations

import glob
import io
import time
from pathlib import Path

import numpy as np

from pipeline.errors import DataError, InputError
from pipeline.io import products
from pipeline.io.atomic import write_csv_atomic, write_netcdf_atomic
from pipeline.io.manifest import describe_inputs, update_manifest
from pipeline.io.soundings import open_sounding
from pipeline.outputs import ERROR_STATS_NAME, RECORDINGS_DIR, lead_source, product_attrs
from pipeline.report import Reporter
from pipeline.stats.dispersion import PAPER_LEVEL
from pipeline.verification.season import (
    SEASON_TITLE,
    format_table,
    season_dataset,
    season_sources,
    summarise_season,
)
from pipeline.verification.sounding import (
    GriddedData,
    SeasonSkipped,
    Verification,
    flight_track,
    season_tables,
    verify,
    wind_source,
)

WIND_SOURCES = ("analysis", "forecast", "sounding")
MAX_ALTITUDE_M = 60_000.0
"""Top of the output altitude grid (above any radiosonde burst). [m]"""
REPORT_ALTITUDES_M = (10_000.0, 20_000.0)
"""Altitudes whose errors the printed summary shows. [m]"""


def load_error_stats(path: Path, source: str | None, centre: str, rep):
    """Statistics of ``source`` from error_stats.nc under ``centre`` ([stats] centre), or
    None with a warning when the file or the source is absent (the ellipses are optional)."""
    if source is None:
        rep.info("no ellipses: the analysis at flight time is the reference of the statistics")
        return None
    if not path.is_file():
        rep.warn(f"{path}: not found, no ellipses (run `balloon-pipeline fit-stats` first)")
        return None
    sources = products.error_stats_sources(path)
    if source not in sources:
        rep.warn(f"{path}: no source {source!r} (has {sources}), no ellipses")
        return None
    return products.read_error_stats(path, [source], centre=centre)  # or a DataError


def write_season(
    cfg, rep, results, chosen, stats, altitudes_m, gridded
) -> tuple[list[Path], SeasonSkipped]:
    """OUT/verify/summary.csv, summary.nc and recordings/verify-season.rrd; prints the table."""
    from pipeline.recording.season import record_season

    silent = Reporter(-1, stream=io.StringIO())

    def stats_of(name: str):
        if name == chosen:
            return stats
        stats_name = None if name == "analysis" else name
        return load_error_stats(
            cfg.out_dir / ERROR_STATS_NAME, stats_name, cfg.stats.centre, silent
        )

    tables, skipped = season_tables(cfg, results, stats_of, altitudes_m, gridded, rep)
    names = [name for name, _, _ in season_sources(cfg.schedule.forecast_leads_h)]
    summary = summarise_season(tables, names)
    out = cfg.out_dir / "verify"
    csv = write_csv_atomic(summary, out / "summary.csv", float_format="%.6f")
    ds = season_dataset(
        summary,
        product_attrs(
            cfg,
            title=SEASON_TITLE,
            history="balloon-pipeline verify-sounding",
            source=f"{len(results)} radiosonde ascents; analyses {cfg.data.analysis}, "
            f"forecasts {cfg.data.forecast}",
            synthetic=int(products.is_synthetic(cfg)),
            soundings=len(results),
        ),
    )
    nc = write_netcdf_atomic(ds, out / "summary.nc")
    rrd = record_season(ds, cfg.out_dir / RECORDINGS_DIR / "verify-season.rrd")
    for path in (csv, nc, rrd):
        rep.wrote(path)
    cut = summary.groupby("source", sort=False)["n_cut"].max()
    rep.result(
        f"season summary over {len(results)} soundings (bias/std of Eq. 1 errors [m/s], of "
        f"the position error [km], share inside the Eq. 12 ellipses):\n" + format_table(summary)
    )
    if cut.any():
        rep.result(
            "cut where the prediction left the data region (soundings, at most per altitude): "
            + ", ".join(f"{k} {v}" for k, v in cut.items() if v)
        )
    for name, what in skipped.items():
        if isinstance(what, dict):
            rep.info(
                f"season summary: {name}: {len(what)} of {len(results)} soundings not covered "
                "by its data (listed in the manifest)"
            )
    return [csv, nc, rrd], skipped


def _summary_line(r: Verification) -> str:
    tab = r.table
    parts = [
        f"{r.sounding.stem}: {r.label}; max error {np.nanmax(r.error_m) / 1e3:.2f} km "
        f"over a {r.path_m[-1] / 1e3:.1f} km path"
    ]
    for h in REPORT_ALTITUDES_M:
        row = tab[np.isclose(tab["altitude_m"], h)]
        if len(row):
            parts.append(f"at {h / 1e3:.0f} km {row['error_m'].iloc[0] / 1e3:.2f} km")
    cov = tab["inside_ellipse"].dropna()
    if len(cov):
        parts.append(
            f"inside the {100 * PAPER_LEVEL:.2f} % ellipse at {int(cov.sum())}/{len(cov)} altitudes"
        )
    return "; ".join(parts)


def _expand(pattern: str | Path) -> tuple[list[Path], bool]:
    """Files named by ``pattern`` (a path or a glob) and whether it was a glob."""
    text = str(pattern)
    if Path(text).is_file():
        return [Path(text)], False
    is_glob = any(c in text for c in "*?[")
    files = sorted(Path(p) for p in glob.glob(text) if Path(p).is_file())
    if not files:
        raise InputError(
            f"--sounding {text}: no such file" + (" (no file matches the glob)" if is_glob else "")
        )
    return files, is_glob


def run(cfg, rep, sounding=None, wind: str = "forecast", lead: int | None = None) -> list[Path]:
    """Verify predictions against the soundings named by ``sounding`` (a file or a glob)."""
    from pipeline.recording.sounding import record_verification

    t_start = time.monotonic()
    if sounding is None and cfg.data.soundings:
        sounding = str(cfg.resolve(cfg.data.soundings))  # where fetch writes them
    if sounding is None:
        raise InputError(
            "verify-sounding: --sounding FILE_OR_GLOB is required (or [data] soundings)"
        )
    if wind not in WIND_SOURCES:
        raise InputError(f"verify-sounding: --wind {wind!r}: expected one of {WIND_SOURCES}")
    if lead is not None and wind != "forecast":
        raise InputError(f"verify-sounding: --lead applies to --wind forecast, not --wind {wind}")
    leads = cfg.schedule.forecast_leads_h
    if wind == "forecast":
        lead = min(leads) if lead is None else lead
        if lead not in leads:
            raise InputError(
                f"verify-sounding: --lead {lead}: expected one of the configured "
                f"[schedule] forecast_leads_h {list(leads)}"
            )
    files, is_glob = _expand(sounding)
    gridded = GriddedData(cfg, wind) if wind != "sounding" else None
    if gridded is not None:
        gridded.dataset()  # unreadable gridded data end the command before any sounding
    out = cfg.out_dir
    stats_source = {
        "sounding": "sounding",
        "analysis": None,
        "forecast": lead_source(lead) if lead is not None else None,
    }[wind]
    # the stats grid's multiples of the step, continued up to any sounding's top
    step = cfg.stats.altitude_step_m
    altitudes_m = step * np.arange(1, int(MAX_ALTITUDE_M // step) + 1)

    written: list[Path] = []
    results: list[Verification] = []
    skipped: dict[str, str] = {}
    bad_records: list[str] = []
    for path in rep.progress(files, label="verify-sounding"):
        try:
            bad: list[str] = []
            s = open_sounding(path, skipped=bad)
            for why in bad:
                rep.warn(f"{path}: bad record left out: {why}")
            bad_records += [f"{path}: {why}" for why in bad]
            flight_track(s)  # a DataError without positions
            source = wind_source(s, wind, lead, gridded)
        except DataError as err:
            if not is_glob:
                raise
            skipped[str(path)] = str(err)
            rep.warn(str(err))
            continue
        if not results:  # the statistics once, after the first good sounding
            stats = load_error_stats(out / ERROR_STATS_NAME, stats_source, cfg.stats.centre, rep)
        result = verify(s, source, altitudes_m, stats)
        results.append(result)
        csv = write_csv_atomic(result.table, out / "verify" / f"{s.stem}.csv", float_format="%.6f")
        rep.wrote(csv)
        rrd = record_verification(result, out / RECORDINGS_DIR / f"verify-{s.stem}.rrd")
        rep.wrote(rrd)
        written += [csv, rrd]
        rep.result(_summary_line(result))
    if not results:
        raise InputError(
            f"--sounding {sounding}: no sounding could be verified ({len(skipped)} skipped: "
            f"no GPS track, unreadable, or not covered by the {wind} data; see the warnings)"
        )
    season_skipped: SeasonSkipped = {}
    if is_glob:
        chosen = {"sounding": "sounding", "analysis": "analysis"}.get(wind, stats_source)
        gridded_by_wind = {wind: gridded} if gridded is not None else {}
        paths, season_skipped = write_season(
            cfg, rep, results, chosen, stats, altitudes_m, gridded_by_wind
        )
        written += paths
    update_manifest(
        cfg,
        "verify-sounding",
        timing_s=time.monotonic() - t_start,
        inputs=describe_inputs([r.sounding.path for r in results]),
        skipped=skipped,
        extra={
            "wind": wind,
            "lead_h": lead,
            "season_skipped": season_skipped,
            "bad_records": bad_records,
        },
    )
    return written
