"""`decide`: the decisions as issued, the post-flight table and the scores (Morani et al.
2009, IV-V; the rules are :mod:`pipeline.decision`).

Beyond the paper, the probabilities themselves are scored: Brier score of P_opt against
the actual outcome at f_opt, per lead and over all leads, on the campaign days and on the
history days (OUT/optimize_history.csv, written by `optimize`; in-sample, since the
statistics were fitted on those days), and the reliability-diagram data (P_opt in ten bins
against the observed frequency).

Writes (atomically):
- OUT/campaign.csv: ``update`` ("last" = Table 3 proper, or "fc-LL"), ``lead_h``,
  ``decision`` (stop, board, confirm, no-data), ``n_days``, ``n_success``, ``n_failure``,
  ``n_unknown``, ``n_pending``, ``n_matched``, ``match_rate`` (matched / days with a known
  outcome; empty for board), ``synthetic``;
- OUT/scores.csv: ``sample`` (campaign | history), ``lead_h`` ("all" or the lead), ``n``,
  ``brier``, ``base_rate``, ``brier_climatology``, ``brier_skill``, ``mean_p``,
  ``n_no_data``, ``n_unknown``, ``n_pending`` (pairs left out), ``synthetic``;
- OUT/reliability.csv: ``sample``, ``lead_h``, ``bin_lower``, ``bin_upper``, ``n``,
  ``mean_p``, ``observed_frequency``, ``synthetic``.
"""

from __future__ import annotations

import time
from pathlib import Path

import pandas as pd

from pipeline.decision import PAPER_LABEL, post_flight_table, score_tables
from pipeline.io.atomic import write_csv_atomic
from pipeline.io.manifest import update_manifest
from pipeline.io.products import outcome_value, outputs_synthetic, read_decisions_csv
from pipeline.outputs import (
    BOARD,
    CAMPAIGN_NAME,
    CONFIRM,
    DECISIONS_NAME,
    FAILURE,
    HISTORY_NAME,
    NO_DATA,
    PENDING,
    RELIABILITY_NAME,
    SCORES_NAME,
    STOP,
    SUCCESS,
    UNKNOWN,
    lead_source,
    synthetic_label,
)


def read_rows(path: Path, required) -> pd.DataFrame:
    """A decisions-like CSV with day parsed, ``outcome`` 1/0/NaN and ``pending`` flags."""
    df = read_decisions_csv(path, required)
    df["outcome"] = outcome_value(df["actual_success"])
    df["pending"] = df["actual_success"].astype(str).str.strip().str.lower() == PENDING
    return df


def _fmt_rate(x) -> str:
    return "  -  " if x is None or pd.isna(x) else f"{x:5.0%}"


def _counts_note(r) -> str:
    """ "unknown u, pending p" of a campaign.csv row, or "" when both are zero."""
    parts = [f"{k} {int(r[f'n_{k}'])}" for k in ("unknown", "pending") if int(r[f"n_{k}"])]
    return f"  ({', '.join(parts)})" if parts else ""


def summary_text(
    table: pd.DataFrame, scores: pd.DataFrame, df: pd.DataFrame, synthetic: bool
) -> str:
    """Table 3 (last usable update), the per-update counts and the Brier scores per lead."""
    tag = synthetic_label(synthetic)
    n_days = df["day"].nunique()
    last = table[table["update"] == "last"].set_index("decision")
    lead = last["lead_h"].dropna()
    which = lead_source(lead.iloc[0]) if len(lead) else "per day"
    lines = [
        f"decide: {n_days} campaign day(s){tag}",
        "",
        f"Table 3  Operative procedure results (last update usable before the decision: {which})",
        f"{'':<26}{'Procedure outcomes':>20}{'Matching outcomes':>20}{'success/failure':>18}",
    ]
    for d in (STOP, CONFIRM, BOARD, NO_DATA):
        r = last.loc[d]
        match = "-" if pd.isna(r["n_matched"]) else str(int(r["n_matched"]))
        lines.append(
            f"{PAPER_LABEL[d]:<26}{int(r['n_days']):>20}{match:>20}"
            f"{int(r['n_success']):>9}/{int(r['n_failure'])}{_counts_note(r)}"
        )
    n_last = int(last["n_days"].sum())
    if n_last < n_days:
        lines.append(f"  ({n_days - n_last} day(s) without an update usable in time)")
    usable = set(df.loc[df["usable"].astype(str).str.lower() == "true", "lead_h"])
    lines += [
        "",
        "Per forecast update: days (matched rate) by decision",
        f"{'update':<8}{'stop':>16}{'board':>10}{'confirm':>16}{'no-data':>10}",
    ]
    for upd, sub in table[table["update"] != "last"].groupby("update", sort=False):
        s = sub.set_index("decision")
        stop, conf = s.loc[STOP], s.loc[CONFIRM]
        note = "" if int(sub["lead_h"].iloc[0]) in usable else "  not usable in time"
        lines.append(
            f"{upd:<8}{int(stop['n_days']):>8} ({_fmt_rate(stop['match_rate'])})"
            f"{int(s.loc[BOARD, 'n_days']):>10}"
            f"{int(conf['n_days']):>8} ({_fmt_rate(conf['match_rate'])})"
            f"{int(s.loc[NO_DATA, 'n_days']):>10}{note}"
        )
    lines += [
        "",
        "Brier score of P_opt vs the actual outcome at f_opt (climatology, n; no-data, "
        "unknown and pending outcomes left out)",
        f"{'lead':<8}" + "".join(f"{s:>28}" for s in scores["sample"].unique()),
    ]
    piv = {(r["sample"], r["lead_h"]): r for _, r in scores.iterrows()}
    for lead in scores["lead_h"].unique():
        cells = []
        for s in scores["sample"].unique():
            r = piv.get((s, lead))
            cells.append(
                ""
                if r is None or r["n"] == 0
                else f"{r['brier']:.3f} ({r['brier_climatology']:.3f}, n={int(r['n'])})"
            )
        label = lead if lead == "all" else f"-{int(lead)} h"
        lines.append(f"{label:<8}" + "".join(f"{c:>28}" for c in cells))
    left_out = scores[scores["lead_h"] == "all"]
    lines.append(
        "left out: "
        + "; ".join(
            f"{r['sample']} no-data {int(r['n_no_data'])}, unknown {int(r['n_unknown'])}, "
            f"pending {int(r['n_pending'])}"
            for _, r in left_out.iterrows()
        )
    )
    return "\n".join(lines)


def day_lines(df: pd.DataFrame) -> list[str]:
    """One line per campaign day: the decision of each update and the outcomes."""
    short = {STOP: "S", BOARD: "B", CONFIRM: "C", NO_DATA: "N"}
    mark = {SUCCESS: "+", FAILURE: "x", UNKNOWN: "?", PENDING: "."}
    lines = []
    for day, sub in df.sort_values("lead_h", ascending=False).groupby("day"):
        seq = " ".join(short.get(d, "?") for d in sub["decision"])
        out = "".join(mark.get(str(o), "?") for o in sub["actual_success"])
        lines.append(f"{str(day)[:10]}  {seq}  outcomes {out}")
    return lines


def run(cfg, rep, **_options) -> list[Path]:
    """Post-flight table and probability scores; write campaign, scores, reliability CSVs."""
    t0 = time.monotonic()
    out = cfg.out_dir
    need = ["day", "lead_h", "p_opt", "threshold", "decision", "actual_success"]
    df = read_rows(out / DECISIONS_NAME, need)  # the decisions as issued (a record)
    samples = {"campaign": df}
    if (out / HISTORY_NAME).exists():
        samples["history"] = read_rows(out / HISTORY_NAME, need)
    synthetic = outputs_synthetic(cfg)
    table = post_flight_table(df)
    scores, rel = score_tables(samples)
    summary = summary_text(table, scores, df, synthetic)
    if cfg.schedule.windowed:
        table, scores, rel = hourly_tables(cfg.schedule.window_hours, samples)
    written = [
        write_csv_atomic(t.assign(synthetic=int(synthetic)), out / name)
        for t, name in ((table, CAMPAIGN_NAME), (scores, SCORES_NAME), (rel, RELIABILITY_NAME))
    ]
    for path in written:
        rep.wrote(path)
    update_manifest(
        cfg,
        "decide",
        timing_s=time.monotonic() - t0,
        extra={
            "campaign_days": int(df["day"].nunique()),
            "synthetic": synthetic,
            "stop_probability": cfg.decision.stop_probability,
        },
    )
    for line in day_lines(df):
        rep.detail(line)
    rep.result(summary)
    return written


def hourly_tables(hours, samples: dict[str, pd.DataFrame]) -> tuple[pd.DataFrame, ...]:
    """campaign.csv, scores.csv and reliability.csv of a launch window: the tables of each
    launch hour, then of the whole window ("all"), a first column launch_hour_utc."""
    parts: tuple[list, list, list] = ([], [], [])
    for hour in [*hours, "all"]:
        pick = {
            k: v if hour == "all" else v[v["launch_hour_utc"] == hour] for k, v in samples.items()
        }
        tables = (post_flight_table(pick["campaign"]), *score_tables(pick))
        for out, t in zip(parts, tables, strict=True):
            out.append(t.assign(launch_hour_utc=str(hour))[["launch_hour_utc", *t.columns]])
    campaign, scores, rel = (pd.concat(p, ignore_index=True) for p in parts)
    return campaign, scores, rel
