"""Free-lift optimisation (Eqs. 11, 14-24) on a constructed world with a known optimum."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from pipeline.atmosphere.wind_field import to_seconds
from pipeline.constants import R_EARTH_M
from pipeline.io.writers import write_era5_analysis, write_forecast
from pipeline.optimization.blocks import BlockJob, optimize_block
from pipeline.optimization.flights import DayPlan, flown_free_lifts, fly, fly_grid, optimize_days
from pipeline.stats.error_stats import VelocityErrorStats
from pipeline.stats.probability import free_lift_grid, optimize_free_lift
from pipeline.trajectory import integrate_ascents
from tests.conftest import analysis_world, perfect_forecast

# the module's fixtures build one world: its tests stay on one xdist worker (make test)
pytestmark = pytest.mark.xdist_group("optimize")

SITE_LAT, SITE_LON = 40.0, 10.0
V_HAT_M_S = 5.0  # reference rate of climb at F_L = 0.12, constant with altitude
F_REF = 0.12
U0_M_S, Z_CALM_M = 60.0, 19_000.0  # eastward wind u0 z / 19 km below 19 km, calm above
F_TARGET = 0.15


def scale(f):
    """k of Eq. 11 for the steady model with tau = 1: L = F_L, so k = sqrt(F_L / F_ref)."""
    return np.sqrt(np.asarray(f, dtype=float) / F_REF)


def east_drift_m(free_lift) -> float:
    """Drift above 19 km: integral of u / (k V_hat) dz = u0 Z / (2 k V_hat)."""
    return U0_M_S * Z_CALM_M / (2.0 * scale(free_lift) * V_HAT_M_S)


class LinearWind:
    """A stand-in field: u linear in altitude up to 19 km, zero above; v = 0; everywhere."""

    def sample(self, t_s, alt_m, lat_deg, lon_deg, run=None):
        z = np.asarray(alt_m, dtype=float)
        u = np.where(z < Z_CALM_M, U0_M_S * z / Z_CALM_M, 0.0)
        zero = np.zeros_like(u)
        return SimpleNamespace(
            u=u,
            v=zero,
            temperature_k=zero + 220.0,
            pressure_pa=zero + 5e3,
            density_kg_m3=zero + 0.08,
            inside=np.ones(u.shape, bool),
        )


class EdgeWind(LinearWind):
    """LinearWind whose data end ``edge_km`` east of the site: slow ascents drift out."""

    def __init__(self, edge_km: float):
        self.edge_lon = SITE_LON + np.degrees(edge_km * 1e3 / (R_EARTH_M * np.cos(np.radians(40))))

    def sample(self, t_s, alt_m, lat_deg, lon_deg, run=None):
        shape = np.broadcast(alt_m, lon_deg).shape
        s = super().sample(t_s, np.broadcast_to(alt_m, shape), lat_deg, lon_deg, run)
        s.inside = np.broadcast_to(np.asarray(lon_deg) < self.edge_lon, shape)
        return s


def midpoint_ascents(
    field, launch_s, lat0, lon0, altitude_m, t_h_s, run=None, launch_altitude_m=0.0
):
    """Stand-in of integrate_ascents: midpoint steps in altitude from the ground (z = 0)."""
    n, m = np.broadcast_to(t_h_s, (len(lat0), len(altitude_m))).shape
    t_h = np.broadcast_to(t_h_s, (n, m))
    lat, lon = np.empty((n, m)), np.empty((n, m))
    la, lo, z0, t0 = np.array(lat0, float), np.array(lon0, float), 0.0, np.zeros(n)
    for j in range(m):
        zm, dt = 0.5 * (z0 + altitude_m[j]), t_h[:, j] - t0
        w = field.sample(launch_s + t0 + dt / 2, np.full(n, zm), la, lo, run=run)
        la = la + np.degrees(w.v * dt / R_EARTH_M)
        lo = lo + np.degrees(w.u * dt / (R_EARTH_M * np.cos(np.radians(la))))
        lat[:, j], lon[:, j] = la, lo
        z0, t0 = altitude_m[j], t_h[:, j]
    return SimpleNamespace(lat=lat, lon=lon)


def world_plan(p0=0.3, steps=201, std_m_s=0.45, half_km=2.0):
    alt = np.arange(250.0, 25_000.0 + 1, 250.0)
    lon_c = SITE_LON + np.degrees(east_drift_m(F_TARGET) / (R_EARTH_M * np.cos(np.radians(40))))
    dlon = np.degrees(half_km * 1e3 / (R_EARTH_M * np.cos(np.radians(40.0))))
    dlat = np.degrees(half_km * 1e3 / R_EARTH_M)
    leads = np.array([30, 6])
    zeros, std = np.zeros((2, alt.size)), np.full((2, alt.size), std_m_s)
    std[0] *= 1.5  # the longer lead is less certain
    return DayPlan(
        altitude_m=alt,
        t_h_hat_s=alt / V_HAT_M_S,
        free_lift=free_lift_grid(0.06, 0.25, steps, F_REF),
        scale=scale,
        leads_h=leads,
        stats=VelocityErrorStats(("fc-30", "fc-06"), alt, zeros, std, zeros, std),
        zones=np.array([[SITE_LAT - dlat, SITE_LAT + dlat, lon_c - dlon, lon_c + dlon]]),
        h1_m=19_000.0,
        h2_m=21_000.0,
        site_lat_deg=SITE_LAT,
        site_lon_deg=SITE_LON,
        p0=p0,
        reference_free_lift=F_REF,
    )


def one_day(plan, integrate):
    """optimize_days on one launch of the constructed world; arrays per lead."""
    res = optimize_days(plan, LinearWind(), LinearWind(), [1.17e9], integrate=integrate)
    return {k: a[0] for k, a in res.items()}


def integrators():
    out = [pytest.param(midpoint_ascents, id="midpoint-stand-in")]
    try:
        from pipeline.trajectory import integrate_ascents
    except ImportError:
        return out
    return [*out, pytest.param(integrate_ascents, id="integrate_ascents")]


@pytest.mark.parametrize("integrate", integrators())
def test_constructed_world_optimum(integrate):
    plan = world_plan()
    res = one_day(plan, integrate)
    f = plan.free_lift
    spacing = np.diff(f).max()
    np.testing.assert_allclose(res["f_opt"], F_TARGET, atol=spacing)
    # P_hat falls on both sides of the optimum, for both leads
    for i in range(2):
        p = res["p_hat"][i]
        j = int(np.argmax(p))
        assert np.all(np.diff(p[: j + 1]) >= -1e-12) and np.all(np.diff(p[j:]) <= 1e-12)
        assert p[np.searchsorted(f, 0.13)] < 0.05 and p[np.searchsorted(f, 0.17)] < 0.05
        assert res["p_opt"][i] >= p.max() - 1e-9
    # the 6 h lead has the smaller errors, hence the higher probability and wider interval
    assert res["p_opt"][1] > res["p_opt"][0] > 0.3
    lo, hi = res["f_bar_min"], res["f_bar_max"]
    assert np.all(lo < F_TARGET) and np.all(F_TARGET < hi)
    assert hi[1] - lo[1] > hi[0] - lo[0]
    # the perfect forecast: the actual trajectory (same field) at f_opt reaches the zone
    np.testing.assert_array_equal(res["actual_success"], [1.0, 1.0])
    # the drift of the trajectory at f_opt above 19 km is the analytic one
    x_m = np.radians(res["lon_pred"][1, -1] - SITE_LON) * R_EARTH_M * np.cos(np.radians(40))
    assert x_m == pytest.approx(east_drift_m(res["f_opt"][1]), rel=2e-3)


def test_p0_crossings_are_roots():
    plan = world_plan(p0=0.3)
    res = one_day(plan, midpoint_ascents)
    f = plan.free_lift
    for i in range(2):  # P_hat interpolated on the grid equals p0 at f_bar_min and f_bar_max
        for x in (res["f_bar_min"][i], res["f_bar_max"][i]):
            assert np.interp(x, f, res["p_hat"][i]) == pytest.approx(0.3, abs=0.02)


def test_bounds_at_the_structural_limit_are_flagged():
    """Issue 14 item 3: where P_hat is still >= p0 at free_lift_min / free_lift_max the
    reported f_bar is that limit and flagged (the true bound lies beyond it)."""
    f = world_plan().free_lift
    wide = one_day(world_plan(p0=0.3, half_km=100.0), midpoint_ascents)
    np.testing.assert_array_equal(wide["f_bar_min"], [f[0], f[0]])
    np.testing.assert_array_equal(wide["f_bar_max"], [f[-1], f[-1]])
    assert wide["f_bar_min_at_limit"].all() and wide["f_bar_max_at_limit"].all()
    narrow = one_day(world_plan(p0=0.3), midpoint_ascents)
    assert not narrow["f_bar_min_at_limit"].any() and not narrow["f_bar_max_at_limit"].any()
    assert np.isfinite(narrow["f_bar_min"]).all()


def test_no_p0_interval_when_p_opt_below_p0():
    plan = world_plan(p0=0.99)
    res = one_day(plan, midpoint_ascents)
    assert np.all(res["p_opt"] < 0.99)
    assert np.all(np.isnan(res["f_bar_min"])) and np.all(np.isnan(res["f_bar_max"]))


def test_optimize_free_lift_on_a_known_curve():
    f = np.linspace(0.0, 1.0, 11)

    def curve(x, problems=None):  # peak 0.8 at 0.43; equals 0.4 at 0.43 -+ 0.2
        return 0.8 * np.exp(-0.5 * ((x - 0.43) / 0.2) ** 2 * 2 * np.log(2))

    grid = curve(f)[None, :]
    f_opt, p_opt, lo, hi = optimize_free_lift(f, grid, curve, 0.4, 0.5)
    assert f_opt[0] == pytest.approx(0.43, abs=1e-5)
    assert p_opt[0] == pytest.approx(0.8, abs=1e-9)
    assert lo[0] == pytest.approx(0.23, abs=1e-6) and hi[0] == pytest.approx(0.63, abs=1e-6)
    # P_hat >= p0 up to the grid's end: the structural bound; all-zero: the fallback
    _, _, lo2, hi2 = optimize_free_lift(f, grid, curve, 0.002, 0.5)
    assert hi2[0] == 1.0 and lo2[0] == 0.0
    f3, p3, lo3, _ = optimize_free_lift(
        f, np.zeros((1, 11)), lambda x, k: np.zeros_like(x), 0.4, 0.5
    )
    assert f3[0] == 0.5 and p3[0] == 0.0 and np.isnan(lo3[0])


# ----------------------------------------------------------------------------- blocks of days

DAY0 = np.datetime64("2005-01-10T06", "ns")
HOUR = np.timedelta64(1, "h")


def _world_u(t_s, z, la, lo):
    """The LinearWind profile, 5 % stronger each day and varying across the region."""
    day = (t_s - to_seconds(DAY0)) / 86_400.0
    shape = np.where(z < Z_CALM_M, U0_M_S * z / Z_CALM_M, 0.0)
    return shape * (1.0 + 0.05 * np.floor(day + 0.5)) + 0.3 * (la - SITE_LAT)


def _world_v(t_s, z, la, lo):
    return 1e-4 * z * np.sin((t_s - to_seconds(DAY0)) / 20_000.0) + 0.2 * (lo - SITE_LON)


LEADS_H = np.array([18, 6])  # runs of 12 and 00 UTC: no run serves two (day, lead) pairs


def _world_height(t_s, la, lo, z):
    """Level heights +-4 % across the region: columns disagree on the layer holding z."""
    return 0.04 * z * np.sin(0.9 * (la - SITE_LAT) + 0.6 * (lo - SITE_LON))


@pytest.fixture(scope="module")
def world_files(tmp_path_factory):
    """Analyses of 5 launch days (06-10 UTC; the last day's end at 07 UTC, before its slowest
    flight ends) and forecasts of leads 18 and 6 h with an error that depends on the run; the
    18 h run of day 3 has NaN winds and the 6 h run of day 4 is absent."""
    d = tmp_path_factory.mktemp("world")
    days = DAY0 + np.arange(5) * 24 * HOUR
    times = (days[:, None] + np.arange(5)[None, :] * HOUR).ravel()[:-3]
    lat, lon = np.arange(38.0, 42.01, 0.5), np.arange(8.0, 14.01, 0.5)
    world = {"lat": lat, "lon": lon, "height_fn": _world_height}
    ana = analysis_world(_world_u, _world_v, times=times, **world)
    inits = np.concatenate([days - 18 * HOUR, days[[0, 1, 2, 4]] - 6 * HOUR])
    inits.sort()
    valid = np.unique(inits[:, None] + HOUR * np.arange(6, 25))
    full = analysis_world(_world_u, _world_v, times=valid, **world)
    fc = perfect_forecast(full, inits, [6, 9, 12, 18, 21, 24])
    error = 0.7 * np.arange(inits.size, dtype=np.float32)
    fc["u"] = fc["u"] + error[:, None, None, None, None]
    fc["u"][np.flatnonzero(inits == days[2] - 18 * HOUR)[0], 3, 5] = np.nan
    a_path, f_path = d / "analysis.nc", d / "forecast.nc"
    write_era5_analysis(ana, a_path, pack=False)
    write_forecast(fc, f_path, pack=False)
    return days, (a_path,), (f_path,)


def _block(days, files, plan):
    (result,) = optimize_block(
        [BlockJob(days, plan)], analysis_paths=files[1], forecast_paths=files[2]
    )
    return result


TEXT = ("reason", "outcome", "outcome_reason")


def test_a_block_of_days_equals_the_days_one_by_one(world_files):
    """Missing data make no-data rows and unknown/pending outcomes, never a skipped day or a
    stop; each day's numbers do not depend on the block it is computed in."""
    days = world_files[0]
    plan = dataclasses.replace(world_plan(steps=61), leads_h=LEADS_H)
    block = _block(days, world_files, plan)
    np.testing.assert_array_equal(block.days, days)
    assert block.skipped == {}
    reason, p_opt = block.arrays["reason"], block.arrays["p_opt"]
    assert reason[2, 0].startswith("NaN in forecast 2005-01-11T12:00") and np.isnan(p_opt[2, 0])
    assert reason[3, 1] == "forecast init 2005-01-13T00:00:00 (fc-06) missing"
    assert np.isnan(p_opt[3, 1]) and np.isnan(block.arrays["lon_pred"][3, 1]).all()
    no_data = np.zeros(p_opt.shape, bool)
    no_data[2, 0] = no_data[3, 1] = True
    assert np.isfinite(p_opt[~no_data]).all() and (reason[~no_data] == "").all()
    # the last day's analyses end at 07 UTC, before its flight: pending, not a failure
    assert list(block.arrays["outcome"][4]) == ["pending", "pending"]
    assert "after the last analysis" in block.arrays["outcome_reason"][4, 0]
    assert set(block.arrays["outcome"][:4].ravel()) <= {"success", "failure"}
    for i in range(5):
        one = _block(days[i : i + 1], world_files, plan)
        for k, a in one.arrays.items():
            if k in TEXT:
                assert list(block.arrays[k][i]) == list(a[0]), k
            else:
                np.testing.assert_allclose(block.arrays[k][i], a[0], rtol=0, atol=1e-12, err_msg=k)
    # days and leads really differ (a mix-up of runs would show) and every trajectory flew
    f_opt = block.arrays["f_opt"]
    assert np.ptp(f_opt[:2, 0]) > 1e-3 and np.ptp(f_opt[0]) > 1e-3
    assert np.all(np.isfinite(block.arrays["lon_pred"][~no_data]))
    assert np.all(np.isfinite(block.arrays["lon_actual"][:4]))
    assert np.isnan(block.arrays["lon_actual"][4]).all()


class _WindOnly:
    """A field seen through ``wind`` alone: integrate_ascents steps it with its generic
    (numpy) loop instead of the field's compiled ``ascents``."""

    def __init__(self, field):
        self.wind = field.wind


def test_compiled_ascents_equal_the_generic_scheme(world_files):
    """The compiled midpoint ascents through a forecast field of several runs equal the
    generic loop stepping the same field's ``wind``: positions to 1e-12 deg, the same
    altitudes reached and the same left-data flags, for ascents that leave the region or
    the run's span, rise to the top and stop at a ceiling."""
    from pipeline.atmosphere.wind_field import ForecastField
    from pipeline.io.readers import open_forecast

    days, _, f_paths = world_files
    ds = open_forecast([str(p) for p in f_paths], check=False)
    field = ForecastField.from_dataset(ds, days[:2] - 6 * HOUR)
    rng = np.random.default_rng(3)
    n = 400
    run = rng.integers(0, field.n_runs, n)
    launch = to_seconds(days[:2])[run] + rng.uniform(-1800, 5 * 3600, n)
    lat, lon = rng.uniform(38.5, 41.5, n), rng.uniform(8.5, 13.5, n)
    grid = np.arange(250.0, 30_001.0, 250.0)
    t_h = grid / rng.uniform(2.0, 9.0, n)[:, None]  # 2-9 m/s: some runs end mid-ascent
    t_h[:50, 60:] = np.nan  # a ceiling at 15 km
    for substeps in (1, 3):
        fast = integrate_ascents(field, launch, lat, lon, grid, t_h, run, substeps=substeps)
        slow = integrate_ascents(_WindOnly(field), launch, lat, lon, grid, t_h, run,
                                 substeps=substeps)  # fmt: skip
        np.testing.assert_array_equal(fast.left_data, slow.left_data)
        np.testing.assert_array_equal(np.isnan(fast.lat), np.isnan(slow.lat))
        np.testing.assert_allclose(fast.lat, slow.lat, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast.lon, slow.lon, rtol=0, atol=1e-12)
        reached = np.isfinite(fast.lat).sum(axis=1)
        # some leave the data (region, top or span), some rise above 25 km, some stop at 15 km
        assert 0 < fast.left_data.sum() < n and reached.max() > 100
        assert (reached[:50] <= 60).all() and (reached[:50] == 60).any()


def test_decision_rows_say_why_when_and_whether_usable(world_files, tmp_path):
    """decisions.csv: the DESIGN 4.4 columns, then reason, usable, run_init, issued_at ...;
    with dissemination 6 h and the decision due 3 h before a 06 UTC launch, the -18 h run
    (12 UTC, issued 18 UTC the day before) is usable and the -6 h run (00 UTC, issued
    06 UTC) is not; missing data give "no-data" with the reason, not "stop"."""
    from pipeline.config import load_config
    from pipeline.optimization.tables import decision_rows
    from pipeline.outputs import DECISION_COLUMNS, DECISION_EXTRA_COLUMNS
    from tests.conftest import write_config

    days = world_files[0]
    plan = dataclasses.replace(world_plan(steps=61), leads_h=LEADS_H)
    block = _block(days, world_files, plan)
    cfg = load_config(write_config(tmp_path / "c.toml", schedule={"forecast_leads_h": [18, 6]}))
    rows = decision_rows(cfg, block, np.array([0.9, 0.95]), LEADS_H)
    assert tuple(rows.columns) == DECISION_COLUMNS + DECISION_EXTRA_COLUMNS
    assert rows["usable"].tolist() == [True, False] * 5
    assert rows["run_init"].iloc[:2].tolist() == ["2005-01-09T12:00:00Z", "2005-01-10T00:00:00Z"]
    assert rows["issued_at"].iloc[:2].tolist() == ["2005-01-09T18:00:00Z", "2005-01-10T06:00:00Z"]
    no_data = rows["decision"] == "no-data"
    assert no_data.tolist() == [False] * 4 + [True] + [False] * 2 + [True] + [False] * 2
    assert rows.loc[no_data, "p_opt"].isna().all() and rows.loc[no_data, "reason"].str.len().all()
    assert rows.loc[~no_data, "decision"].isin(["confirm", "board", "stop"]).all()
    assert rows["actual_success"].tolist()[-2:] == ["pending", "pending"]


def test_decision_margins_are_those_of_the_p_hat_balloon(world_files, tmp_path):
    """Issue 14 item 3 in decisions.csv: M_gas_opt + dm_lower_kg is the gas of f_bar_min for
    the M_gr + M_bal balloon, and dm_lower_eq24_kg (M_gr alone) is the more generous one."""
    from pipeline.balloon.gas import free_lift_from_gas_mass
    from pipeline.config import load_config
    from pipeline.optimization.tables import decision_rows
    from tests.conftest import write_config

    days = world_files[0]
    plan = dataclasses.replace(world_plan(steps=61, p0=0.05), leads_h=LEADS_H)
    block = _block(days, world_files, plan)
    cfg = load_config(write_config(tmp_path / "c.toml", schedule={"forecast_leads_h": [18, 6]}))
    rows = decision_rows(cfg, block, np.array([0.9, 0.95]), LEADS_H)
    ok = rows["f_bar_min"].notna()
    assert ok.sum() >= 4
    r = rows[ok]
    low = free_lift_from_gas_mass(r["m_gas_opt_kg"] + r["dm_lower_kg"], cfg.balloon)
    up = free_lift_from_gas_mass(r["m_gas_opt_kg"] + r["dm_upper_kg"], cfg.balloon)
    np.testing.assert_allclose(low, r["f_bar_min"], atol=1e-12)
    np.testing.assert_allclose(up, r["f_bar_max"], atol=1e-12)
    assert (r["dm_lower_eq24_kg"] < r["dm_lower_kg"]).all() and (r["dm_lower_kg"] <= 0).all()


def every_free_lift_flown(plan, field, launch_s, forecast_run):
    """The grid's trajectories (D, L, F, b) at the band's altitudes, each free lift flown."""
    from pipeline.trajectory import integrate_ascents

    f, nb = plan.free_lift, plan.n_band
    lat, lon = fly(
        integrate_ascents,
        field,
        np.repeat(launch_s, plan.leads_h.size * f.size),
        plan,
        np.tile(plan.t_h_s(f)[:, :nb], (forecast_run.size, 1)),
        run=np.repeat(forecast_run.ravel(), f.size),
    )
    shape = (launch_s.size, plan.leads_h.size, f.size, nb)
    return lat.reshape(shape)[..., plan.band], lon.reshape(shape)[..., plan.band]


def distance_m(lat_a, lon_a, lat_b, lon_b):
    dy = np.radians(lat_a - lat_b) * R_EARTH_M
    dx = np.radians(lon_a - lon_b) * R_EARTH_M * np.cos(np.radians(lat_b))
    return np.hypot(dx, dy)


def test_grid_trajectories_between_flown_free_lifts_are_interpolated(world_files):
    """fly_grid flies about one free lift in 8 and interpolates the others in the band
    (19-21 km): within 15 m of their own flights, and mostly within centimetres, in a world
    whose gridded wind jumps between 60 and 0 m/s from one column to the next near 19 km
    (where the two stencils disagree, flown instead)."""
    from pipeline.atmosphere.wind_field import ForecastField
    from pipeline.io.readers import open_forecast

    days, _, f_paths = world_files
    plan = dataclasses.replace(world_plan(steps=201), leads_h=np.array([6]))
    field = ForecastField.from_dataset(open_forecast([str(p) for p in f_paths], check=False),
                                       days[:2] - 6 * HOUR)  # fmt: skip
    launch_s, run = to_seconds(days[:2]), np.array([[0], [1]])
    lat, lon = fly_grid(plan, field, launch_s, run)
    want_lat, want_lon = every_free_lift_flown(plan, field, launch_s, run)
    flown = flown_free_lifts(plan.free_lift, plan.reference_free_lift)
    assert 26 <= flown.size <= 28 and plan.free_lift.size == 202
    np.testing.assert_array_equal(lat[:, :, flown], want_lat[:, :, flown])
    assert np.isfinite(want_lat).all()
    error = distance_m(lat, lon, want_lat, want_lon)
    assert np.median(error) < 0.1 and 0.01 < error.max() < 15.0


def test_interpolation_next_to_a_trajectory_that_left_the_data_is_flown():
    """Ascents slower than F_L ~ 0.11 drift past the data's east edge (120 km) below
    19 km: the grid's NaN are those of the flights, the rest within 3 m."""
    from pipeline.trajectory import integrate_ascents

    plan = world_plan(steps=201)
    field, launch_s, run = EdgeWind(edge_km=120.0), np.array([1.17e9]), np.array([[0, 0]])
    lat, lon = fly_grid(plan, field, launch_s, run, integrate=integrate_ascents)
    want_lat, want_lon = every_free_lift_flown(plan, field, launch_s, run)
    left = np.isnan(want_lat).any(axis=-1)[0, 0]
    assert 0.10 < plan.free_lift[left].max() < 0.115 and left[-1] == False  # noqa: E712
    np.testing.assert_array_equal(np.isnan(lat), np.isnan(want_lat))
    assert np.nanmax(distance_m(lat, lon, want_lat, want_lon)) < 3.0


def test_jobs_of_one_block_equal_each_job_alone(world_files):
    """The launch hours of a window go through one block: one forecast and one analysis field
    for all their runs and one optimize_days call, each launch with its own job's statistics
    and issued f_opt. Every job's arrays equal those of the job optimised alone."""
    days = world_files[0]
    plan = dataclasses.replace(world_plan(steps=61), leads_h=LEADS_H)
    wide = world_plan(steps=61, std_m_s=0.9)
    other = dataclasses.replace(plan, stats=wide.stats)
    issued = {str(days[3])[:10]: np.array([0.12, np.nan])}
    jobs = [BlockJob(days[:3], plan), BlockJob(days[1:], other, issued_f_opt=issued)]
    paths = {"analysis_paths": world_files[1], "forecast_paths": world_files[2]}
    together = optimize_block(jobs, **paths)
    for job, joint in zip(jobs, together, strict=True):
        (alone,) = optimize_block([job], **paths)
        np.testing.assert_array_equal(joint.days, alone.days)
        assert joint.skipped == alone.skipped and joint.arrays.keys() == alone.arrays.keys()
        for k, a in alone.arrays.items():
            if k in TEXT:
                assert joint.arrays[k].tolist() == a.tolist(), k
            else:
                np.testing.assert_array_equal(joint.arrays[k], a, err_msg=k)
    # the two jobs' statistics really differ on their shared days, and the issued f_opt holds
    p_first, p_second = together[0].arrays["p_opt"][1:], together[1].arrays["p_opt"][:2]
    assert np.nanmax(np.abs(p_first - p_second)) > 1e-3
    assert together[1].arrays["f_opt"][2, 0] == 0.12
