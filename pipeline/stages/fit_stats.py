"""`fit-stats`: velocity-error statistics per source and altitude (Morani et al. 2009, Sec. II.B).

Reads OUT/trajectories.nc, computes e_east, e_north (Eq. 1, actual minus predicted) of every
source on every day, fits mean, std and normality tests on the history days only, measures
the out-of-sample coverage of the Eq. (12) ellipses, and writes OUT/error_stats.nc (DESIGN 4.4).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
import xarray as xr

from pipeline.days import campaign_days, launch_hour
from pipeline.errors import DataError
from pipeline.io.atomic import write_netcdf_atomic
from pipeline.io.manifest import describe_inputs, update_manifest
from pipeline.io.products import ACTUAL, TrajectoryDB, history_mask, open_trajectories, skipped_days
from pipeline.outputs import ERROR_STATS_NAME, product_attrs, synthetic_label
from pipeline.stats.calibration import (
    CALIBRATION_FOLDS,
    CALIBRATION_LEVELS,
    coverage_counts,
    coverage_cross_validated,
    coverage_error,
)
from pipeline.stats.dispersion import PAPER_LEVEL, k_for_level
from pipeline.stats.error_stats import BIAS_CORRECTED, CENTRES
from pipeline.stats.gaussian import fit_gaussian, normality_tests
from pipeline.stats.velocity import velocity_errors

"""The ellipse centres of ``coverage`` (dimension ``centre``), in that order."""
CENTRE_DEFAULT_REASON = (
    "The default is bias_corrected: on the default synthetic world its out-of-sample ellipse "
    "coverage is closer to nominal (mean |coverage - nominal| 0.38 % against 0.51 % centred "
    "on the prediction, forecast sources pooled over 19-21 km; 99.72 % against 99.44 % at "
    "the paper's 99.73 %), and P_good, which integrates the fitted Gaussians, already uses "
    "the mean."
)
SUMMARY_ALTITUDES_M = (5000.0, 10000.0, 15000.0, 20000.0, 25000.0)


def compute_errors(db: TrajectoryDB):
    """e_east, e_north (day, predicted source, altitude) [m s-1], Eq. (1)."""
    pred = [db.index(s) for s in db.predicted]
    act = db.index(ACTUAL)
    return velocity_errors(
        db.lat_deg[:, pred],
        db.lon_deg[:, pred],
        db.lat_deg[:, act, None],
        db.lon_deg[:, act, None],
        db.t_h_s[:, pred],
    )


def _var(data, dims, units, long_name, **attrs):
    return xr.Variable(dims, data, attrs={"units": units, "long_name": long_name, **attrs})


def cross_validated_coverage(e_east, e_north, hist) -> list:
    """Out-of-sample coverage of the ellipses centred on the prediction and bias-corrected
    (:data:`pipeline.stats.error_stats.CENTRES`), k-fold over the history days ``hist``."""
    return [
        coverage_cross_validated(e_east[hist], e_north[hist], bias_corrected=b)
        for b in (False, True)
    ]


def errors_dataset(db: TrajectoryDB, e_east, e_north, hist) -> xr.Dataset:
    """The per-day errors of error_stats.nc (day, source, altitude), with ``is_history``."""
    dsa, ms = ("day", "source", "altitude"), "m s-1"
    data = {
        "e_east": _var(e_east, dsa, ms, "eastward velocity error, actual minus predicted (Eq. 1)"),
        "e_north": _var(
            e_north, dsa, ms, "northward velocity error, actual minus predicted (Eq. 1)"
        ),
    }
    coords = {
        "day": ("day", db.day, {"long_name": "launch time (UTC)"}),
        "source": (
            "source",
            np.array(db.predicted, dtype=object),
            {"long_name": "prediction source"},
        ),
        "altitude": (
            "altitude",
            db.altitude_m,
            {"units": "m", "standard_name": "altitude", "positive": "up"},
        ),
        "is_history": ("day", hist, {"long_name": "day used to fit the statistics"}),
    }
    return xr.Dataset(data, coords=coords)


def dataset_attrs(cfg, db: TrajectoryDB, hist, cv: list) -> dict:
    """The attributes of error_stats.nc: provenance and the ellipse centre in use, from the
    coverage ``cv`` of :func:`cross_validated_coverage`."""
    return product_attrs(
        cfg,
        title="Velocity-error statistics of balloon trajectory predictions"
        + synthetic_label(db.synthetic),
        history="balloon-pipeline fit-stats",
        source=f"{db.path.name}; Morani et al. (2009) Eqs. 1, 12",
        synthetic=int(db.synthetic),
        site=cfg.site.name,
        R_e_latitude="latitude of the predicted trajectory at each altitude",
        t_h="time at which the predicted trajectory reaches the altitude",
        history_days=int(hist.sum()),
        calibration=f"k-fold by {CALIBRATION_FOLDS} contiguous blocks of history days",
        normality_pvalues="lilliefors_p_* (Dallal-Wilkinson), anderson_p_* (D'Agostino-Stephens)",
        **centre_attrs(cfg, db, np.stack([c.fraction for c in cv]), cv[0].tested),
    )


def error_stats_dataset(cfg, db: TrajectoryDB, e_east, e_north, hist) -> xr.Dataset:
    """The error_stats.nc dataset: raw errors, fits on history days, tests, coverage."""
    fit_e, fit_n = fit_gaussian(e_east[hist]), fit_gaussian(e_north[hist])
    test_e = normality_tests(e_east[hist], fit=fit_e)
    test_n = normality_tests(e_north[hist], fit=fit_n)
    cv = cross_validated_coverage(e_east, e_north, hist)
    camp = np.isin(db.day, campaign_days(cfg)) & ~hist
    cov_camp = coverage_counts(
        e_east[camp], e_north[camp], fit_e, fit_n, bias_corrected=cfg.stats.centre == BIAS_CORRECTED
    )

    sa, sal = ("source", "altitude"), ("source", "altitude", "level")
    ms = "m s-1"
    data = {
        "mean_east": _var(fit_e.mean, sa, ms, "mean of e_east over history days"),
        "std_east": _var(
            fit_e.std, sa, ms, "standard deviation (ddof=1) of e_east over history days"
        ),
        "mean_north": _var(fit_n.mean, sa, ms, "mean of e_north over history days"),
        "std_north": _var(
            fit_n.std, sa, ms, "standard deviation (ddof=1) of e_north over history days"
        ),
        "n": _var(
            np.minimum(fit_e.n, fit_n.n).astype(np.int32),
            sa,
            "1",
            "number of history days with a finite velocity error",
        ),
    }
    for comp, t in (("east", test_e), ("north", test_n)):
        data[f"lilliefors_d_{comp}"] = _var(
            t.lilliefors_d, sa, "1", f"Lilliefors (KS, estimated mean/std) D of e_{comp}"
        )
        data[f"lilliefors_p_{comp}"] = _var(
            t.lilliefors_p,
            sa,
            "1",
            f"Lilliefors p-value of e_{comp} being Gaussian",
            comment="Dallal-Wilkinson (1986) approximation with Stephens' extension "
            "(as R nortest::lillie.test); NaN where n < 5",
        )
        data[f"anderson_a2_{comp}"] = _var(
            t.anderson_a2_star,
            sa,
            "1",
            f"Anderson-Darling modified statistic A* = A2 (1 + 0.75/n + 2.25/n2) of e_{comp}",
        )
        data[f"anderson_p_{comp}"] = _var(
            t.anderson_p,
            sa,
            "1",
            f"Anderson-Darling p-value of e_{comp} being Gaussian",
            comment="D'Agostino & Stephens (1986) Table 4.9, estimated mean and variance "
            "(as R nortest::ad.test); NaN where n < 8",
        )
    data["coverage"] = _var(
        np.stack([c.fraction for c in cv]),
        ("centre", *sal),
        "1",
        "out-of-sample fraction of actual positions inside the predicted ellipse",
        comment=f"k-fold over {CALIBRATION_FOLDS} contiguous blocks of history days: "
        "statistics fitted without the block tested",
    )
    data["coverage_n"] = _var(
        cv[0].tested.astype(np.int32), sa, "1", "history days tested for coverage"
    )
    data["coverage_campaign"] = _var(
        cov_camp.fraction,
        sal,
        "1",
        "fraction of actual positions on campaign days inside the ellipse fitted on history",
        comment=f"ellipse centre: {cfg.stats.centre} ([stats] centre)",
    )
    data["coverage_campaign_n"] = _var(
        cov_camp.tested.astype(np.int32), sa, "1", "campaign days tested for coverage"
    )
    coords = {
        "level": (
            "level",
            np.array(CALIBRATION_LEVELS),
            {"units": "1", "long_name": "nominal probability of the ellipse"},
        ),
        "k": (
            "level",
            k_for_level(np.array(CALIBRATION_LEVELS)),
            {"units": "1", "long_name": "ellipse semi-axes in std, k = sqrt(-2 ln(1 - p))"},
        ),
        "centre": (
            "centre",
            np.array(CENTRES, dtype=object),
            {"long_name": "ellipse centre: the prediction (paper) or prediction + mean error"},
        ),
    }
    return (
        errors_dataset(db, e_east, e_north, hist)
        .assign(data)
        .assign_coords(coords)
        .assign_attrs(dataset_attrs(cfg, db, hist, cv))
    )


def centre_attrs(cfg, db: TrajectoryDB, fraction, tested) -> dict:
    """The ellipse centre in use and why: the out-of-sample coverage error of both centres.

    fraction (centre, source, altitude, level) as ``coverage``; pooled over the forecast
    sources and [h1, h2] (:func:`pipeline.stats.calibration.coverage_error`).
    """
    t = cfg.target
    band = (db.altitude_m >= t.altitude_min_m) & (db.altitude_m <= t.altitude_max_m)
    fc = np.array([s.startswith("fc-") for s in db.predicted])
    err = coverage_error(fraction[:, fc], tested[fc], CALIBRATION_LEVELS, band)
    text = ", ".join(f"{c} {e:.2%}" for c, e in zip(CENTRES, err, strict=True))
    better = CENTRES[int(np.nanargmin(err))] if np.isfinite(err).any() else "undetermined"
    levels = ", ".join(f"{p:.2%}" for p in CALIBRATION_LEVELS)
    return {
        "centre": cfg.stats.centre,
        "centre_coverage_error_prediction": float(err[0]),
        "centre_coverage_error_bias_corrected": float(err[1]),
        "centre_reason": f"[stats] centre = {cfg.stats.centre} (P_good, f_opt, every ellipse, "
        f"coverage and verification). {CENTRE_DEFAULT_REASON} On these data, mean "
        f"|out-of-sample coverage - nominal| over {levels}, "
        f"forecast sources pooled over [h1, h2]: {text}; closer to nominal: {better}.",
    }


def summary_altitudes(altitude_m: np.ndarray) -> list[int]:
    """Indices of the grid altitudes nearest to 5, 10, ..., 25 km within the grid."""
    picks = [
        int(np.argmin(np.abs(altitude_m - a)))
        for a in SUMMARY_ALTITUDES_M
        if altitude_m[0] <= a <= altitude_m[-1]
    ]
    return sorted(set(picks)) or [altitude_m.size - 1]


def summary_text(cfg, ds: xr.Dataset) -> str:
    """Fig. 2 data (std per lead at a few altitudes) and the coverage of the ellipses."""
    alt = ds["altitude"].values
    cols = summary_altitudes(alt)
    lines = [
        f"fit-stats: {cfg.site.name}, {ds.attrs['history_days']} history days"
        + synthetic_label(bool(ds.attrs["synthetic"])),
        "std_east / std_north of the velocity errors [m/s] (paper Fig. 2)",
        f"{'source':<10}" + "".join(f"{alt[i] / 1000:>14.1f} km" for i in cols),
    ]
    for j, s in enumerate(ds["source"].values):
        cells = "".join(
            f"{ds['std_east'].values[j, i]:>9.2f} /{ds['std_north'].values[j, i]:>6.2f}"
            for i in cols
        )
        lines.append(f"{s:<10}{cells}")
    band = (alt >= cfg.target.altitude_min_m) & (alt <= cfg.target.altitude_max_m)
    if not band.any():
        band = np.ones_like(alt, dtype=bool)
    lv = list(ds["level"].values)
    i_paper = lv.index(PAPER_LEVEL)
    lines.append("")
    lines.append(
        f"ellipse coverage, pooled over {alt[band][0]:.0f}-{alt[band][-1]:.0f} m "
        f"({ds.attrs['calibration']}; nominal {', '.join(f'{p:.2%}' for p in lv)});"
    )
    lines.append(
        f"bias-corr and campaign at {PAPER_LEVEL:.2%} (campaign: the configured centre); "
        "n = (day, altitude) pairs tested"
    )
    lines.append(
        f"{'source':<10}"
        + "".join(f"{f'cv {p:.2%}':>12}" for p in lv)
        + f"{'cv bias-corr':>14}{'campaign':>10}{'n cv':>7}{'n camp':>7}"
    )

    def pooled(frac, n):
        hits = np.nansum(frac[band] * n[band][:, None], axis=0)
        tot = n[band].sum()
        return hits / tot if tot else np.full(frac.shape[-1], np.nan), int(tot)

    for j, s in enumerate(ds["source"].values):
        cv, n_cv = pooled(ds["coverage"].values[0, j], ds["coverage_n"].values[j])
        bc, _ = pooled(ds["coverage"].values[1, j], ds["coverage_n"].values[j])
        cp, n_cp = pooled(ds["coverage_campaign"].values[j], ds["coverage_campaign_n"].values[j])
        lines.append(
            f"{s:<10}"
            + "".join(f"{v:>12.2%}" for v in cv)
            + f"{bc[i_paper]:>14.2%}{cp[i_paper]:>10.2%}{n_cv:>7d}{n_cp:>7d}"
        )
    a = ds.attrs
    lines.append(
        f"ellipse centre: {a['centre']} (campaign column; mean |coverage - nominal| of the "
        f"forecasts in [h1, h2]: prediction {a['centre_coverage_error_prediction']:.2%}, "
        f"bias_corrected {a['centre_coverage_error_bias_corrected']:.2%})"
    )
    return "\n".join(lines)


def statistics_of(cfg, db: TrajectoryDB, e_east, e_north, hist, sel) -> xr.Dataset:
    """The statistics of error_stats.nc (without its per-day errors) fitted on the launches
    ``sel`` (D,) bool of ``db`` and their errors ``e_east``, ``e_north`` (D, S, A) [m s-1]."""
    sub = dataclasses.replace(
        db,
        day=db.day[sel],
        lat_deg=db.lat_deg[sel],
        lon_deg=db.lon_deg[sel],
        t_h_s=db.t_h_s[sel],
    )
    return error_stats_dataset(cfg, sub, e_east[sel], e_north[sel], hist[sel]).drop_dims("day")


def per_hour_dataset(cfg, db: TrajectoryDB, e_east, e_north, hist) -> xr.Dataset:
    """error_stats.nc of a launch window: the per-day errors of every launch, and every
    statistic fitted per launch hour on that hour's history days (dim launch_hour_utc); the
    attributes (centre) from all hours pooled."""
    hour = launch_hour(db.day)
    per_hour = []
    for h in cfg.schedule.window_hours:
        sel = hour == h
        if not (hist & sel).any():
            raise DataError(f"{db.path}: day: no history days at launch hour {h:02d} UTC")
        per_hour.append(statistics_of(cfg, db, e_east, e_north, hist, sel))
    hourly = xr.concat(per_hour, dim="launch_hour_utc", data_vars="all", coords="minimal")
    hourly = hourly.assign_coords(
        launch_hour_utc=("launch_hour_utc", np.array(cfg.schedule.window_hours), {"units": "h"})
    )
    pooled = dataset_attrs(cfg, db, hist, cross_validated_coverage(e_east, e_north, hist))
    return xr.merge([errors_dataset(db, e_east, e_north, hist), hourly]).assign_attrs(pooled)


def run(cfg, rep, **options) -> list[Path]:
    """Fit the velocity-error statistics; write OUT/error_stats.nc and update the manifest."""
    t0 = time.monotonic()
    db = open_trajectories(cfg)
    hist = history_mask(cfg, db)
    e_east, e_north = compute_errors(db)
    if cfg.schedule.windowed:
        ds = per_hour_dataset(cfg, db, e_east, e_north, hist)
    else:
        ds = error_stats_dataset(cfg, db, e_east, e_north, hist)
    out = write_netcdf_atomic(ds, cfg.out_dir / ERROR_STATS_NAME)
    rep.wrote(out)
    update_manifest(
        cfg,
        "fit-stats",
        timing_s=time.monotonic() - t0,
        inputs=describe_inputs([db.path]),
        skipped=skipped_days(cfg, db),
        extra={"history_days": int(hist.sum()), "synthetic": db.synthetic},
    )
    if cfg.schedule.windowed:
        for h in ds["launch_hour_utc"].values:
            rep.result(
                f"launch hour {int(h):02d} UTC\n" + summary_text(cfg, ds.sel(launch_hour_utc=h))
            )
    else:
        rep.result(summary_text(cfg, ds))
    return [out]
