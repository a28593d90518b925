"""Sec. IV decisions, the post-flight table (Table 3) and the probability scores."""

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.decision import launch_decision, outcome_counts, post_flight_table
from pipeline.stats.scores import brier_score, reliability_table
from tests.conftest import ROOT, run_main


def test_three_classes_and_boundaries():
    thr = np.array([0.75, 0.75, 0.75, 0.75, 0.95, 0.95, np.nan])
    p = np.array([0.75, 0.7499999, 0.0, 1e-6, 0.95, 0.96, 0.99])
    got = launch_decision(p, thr, 1e-6)
    # exactly at the threshold confirms; exactly at the stop precision is not zero
    assert list(got) == ["confirm", "board", "stop", "board", "confirm", "confirm", "board"]
    assert launch_decision(5e-7, 0.8, 1e-6) == "stop"


def test_table3_counts_and_matches():
    decision = ["stop"] * 4 + ["confirm"] * 3 + ["board"] * 2
    outcome = [0, 0, 0, 1, 1, 1, np.nan, 1, 0]
    t = outcome_counts(decision, outcome).set_index("decision")
    assert t.loc["stop", "n_days"] == 4 and t.loc["stop", "n_matched"] == 3
    assert t.loc["stop", "match_rate"] == pytest.approx(0.75)
    assert t.loc["confirm", "n_matched"] == 2 and t.loc["confirm", "n_unknown"] == 1
    assert t.loc["confirm", "match_rate"] == pytest.approx(1.0)
    assert pd.isna(t.loc["board", "n_matched"]) and t.loc["board", "n_success"] == 1


def test_post_flight_table_uses_last_update_per_day():
    df = pd.DataFrame(
        {
            "day": np.repeat(pd.to_datetime(["2007-01-15 06:00", "2007-01-16 06:00"]), 2),
            "lead_h": [30, 6, 30, 6],
            "decision": ["board", "confirm", "stop", "stop"],
            "outcome": [0.0, 1.0, 0.0, 0.0],
        }
    )
    t = post_flight_table(df)
    last = t[t["update"] == "last"].set_index("decision")
    assert last.loc["confirm", "n_days"] == 1 and last.loc["confirm", "n_matched"] == 1
    assert last.loc["stop", "n_days"] == 1 and last.loc["board", "n_days"] == 0
    fc30 = t[t["update"] == "fc-30"].set_index("decision")
    assert fc30.loc["board", "n_days"] == 1 and fc30.loc["stop", "n_matched"] == 1


def test_missing_data_is_no_data_not_stop():
    """Issue 14 item 1: a NaN P_opt is "no-data" (it was "board", and P_hat floored it to a
    "stop"); Table 3 counts the class apart and the Brier score leaves it out."""
    got = launch_decision([np.nan, 0.0, 0.9], [0.8, 0.8, 0.8], 1e-6)
    assert list(got) == ["no-data", "stop", "confirm"]
    t = outcome_counts(["no-data", "stop", "stop"], [0.0, 0.0, 1.0]).set_index("decision")
    assert t.loc["no-data", "n_days"] == 1 and t.loc["stop", "n_days"] == 2
    assert t.loc["stop", "n_matched"] == 1 and pd.isna(t.loc["no-data", "n_matched"])


def test_unknown_and_pending_outcomes_leave_the_counts():
    """Issue 14 item 2: unknown and pending are counted beside success/failure, never as a
    match or a miss; csv text parses to 1/0/NaN."""
    from pipeline.io.products import outcome_value

    o = outcome_value(pd.Series(["success", "failure", "unknown", "pending", "True"]))
    np.testing.assert_array_equal(o, [1.0, 0.0, np.nan, np.nan, 1.0])
    pending = np.array([False, False, False, True])
    t = outcome_counts(["stop"] * 4, o[:4], pending).set_index("decision")
    assert t.loc["stop", ["n_success", "n_failure", "n_unknown", "n_pending"]].tolist() == [
        1,
        1,
        1,
        1,
    ]
    assert t.loc["stop", "match_rate"] == pytest.approx(0.5)


def test_table3_is_the_last_update_usable_in_time():
    """Issue 14 item 5: the -6 h run is issued after the decision is due (usable False), so
    Table 3 reads the -18 h update, as the paper's Table 2; the per-update rows keep all."""
    df = pd.DataFrame(
        {
            "day": np.repeat(pd.to_datetime(["2007-01-15 06:00", "2007-01-16 06:00"]), 3),
            "lead_h": [30, 18, 6] * 2,
            "usable": [True, True, False] * 2,
            "decision": ["board", "confirm", "stop", "stop", "stop", "confirm"],
            "outcome": [1.0, 1.0, 1.0, 0.0, 0.0, 0.0],
        }
    )
    t = post_flight_table(df)
    last = t[t["update"] == "last"].set_index("decision")
    assert last["lead_h"].iloc[0] == 18
    assert last.loc["confirm", "n_days"] == 1 and last.loc["confirm", "n_matched"] == 1
    assert last.loc["stop", "n_days"] == 1 and last.loc["stop", "n_matched"] == 1
    fc06 = t[t["update"] == "fc-06"].set_index("decision")
    assert fc06.loc["stop", "n_days"] == 1 and fc06.loc["confirm", "n_days"] == 1


def test_brier_and_reliability_by_hand():
    p = np.array([0.9, 0.8, 0.1, 0.3, np.nan])
    o = np.array([1, 0, 0, 1, 1])
    s = brier_score(p, o)
    assert s["n"] == 4
    assert s["brier"] == pytest.approx((0.01 + 0.64 + 0.01 + 0.49) / 4)
    assert s["brier_climatology"] == pytest.approx(0.25)
    assert s["brier_skill"] == pytest.approx(1 - s["brier"] / 0.25)
    r = reliability_table(p, o, n_bins=5)
    assert list(r["n"]) == [1, 1, 0, 0, 2]
    assert r["observed_frequency"][4] == pytest.approx(0.5)
    assert r["mean_p"][4] == pytest.approx(0.85)
    assert np.isnan(r["observed_frequency"][2])
    assert reliability_table([1.0], [1])["n"][-1] == 1  # p = 1 falls in the last bin


@pytest.mark.slow
def test_end_to_end_optimize_and_decide(tmp_path: Path):
    """optimize and decide through the CLI on a small world (the earlier stages too)."""
    cfg_text = (ROOT / "configs" / "default.toml").read_text()
    cfg_text = cfg_text.replace('"../data/default/', f'"{tmp_path}/data/')
    cfg_text = cfg_text.replace('dir = "../out"', f'dir = "{tmp_path}/out"')
    for key, value in (
        ("history_start", "2005-01-01"),
        ("history_end", "2005-01-20"),
        ("campaign_start", "2007-01-15"),
        ("campaign_end", "2007-01-18"),
    ):
        cfg_text = _set(cfg_text, key, value)
    cfg = tmp_path / "small.toml"
    cfg.write_text(cfg_text + "\n")
    for stage in ("synth", "build-db", "fit-stats", "indices", "optimize", "decide"):
        res = run_main(stage, "--config", str(cfg))
        assert res.returncode == 0, f"{stage}: {res.stderr[-2000:]}"
    out = tmp_path / "out"
    dec = pd.read_csv(out / "decisions.csv")
    assert list(dec.columns[:12]) == [
        "day",
        "lead_h",
        "f_opt",
        "p_opt",
        "m_gas_opt_kg",
        "f_bar_min",
        "f_bar_max",
        "dm_upper_kg",
        "dm_lower_kg",
        "threshold",
        "decision",
        "actual_success",
    ]
    assert len(dec) == 4 * 6
    assert dec["f_opt"].between(0.06, 0.25).all() and dec["p_opt"].between(0, 1).all()
    assert set(dec["decision"]) <= {"confirm", "board", "stop"}
    camp = pd.read_csv(out / "campaign.csv")
    last = camp[camp["update"] == "last"]
    assert last["n_days"].sum() == 4
    assert "SYNTHETIC" in res.stdout and "Table 3" in res.stdout
    # --day replaces one day's rows and keeps the others
    before = dec.copy()
    res = run_main("optimize", "--config", str(cfg), "--day", "2007-01-16")
    assert res.returncode == 0, res.stderr[-2000:]
    after = pd.read_csv(out / "decisions.csv")
    pd.testing.assert_frame_equal(before, after)
    shutil.rmtree(tmp_path / "data", ignore_errors=True)


def _set(text: str, key: str, value: str) -> str:
    lines = [
        f"{key} = {value}" if line.startswith(f"{key} =") else line for line in text.splitlines()
    ]
    return "\n".join(lines)
