"""`make bench`: the build-db kernel on the default world against a per-trajectory scipy loop.

Baseline (what a user would write, DESIGN 9): for each trajectory, RegularGridInterpolator
over (time, mean level height, lat, lon) for u and v, and scipy solve_ivp (RK45, rtol 1e-6)
of (lat, lon, z) with dz/dt from the same ascent profile; timed on a few trajectories and
extrapolated per trajectory. Measured in the same run as the kernel.

Peak memory: `balloon-pipeline build-db` in its own process (its ru_maxrss), on the default
world and on a world whose history is twice as long (the same config with history_start
moved back by the history's length in years, written once under data/bench-double-history);
the peak must stay under 1 GB and grow by less than 20 %.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import RegularGridInterpolator

from benchmarks.common import replace_keys, timed_stage
from pipeline.atmosphere.standard import geometric_altitude_m
from pipeline.atmosphere.wind_field import AnalysisField, ForecastField, to_seconds
from pipeline.balloon.ascent import reference_profile
from pipeline.config import load_config
from pipeline.constants import R_EARTH_M
from pipeline.coverage import data_availability
from pipeline.days import all_days, altitude_grid, history_days, source_names
from pipeline.io.inputs import input_paths
from pipeline.io.readers import open_cached
from pipeline.report import Reporter
from pipeline.stages import build_db
from pipeline.trajectory import integrate_ascents

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "default.toml"
BASELINE_SAMPLE = 6
"""Trajectories the scipy baseline is timed on."""
DOUBLE_DIR = ROOT / "data" / "bench-double-history"
MAX_PEAK_MB = 1024.0
MAX_GROWTH = 1.2
"""Largest allowed ratio of the peak memory on the doubled history to the default one."""
MEMORY_REPEATS = 2


def _double_history_config(cfg) -> Path:
    """The default config with a history twice as long and its own synthetic world."""
    sc = cfg.schedule
    years = sc.history_end.year - sc.history_start.year
    start = sc.history_start.replace(year=sc.history_start.year - years)
    text = replace_keys(
        CONFIG.read_text(),
        {
            "history_start": start.isoformat(),
            "analysis": '"analysis_*.nc"',
            "forecast": '"forecast_*.nc"',
        },
    )
    DOUBLE_DIR.mkdir(parents=True, exist_ok=True)
    path = DOUBLE_DIR / "config.toml"
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
    return path


def _peak_memory_mb(config: Path) -> float:
    """ru_maxrss [MB] of `balloon-pipeline build-db` on ``config`` in a fresh process, the
    largest of MEMORY_REPEATS runs (the peak depends on how the two worker threads' blocks
    overlap: about +-10 % from run to run)."""
    peaks = []
    for _ in range(MEMORY_REPEATS):
        with tempfile.TemporaryDirectory() as tmp:
            peaks.append(timed_stage("build-db", config, Path(tmp))[2])
    return max(peaks)


def _fields(cfg, days, profile):
    """Sounding, actual and forecast fields of ``days`` (as build-db makes them)."""
    a_paths, f_paths = input_paths(cfg)
    ana, fc = open_cached("analysis", a_paths), open_cached("forecast", f_paths)
    launch = to_seconds(days)
    top = float(np.nanmax(profile.t_h_s))
    leads = [int(s[3:]) for s in source_names(cfg.schedule) if s.startswith("fc-")]
    reason, inits = data_availability(
        launch, top, ana, fc, leads, sounding_lead_h=cfg.schedule.sounding_lead_h
    )
    ok = reason == ""
    launch = launch[ok]
    t1 = launch + top
    sounding = AnalysisField.from_dataset(
        ana, launch, t1, frozen_at=launch - cfg.schedule.sounding_lead_h * 3600.0
    )
    actual = AnalysisField.from_dataset(ana, launch, t1)
    fc_inits = np.concatenate([inits[lead][ok] for lead in leads])
    forecast = ForecastField.from_dataset(
        fc, fc_inits, np.tile(launch, len(leads)), np.tile(t1, len(leads))
    )
    return (
        ana,
        launch,
        [(sounding, launch), (actual, launch), (forecast, np.tile(launch, len(leads)))],
    )


def _kernel(cfg, fields, profile, substeps=1):
    """Integrate every trajectory of ``fields``; (seconds, number, list of Trajectories)."""
    t0 = time.perf_counter()
    out = []
    for field, launch in fields:
        n = launch.size
        out.append(
            integrate_ascents(
                field,
                launch,
                np.full(n, cfg.site.lat),
                np.full(n, cfg.site.lon),
                profile.altitude_m,
                profile.t_h_s,
                run=np.arange(n),
                substeps=substeps,
            )
        )
    return time.perf_counter() - t0, sum(f[1].size for f in fields), out


def _baseline_one(ana, launch_s, cfg, profile):
    """One trajectory the user's way; returns (lat, lon) at the profile's altitudes."""
    top = float(np.nanmax(profile.t_h_s))
    t = to_seconds(ana["time"].values)
    sel = (t >= launch_s - 3600) & (t <= launch_s + top + 3600)
    sub = ana.isel(time=np.flatnonzero(sel)).load()
    z_lev = geometric_altitude_m(sub["zg"].values).mean(axis=(0, 2, 3))
    axes = (t[sel], z_lev, sub["lat"].values, sub["lon"].values)
    opts = {"bounds_error": False, "fill_value": None}
    u_i = RegularGridInterpolator(axes, sub["u"].values.astype(np.float64), **opts)
    v_i = RegularGridInterpolator(axes, sub["v"].values.astype(np.float64), **opts)
    alt, rate = profile.altitude_m, profile.rate_of_climb_m_s

    def rhs(ts, y):
        lat, lon, z = y
        p = np.array([[launch_s + ts, z, lat, lon]])
        u, v = u_i(p)[0], v_i(p)[0]
        return [
            np.degrees(v / R_EARTH_M),
            np.degrees(u / (R_EARTH_M * np.cos(np.radians(lat)))),
            float(np.interp(z, alt, rate)),
        ]

    sol = solve_ivp(
        rhs,
        (0.0, top),
        [cfg.site.lat, cfg.site.lon, cfg.site.altitude_m],
        method="RK45",
        rtol=1e-6,
        t_eval=profile.t_h_s[np.isfinite(profile.t_h_s)],
    )
    return sol.y[0], sol.y[1]


def _line(name: str, value: str, ratio: float | None = None, baseline: str = "") -> None:
    tail = f" (x{ratio:.0f} vs {baseline})" if ratio is not None else ""
    print(f"bench {name}: {value}{tail}", flush=True)


def main() -> None:
    cfg = load_config(CONFIG)
    from pipeline.stages.synth import ensure_world

    ensure_world(cfg, Reporter(-1))
    profile = reference_profile(
        cfg.balloon, altitude_grid(cfg.stats, cfg.site.altitude_m), cfg.site.altitude_m
    )
    n_history = history_days(cfg).size
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        build_db.run(cfg.with_out(tmp), Reporter(-1))
        wall_s = time.perf_counter() - t0
    days = all_days(cfg)
    ana, launch, fields = _fields(cfg, days, profile)
    kernel_s, n_traj, trajectories = _kernel(cfg, fields, profile)
    _s16, _n, fine = _kernel(cfg, fields, profile, substeps=16)
    err_m = max(
        float(
            np.nanmax(
                R_EARTH_M
                * np.hypot(
                    np.radians(a.lat - b.lat), np.radians(a.lon - b.lon) * np.cos(np.radians(a.lat))
                )
            )
        )
        for a, b in zip(trajectories, fine, strict=True)
    )
    sample = launch[:: max(1, launch.size // BASELINE_SAMPLE)][:BASELINE_SAMPLE]
    t0 = time.perf_counter()
    base = [_baseline_one(ana, s, cfg, profile) for s in sample]
    base_per_traj_s = (time.perf_counter() - t0) / sample.size
    actual = trajectories[1]
    idx = np.searchsorted(launch, sample)
    n_ok = len(base[0][0])
    diff_m = max(
        float(
            R_EARTH_M
            * np.hypot(
                np.radians(b[0][-1] - actual.lat[i, n_ok - 1]),
                np.radians(b[1][-1] - actual.lon[i, n_ok - 1]) * np.cos(np.radians(b[0][-1])),
            )
        )
        for b, i in zip(base, idx, strict=True)
    )
    rate = n_traj / kernel_s
    base_rate = 1.0 / base_per_traj_s
    baseline = f"solve_ivp RK45 + RegularGridInterpolator, {base_rate:.1f} traj/s"
    _line("build_db_kernel", f"{rate:.0f} trajectories/s", rate / base_rate, baseline)
    n_all = days.size * len(source_names(cfg.schedule))
    _line(
        "build_db_default_history",
        f"{wall_s:.1f} s wall for {days.size} days "
        f"({n_history} history + campaign) x {len(source_names(cfg.schedule))} sources, "
        f"I/O included",
        n_all * base_per_traj_s / wall_s,
        f"baseline extrapolated {n_all * base_per_traj_s:.0f} s",
    )
    _line(
        "build_db_scheme_error",
        f"{err_m:.2f} m max vs 16 substeps ({n_traj} trajectories, 250 m altitude steps)",
    )
    _line(
        "build_db_baseline_difference",
        f"{diff_m:.0f} m at the top between the baseline and the kernel (actual source)",
    )
    double = load_config(_double_history_config(cfg))
    ensure_world(double, Reporter(-1))
    peak_mb = _peak_memory_mb(CONFIG)
    double_mb = _peak_memory_mb(double.path)
    _line(
        "build_db_peak_memory",
        f"{peak_mb:.0f} MB ru_maxrss of build-db (most of {MEMORY_REPEATS} runs), {days.size} days "
        f"(x{MAX_PEAK_MB / peak_mb:.1f} under the {MAX_PEAK_MB:.0f} MB target)",
    )
    n_double = history_days(double).size
    _line(
        "build_db_peak_memory_double_history",
        f"{double_mb:.0f} MB for {n_double} history days instead of {n_history} "
        f"(x{double_mb / peak_mb:.2f} vs the default history's {peak_mb:.0f} MB; "
        f"must stay under x{MAX_GROWTH:.1f})",
    )


if __name__ == "__main__":
    main()
