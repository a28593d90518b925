"""The launch-decision procedure and the post-flight table (Morani et al. 2009, IV-V).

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
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.outputs import BOARD, CONFIRM, DECISIONS, NO_DATA, STOP, lead_source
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
            ).assign(update=lead_source(lead), lead_h=int(lead))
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
