"""Verification of the decisions (issue 20, DESIGN 4.7): scores against direct computations
and nci/scores, the bootstrap's coverage on synthetic campaigns, CORP bands, the paper's
indices with intervals, the ellipse checks, and leave-one-winter-out without leakage."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from scipy.stats import binomtest

from pipeline.config import load_config
from pipeline.days import altitude_grid, history_days
from pipeline.io import products
from pipeline.optimization.blocks import DaySets, optimize_day_sets
from pipeline.optimization.plan import lead_stats, make_plan
from pipeline.outputs import lead_source
from pipeline.report import Reporter
from pipeline.stages.verify_decisions import REPORT_COLUMNS
from pipeline.stats.error_stats import VelocityErrorStats
from pipeline.stats.gaussian import fit_gaussian
from pipeline.verification import decision_scores as ds
from pipeline.verification.cross_validation import (
    fold_statistics,
    fold_thresholds,
    season_start_month,
    winter_of,
)
from pipeline.verification.ellipses import coverage_by_band, energy_scores, fair_energy_score
from pipeline.verification.intervals import bootstrap_i1, clopper_pearson, hoeffding_interval

scores_probability = pytest.importorskip("scores.probability")


def _da(x):
    return xr.DataArray(np.asarray(x, dtype=float), dims=["case"])


# ----------------------------------------------------------------------------- scores


def test_brier_by_hand_and_as_scores_has_it():
    p, o = [0.1, 0.9, 0.5, np.nan], [0.0, 1.0, 1.0, 1.0]
    assert ds.brier(p, o) == pytest.approx((0.01 + 0.01 + 0.25) / 3)
    ref = scores_probability.brier_score(_da(p[:3]), _da(o[:3]))
    assert ds.brier(p, o) == pytest.approx(float(ref))


def test_corp_decomposition_by_hand():
    # PAV on (0, 1, 0, 1) pools the middle pair: CEP = (0, 1/2, 1/2, 1)
    c = ds.corp([0.2, 0.4, 0.6, 0.8], [0, 1, 0, 1])
    assert c.cep == pytest.approx([0.0, 0.5, 0.5, 1.0])
    assert c.brier == pytest.approx(0.2)
    assert (c.mcb, c.dsc, c.unc) == pytest.approx((0.2 - 0.125, 0.25 - 0.125, 0.25))
    assert c.mcb - c.dsc + c.unc == pytest.approx(c.brier)


def test_corp_pools_ties_and_a_calibrated_step_has_no_miscalibration():
    c = ds.corp([0.3, 0.3, 0.7, 0.7, 0.7, 0.7], [1, 0, 1, 1, 0, 1])
    assert c.x == pytest.approx([0.3, 0.7]) and c.cep == pytest.approx([0.5, 0.75])
    exact = ds.corp([0.25] * 4 + [0.75] * 4, [1, 0, 0, 0, 1, 1, 1, 0])
    assert exact.mcb == pytest.approx(0.0, abs=1e-15)


def test_corp_recalibration_equals_scipys_isotonic_regression():
    """The CORP curve is the isotonic (pool-adjacent-violators) regression of the outcomes
    on the sorted probabilities: scipy.optimize.isotonic_regression gives the same values."""
    from scipy.optimize import isotonic_regression

    rng = np.random.default_rng(3)
    p = rng.random(200)  # no ties: both pool the same way
    o = (rng.random(200) < p).astype(float)
    order = np.argsort(p)
    ref = isotonic_regression(o[order], increasing=True).x
    x, cep, _ = ds.recalibrate(p, o)
    assert 3 < np.unique(cep).size < 50  # violators were pooled into steps
    assert cep == pytest.approx(np.interp(x, p[order], ref))


def test_auc_by_hand_and_as_scores_has_it():
    p, o = [0.1, 0.4, 0.35, 0.8], [0, 0, 1, 1]
    assert ds.roc_auc(p, o) == pytest.approx(0.75)  # 3 of the 4 (event, non-event) pairs
    assert ds.roc_auc([0.5, 0.5], [1, 0]) == pytest.approx(0.5)  # a tie counts half
    rng = np.random.default_rng(0)
    q = np.round(rng.random(300), 2)  # ties
    y = (rng.random(300) < q).astype(float)
    assert ds.roc_auc(q, y) == pytest.approx(float(scores_probability.roc_auc(_da(q), _da(y))))
    pod, pofd, _ = ds.roc_points(q, y)
    assert np.trapezoid(pod, pofd) == pytest.approx(ds.roc_auc(q, y))


def test_relative_value_as_scores_has_it():
    alphas = [0.05, 0.2, 0.5, 0.8]
    mine = ds.relative_value(0.7, 0.1, 0.3, alphas)
    ref = scores_probability.relative_economic_value_from_rates(
        xr.DataArray(0.7), xr.DataArray(0.1), xr.DataArray(0.3), alphas
    )
    assert mine == pytest.approx(ref.values)
    # perfect scrubs are worth 1; a rule that never scrubs is worth climatology below s
    assert ds.relative_value(1.0, 0.0, 0.3, alphas) == pytest.approx(1.0)
    assert ds.relative_value(0.0, 0.0, 0.3, [0.5, 0.8]) == pytest.approx(0.0)


def test_decision_table_counts():
    d = ["confirm", "confirm", "stop", "board", "stop", "no-data"]
    o = [1.0, 0.0, 0.0, 1.0, np.nan, np.nan]
    assert ds.decision_counts(d, o, "confirm", "stop", "board") == {
        "n_confirm": 2, "n_confirm_success": 1, "n_stop": 2, "n_stop_failure": 1, "n_board": 1,
    }  # fmt: skip


def test_week_blocks_are_calendar_weeks():
    days = np.array(["2005-01-02", "2005-01-03", "2005-01-09", "2005-01-10"], "datetime64[ns]")
    b = ds.week_blocks(days)  # Sunday, Monday ... Sunday, Monday
    assert b[1] == b[2] and b[0] != b[1] and b[3] != b[2]


def test_few_pairs_give_scores_without_intervals():
    one = ds.scores_with_intervals([0.7], [1.0], np.array(["2005-01-03"], "datetime64[ns]"))
    assert one.n == 1 and one.brier[0] == pytest.approx(0.09) and np.isnan(one.brier[1])
    none = ds.scores_with_intervals([np.nan], [1.0], np.array(["2005-01-03"], "datetime64[ns]"))
    assert none.n == 0 and np.isnan(none.brier[0])


# ----------------------------------------------------------------------------- simulation


def bootstrap_coverage(n_campaigns=300, n_days=84, n_resamples=300, seed=11) -> float:
    """Share of synthetic campaigns (true probabilities q known, outcomes Bernoulli(q),
    forecasts p = q) whose 95 % week-block interval covers the true expected Brier score
    E[BS | q] = mean q (1 - q)."""
    rng = np.random.default_rng(seed)
    days = np.datetime64("2005-01-03", "ns") + np.arange(n_days) * np.timedelta64(1, "D")
    hits = 0
    for c in range(n_campaigns):
        q = rng.beta(0.6, 0.6, n_days)
        o = (rng.random(n_days) < q).astype(float)
        s = ds.scores_with_intervals(q, o, days, n_resamples=n_resamples, seed=c)
        hits += s.brier[1] <= np.mean(q * (1 - q)) <= s.brier[2]
    return hits / n_campaigns


def test_bootstrap_interval_covers_the_true_expected_brier_score():
    assert 0.90 <= bootstrap_coverage() <= 0.99


def test_calibrated_probabilities_sit_in_their_band_and_p_squared_is_flagged():
    rng = np.random.default_rng(5)
    q = rng.random(1500)
    o = (rng.random(1500) < q).astype(float)
    good = ds.consistency_band(q, o, n_resamples=200)
    assert good.mcb < 0.005 and good.mcb_pvalue > 0.05
    assert np.all((good.x >= good.lo - 0.02) & (good.x <= good.hi + 0.02))  # identity inside
    inside = (good.cep >= good.lo) & (good.cep <= good.hi)
    assert np.average(inside, weights=good.weight) > 0.8
    bad = ds.consistency_band(q**2, o, n_resamples=200)
    assert bad.mcb > 0.02 and bad.mcb_pvalue < 0.01
    outside = (bad.cep < bad.lo) | (bad.cep > bad.hi)
    assert np.average(outside, weights=bad.weight) > 0.5


# ----------------------------------------------------------------------------- intervals


def test_clopper_pearson_and_hoeffding():
    lo, hi = clopper_pearson(np.array([0, 7, 10]), np.array([10, 10, 10]))
    for k, a, b in zip((0, 7, 10), lo, hi, strict=True):
        ci = binomtest(k, 10).proportion_ci(confidence_level=0.95, method="exact")
        assert (a, b) == pytest.approx((ci.low, ci.high))
    assert hi[0] == pytest.approx(1 - 0.025 ** (1 / 10))
    h_lo, h_hi = hoeffding_interval(85, 170, delta=0.1)
    eps = np.sqrt(np.log(20) / 340)  # the paper: 170 trajectories give about 10 %
    assert (h_lo, h_hi) == pytest.approx((0.5 - eps, 0.5 + eps)) and eps < 0.1


def test_threshold_bootstrap_brackets_i1_and_is_a_point_when_certain():
    rng = np.random.default_rng(2)
    n = 140
    act = (rng.random(n) < 0.5).astype(float)
    pred = np.stack([act, np.where(rng.random(n) < 0.8, act, 1 - act)])
    blocks = np.arange(n) // 7
    lo, hi = bootstrap_i1(pred, act, blocks, n_resamples=500, level=0.95, seed=0, min_count=5)
    assert lo[0] == hi[0] == 1.0  # a perfect prediction: I1 = 1 in every resample
    i1 = ((pred[1] == 1) & (act == 1)).sum() / (pred[1] == 1).sum()
    assert lo[1] < i1 < hi[1] and hi[1] - lo[1] < 0.3


# ----------------------------------------------------------------------------- ellipses


def test_coverage_of_gaussian_errors_is_nominal_with_binomial_intervals():
    rng = np.random.default_rng(4)
    d, a = 2000, 4
    e_e, e_n = rng.normal(1.0, 2.0, (d, 1, a)), rng.normal(-0.5, 3.0, (d, 1, a))
    g = (np.full((1, 1, a), 1.0), np.full((1, 1, a), 2.0), np.full((1, 1, a), -0.5),
         np.full((1, 1, a), 3.0))  # fmt: skip
    masks = np.array([[True, True, False, False], [False, False, True, True]])
    cov = coverage_by_band(e_e, e_n, g, masks, (0.5, 0.9, 0.9973))
    assert cov["n_days"].tolist() == [[d], [d]] and cov["n_pairs"].tolist() == [[2 * d]] * 2
    assert cov["coverage"][0, 0] == pytest.approx([0.5, 0.9, 0.9973], abs=0.02)
    assert np.all(cov["ci_lo"] <= cov["coverage"]) and np.all(cov["coverage"] <= cov["ci_hi"])


def test_energy_score_of_a_point_is_the_distance_and_spread_helps_when_errors_are_random():
    err_e, err_n = np.array([3000.0, 0.0]), np.array([4000.0, 1000.0])
    zero = np.zeros((2, 2))
    es_stat, es_raw, n = energy_scores(err_e, err_n, zero, zero)
    assert n == 2 and es_raw == pytest.approx(3.0) and es_stat == pytest.approx(3.0)
    rng = np.random.default_rng(1)
    e = rng.normal(0.0, 10_000.0, (400, 2))
    es_stat, es_raw, _ = energy_scores(e[:, 0], e[:, 1], np.zeros((400, 2)),
                                       np.full((400, 2), 10_000.0))  # fmt: skip
    assert es_stat < es_raw


def test_fair_energy_score_is_the_mean_over_ordered_pairs():
    """mean_m |x_m - y| - sum over the M (M - 1) ordered pairs of |x_m - x_j| / (2 M (M - 1)),
    written out as double loops, for ensembles shift + spread z of unequal spreads."""
    rng = np.random.default_rng(4)
    z = rng.normal(size=(5, 2))
    shift, obs = rng.normal(size=(3, 2)), rng.normal(size=(3, 2))
    spread = rng.uniform(0.5, 3.0, (3, 2))
    ens = shift[:, None] + spread[:, None] * z[None]
    got = fair_energy_score(obs, shift, spread, z)
    for n in range(3):
        to_obs = np.mean([np.linalg.norm(x - obs[n]) for x in ens[n]])
        pairs = sum(np.linalg.norm(a - b) for a in ens[n] for b in ens[n])
        assert got[n] == pytest.approx(to_obs - pairs / (2 * 5 * 4), rel=1e-12)


# ----------------------------------------------------------------------------- folds


def test_winters_are_seasons_named_by_their_december():
    days = np.array(["2004-12-01", "2005-02-28", "2005-12-01", "2006-01-15"], "datetime64[ns]")
    assert winter_of(days, (12, 1, 2)).tolist() == [2004, 2004, 2005, 2005]
    assert season_start_month((1, 2, 12)) == 12 and season_start_month(range(1, 13)) == 1
    assert winter_of(days, range(1, 13)).tolist() == [2004, 2005, 2005, 2006]


def _stats(s=2, a=3) -> VelocityErrorStats:
    z = np.zeros((s, a))
    return VelocityErrorStats(("fc-30", "fc-06"), np.arange(a) * 1000.0, z, z + 1, z, z + 1)


def test_a_winter_never_enters_its_own_fold():
    rng = np.random.default_rng(7)
    winters = np.repeat([2004, 2005, 2006], 30)
    e_e, e_n = rng.normal(0, 2, (90, 2, 3)), rng.normal(0, 3, (90, 2, 3))
    base = fold_statistics(e_e, e_n, winters, _stats())
    spoiled_e = e_e.copy()
    spoiled_e[winters == 2005] += 100.0  # 2005's own weather goes wild
    spoiled = fold_statistics(spoiled_e, e_n, winters, _stats())
    assert np.array_equal(spoiled[2005].mean_east, base[2005].mean_east)
    assert np.array_equal(spoiled[2005].std_east, base[2005].std_east)
    assert np.all(spoiled[2004].mean_east > 40) and np.all(spoiled[2006].mean_east > 40)
    others = winters != 2005
    assert base[2005].mean_east == pytest.approx(e_e[others].mean(axis=0))
    assert base[2005].n.tolist() == [[60] * 3] * 2
    pred = (rng.random((2, 90)) < 0.5).astype(float)
    act = pred[0].copy()
    thr = fold_thresholds(pred, act, winters, delta=0.1, min_count=5)
    flipped = act.copy()
    flipped[winters == 2005] = 1 - flipped[winters == 2005]
    thr_flipped = fold_thresholds(pred, flipped, winters, delta=0.1, min_count=5)
    assert np.array_equal(thr[2005], thr_flipped[2005]) and thr[2005][0] == 1.0
    assert thr_flipped[2004][0] < 1.0


def test_one_winter_leaves_nothing_out_of_sample():
    e = np.ones((10, 2, 3))
    only = fold_statistics(e, e, np.full(10, 2005), _stats())
    assert np.isnan(only[2005].std_east).all()


# ----------------------------------------------------------------------------- end to end

TINY = Path(__file__).resolve().parents[2] / "configs" / "tiny.toml"


@pytest.fixture(scope="module")
def two_winters(tmp_path_factory):
    """The tiny world's settings over two winters (Jan 26-31 2005, Jan 1-4 2006), every stage
    up to verify-decisions run in process."""
    from pipeline.stages import build_db, fit_stats, indices, optimize, synth, verify_decisions

    folder = tmp_path_factory.mktemp("two_winters")
    text = TINY.read_text()
    for old, new in (
        ("history_start = 2005-01-01", "history_start = 2005-01-26"),
        ("history_end = 2005-01-20", "history_end = 2006-01-04"),
        ("campaign_start = 2005-02-01", "campaign_start = 2006-01-05"),
        ("campaign_end = 2005-02-05", "campaign_end = 2006-01-06"),
        ("../data_samples/tiny/", "data/"),
        ('dir = "../out/tiny"', 'dir = "out"'),
    ):
        assert old in text
        text = text.replace(old, new)
    path = folder / "two_winters.toml"
    path.write_text(text)
    cfg = load_config(path)
    rep = Reporter(-1)
    for stage in (synth, build_db, fit_stats, indices, optimize, verify_decisions):
        stage.run(cfg, rep)
    return cfg


@pytest.mark.slow
def test_each_winter_is_decided_with_the_other_winters_only(two_winters):
    cfg = two_winters
    out = cfg.out_dir
    cv = pd.read_csv(out / "decisions_cv.csv", parse_dates=["day"])
    history = pd.read_csv(out / "optimize_history.csv", parse_dates=["day"])
    leads = np.array(sorted(cfg.schedule.forecast_leads_h, reverse=True))
    alt = altitude_grid(cfg.stats, cfg.site.altitude_m)
    sources = [lead_source(x) for x in leads]
    in_sample = lead_stats(cfg, leads, alt)
    err_days, e_east, e_north = products.read_velocity_errors(out / "error_stats.nc", sources)
    winters = winter_of(err_days, cfg.schedule.season_months)
    hist = np.isin(err_days, history_days(cfg))  # the campaign days of 2006 fit nothing
    assert sorted(set(winters[hist])) == [2005, 2006]
    for w, other in ((2005, 2006), (2006, 2005)):
        train = hist & (winters == other)
        fit_e, fit_n = fit_gaussian(e_east[train]), fit_gaussian(e_north[train])
        stats = dataclasses.replace(
            in_sample, mean_east=fit_e.mean, std_east=fit_e.std, mean_north=fit_n.mean,
            std_north=fit_n.std,
        )  # fmt: skip
        days = err_days[(winters == w) & np.isin(err_days, history["day"].to_numpy())]
        plan = make_plan(cfg, alt, leads, stats)
        ((result,),) = optimize_day_sets(cfg, Reporter(-1), [DaySets(plan, [days])])
        mine = cv[cv["day"].isin(days)].sort_values(["day", "lead_h"], ascending=[True, False])
        assert mine["p_opt"].to_numpy() == pytest.approx(result.arrays["p_opt"].ravel(), abs=1e-12)
    merged = history.merge(cv, on=["day", "lead_h"], suffixes=("", "_of_cv"))
    assert np.array_equal(merged["p_opt_cv"].to_numpy(), merged["p_opt_of_cv"].to_numpy())
    assert not np.allclose(history["p_opt"], history["p_opt_cv"])  # out of sample differs
    report = pd.read_csv(out / "verify" / "decision_report.csv")
    assert list(report.columns) == list(REPORT_COLUMNS)
    pooled = report[report["lead_h"] == "all"].set_index("sample")
    assert (
        pooled.loc["history_cv", "n"]
        == np.isfinite(cv["p_opt"]).sum()
        - (cv["actual_success"].isin(["unknown", "pending"]) & np.isfinite(cv["p_opt"])).sum()
    )
    assert pooled.loc["history_cv", "brier"] == pytest.approx(
        pooled.loc["history_cv", "mcb"] - pooled.loc["history_cv", "dsc"]
        + pooled.loc["history_cv", "unc"]
    )  # fmt: skip
    assert (out / "verify" / "report.html").read_text().count("data:image/png;base64,") == 3
