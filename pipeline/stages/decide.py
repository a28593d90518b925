"""`decide`: the launch-decision procedure and the post-flight table (Morani et al. 2009, IV-V).

Sec. IV, for each forecast update (lead): "confirm" when P_opt >= the lead's threshold
(thresholds.csv: I1 of that lead, Table 2), "stop" when P_opt is zero, which here means
P_opt < ``decision.stop_probability`` (default 1e-6: the analytic P_hat of a zone many
standard deviations away underflows to ~1e-300, so the precision is the config's, not the
float's), otherwise "board" (left to the mission board). A threshold that indices left
undefined (too few cases) cannot confirm. Stop is tested first. Where P_opt is unknown
(missing data: a run, the statistics, a trajectory that left the data) the decision is
"no-data", with its reason in decisions.csv; it is neither a stop nor a launch.

Sec. V (Table 3), from OUT/decisions.csv (the decisions as issued): for each campaign day,
the decision of the last update usable before the decision was due (column ``usable``: the
run was disseminated by launch - decision_lead_h; with the defaults the -18 h one, as in the
paper's Table 2) against the outcome of the "actual" trajectory flown with that update's
f_opt, and, separately, each update's decision against the actual trajectory flown with its
own f_opt. A decision "matches" when confirm met a success or stop met a failure; board
makes no claim. Outcomes are success, failure, unknown (the actual trajectory left the data
before h2 without having been in the zone, or the analyses are incomplete) or pending (the
analyses do not reach the flight yet); unknown and pending are counted apart, never as
matches or misses, and no-data decisions are a class of their own.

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

import numpy as np
import pandas as pd

from pipeline.io.atomic import write_csv_atomic
from pipeline.io.manifest import update_manifest
from pipeline.io.products import outcome_value, outputs_synthetic, read_decisions_csv
from pipeline.outputs import (
    BOARD,
    CAMPAIGN_NAME,
    CONFIRM,
    DECISIONS,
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
)
from pipeline.stats.scores import brier_score, reliability_table

PAPER_LABEL = {
    STOP: "Negative to launch",
    CONFIRM: "Positive to launch",
    BOARD: "Decision left to board",
    NO_DATA: "No data (not a decision)",
}
MATCHING_OUTCOME = {CONFIRM: 1.0, STOP: 0.0}


def launch_decision(p_opt, threshold, stop_probability: float) -> np.ndarray:
    """Sec. IV per forecast update: "stop" if P_opt < stop_probability, else "confirm" if
    P_opt >= threshold, else "board"; "no-data" where P_opt is NaN (missing data is not a
    zero). Arrays broadcast; a NaN threshold never confirms."""
    p = np.asarray(p_opt, dtype=float)
    thr = np.asarray(threshold, dtype=float)
    with np.errstate(invalid="ignore"):
        confirm = p >= thr
    decision = np.where(p < stop_probability, STOP, np.where(confirm, CONFIRM, BOARD))
    return np.where(np.isnan(p), NO_DATA, decision)


def read_rows(path: Path, required) -> pd.DataFrame:
    """A decisions-like CSV with day parsed, ``outcome`` 1/0/NaN and ``pending`` flags."""
    df = read_decisions_csv(path, required)
    df["outcome"] = outcome_value(df["actual_success"])
    df["pending"] = df["actual_success"].astype(str).str.strip().str.lower() == PENDING
    return df


def outcome_counts(decision, outcome, pending=None) -> pd.DataFrame:
    """Table 3 counts per decision class: days, successes, failures, unknown and pending
    outcomes (left out of the matches), matches."""
    decision = np.asarray(decision, dtype=str)
    outcome = np.asarray(outcome, dtype=float)
    pending = np.zeros(decision.shape, bool) if pending is None else np.asarray(pending, bool)
    rows = []
    for d in DECISIONS:
        sel = decision == d
        o = outcome[sel]
        known = int(np.isfinite(o).sum())
        n_pending = int(pending[sel].sum())
        matched = int((o == MATCHING_OUTCOME[d]).sum()) if d in MATCHING_OUTCOME else None
        rows.append(
            {
                "decision": d,
                "n_days": int(sel.sum()),
                "n_success": int((o == 1).sum()),
                "n_failure": int((o == 0).sum()),
                "n_unknown": int(sel.sum()) - known - n_pending,
                "n_pending": n_pending,
                "n_matched": matched,
                "match_rate": matched / known if matched is not None and known else None,
            }
        )
    return pd.DataFrame(rows)


def usable_flags(df: pd.DataFrame) -> np.ndarray | None:
    """decisions.csv ``usable`` as booleans (written True/False, read back as bool or text);
    None when the column is absent."""
    if "usable" not in df:
        return None
    return df["usable"].astype(str).str.lower().isin(["true", "1", "1.0"]).to_numpy()


def last_usable(df: pd.DataFrame) -> pd.DataFrame:
    """Per day the update of the shortest lead among those usable before the decision was
    due (column ``usable``; every update when the column is absent)."""
    usable = usable_flags(df)
    pool = df if usable is None else df[usable]
    return pool.loc[pool.groupby("day")["lead_h"].idxmin()]


def post_flight_table(df: pd.DataFrame) -> pd.DataFrame:
    """campaign.csv: Table 3 of the last usable update per day, then the same per update."""
    pending = df["pending"] if "pending" in df else None
    last = last_usable(df)
    parts = [
        outcome_counts(
            last["decision"], last["outcome"], None if pending is None else last["pending"]
        ).assign(
            update="last",
            lead_h=int(last["lead_h"].max()) if last["lead_h"].nunique() == 1 else None,
        )
    ]
    for lead in sorted(df["lead_h"].unique(), reverse=True):
        sub = df[df["lead_h"] == lead]
        parts.append(
            outcome_counts(
                sub["decision"], sub["outcome"], None if pending is None else sub["pending"]
            ).assign(update=f"fc-{int(lead):02d}", lead_h=int(lead))
        )
    table = pd.concat(parts, ignore_index=True)
    table["lead_h"] = table["lead_h"].astype("Int64")
    table["n_matched"] = table["n_matched"].astype("Int64")
    return table[
        [
            "update",
            "lead_h",
            "decision",
            "n_days",
            "n_success",
            "n_failure",
            "n_unknown",
            "n_pending",
            "n_matched",
            "match_rate",
        ]
    ]


def score_tables(samples: dict[str, pd.DataFrame]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(scores, reliability): Brier and binned reliability per sample, per lead and pooled."""
    scores, rel = [], []
    for name, df in samples.items():
        groups = [("all", df)] + [
            (str(int(lead)), df[df["lead_h"] == lead])
            for lead in sorted(df["lead_h"].unique(), reverse=True)
        ]
        for lead, sub in groups:
            no_data = sub["decision"] == NO_DATA
            pending = sub["pending"] if "pending" in sub else np.zeros(len(sub), bool)
            scores.append(
                {
                    "sample": name,
                    "lead_h": lead,
                    **brier_score(sub["p_opt"], sub["outcome"]),
                    "n_no_data": int(no_data.sum()),
                    "n_unknown": int((~no_data & sub["outcome"].isna() & ~pending).sum()),
                    "n_pending": int((~no_data & pending).sum()),
                }
            )
            table = pd.DataFrame(reliability_table(sub["p_opt"], sub["outcome"]))
            rel.append(table.assign(sample=name, lead_h=lead))
    rel_df = pd.concat(rel, ignore_index=True)
    cols = ["sample", "lead_h", "bin_lower", "bin_upper", "n", "mean_p", "observed_frequency"]
    return pd.DataFrame(scores), rel_df[cols]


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
    tag = " (SYNTHETIC world)" if synthetic else ""
    n_days = df["day"].nunique()
    last = table[table["update"] == "last"].set_index("decision")
    lead = last["lead_h"].dropna()
    which = f"fc-{int(lead.iloc[0]):02d}" if len(lead) else "per day"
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
    rep.result(summary_text(table, scores, df, synthetic))
    return written
