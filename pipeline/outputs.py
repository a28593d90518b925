"""The output contract (DESIGN 4.4): file names under OUT and the columns of decisions.csv.

Stages import these names instead of spelling the files; other tools rely on them.
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path

TRAJECTORIES_NAME = "trajectories.nc"
ERROR_STATS_NAME = "error_stats.nc"
INDICES_NAME = "indices.csv"
THRESHOLDS_NAME = "thresholds.csv"
DECISIONS_NAME = "decisions.csv"
OPTIMIZE_NAME = "optimize.nc"
HISTORY_NAME = "optimize_history.csv"
"""P_opt and outcomes of the history days (for the Brier scores of `decide`)."""
CAMPAIGN_NAME = "campaign.csv"
SCORES_NAME = "scores.csv"
RELIABILITY_NAME = "reliability.csv"
RECORDINGS_DIR = "recordings"
CAMPAIGN_RECORDING = "campaign.rrd"
CLIMATOLOGY_NAME = "climatology.csv"
"""Per (month, launch_hour_utc): n_days, success_rate, ci_lo, ci_hi, f_best_median (4.8)."""
CLIMATOLOGY_DETAIL_NAME = "climatology.nc"
"""Per (day, launch_hour_utc, free_lift): the actual trajectory's outcome."""
CLIMATOLOGY_RECORDING = "climatology.rrd"
CLIMATOLOGY_COLUMNS = (
    "month",
    "launch_hour_utc",
    "n_days",
    "success_rate",
    "ci_lo",
    "ci_hi",
    "f_best_median",
)

DECISION_COLUMNS = (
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
)
"""decisions.csv: one row per (campaign day, lead_h), these columns first (more may follow)."""

DECISION_EXTRA_COLUMNS = (
    "reason",
    "usable",
    "run_init",
    "issued_at",
    "dm_lower_eq24_kg",
    "f_bar_min_at_limit",
    "f_bar_max_at_limit",
    "altitude_best_m",
    "outcome_reason",
)
"""decisions.csv columns after DECISION_COLUMNS (DESIGN 4.4, decisions issue):

reason: why a decision is ``no-data`` (which source, altitude, file or run), else empty;
usable: the run was usable (issued_at) before the decision was due (launch - decision_lead_h);
run_init, issued_at: the update's run init time and init + dissemination_delay_h (ISO UTC);
dm_lower_eq24_kg: Eq. 24 as printed (divided by M_gr alone); f_bar_*_at_limit: P_hat is
still >= p0 at the structural free-lift limit (the true bound lies beyond it);
outcome_reason: why actual_success is ``unknown`` or ``pending``, else empty."""

OUTCOME_COLUMNS = ("actual_success", "outcome_reason")
"""The columns a later run may fill in; every other column of an issued decision is a record."""

CONFIRM, BOARD, STOP, NO_DATA = "confirm", "board", "stop", "no-data"
DECISIONS = (STOP, BOARD, CONFIRM, NO_DATA)
"""Values of decisions.csv ``decision`` (Sec. IV, and no-data where P_opt is unknown)."""
SUCCESS, FAILURE, UNKNOWN, PENDING = "success", "failure", "unknown", "pending"
OUTCOMES = (SUCCESS, FAILURE, UNKNOWN, PENDING)
"""Values of ``actual_success``: unknown where the actual trajectory left the data before h2
without having been in the zone, or the analyses are incomplete; pending where the analyses
do not reach the flight yet (a day in the future of the data)."""

HISTORY_COLUMNS = (
    "day",
    "lead_h",
    "f_opt",
    "p_opt",
    "threshold",
    "decision",
    "actual_success",
    "reason",
)


def lead_source(lead_h) -> str:
    """The source name of a forecast lead, "fc-LL" (lead 6 h -> "fc-06"). [h]"""
    return f"fc-{int(lead_h):02d}"


def day_recording_path(out_dir: Path, day: dt.date) -> Path:
    """OUT/recordings/YYYY-MM-DD.rrd, the recording of launch day ``day``."""
    return out_dir / RECORDINGS_DIR / f"{day.isoformat()}.rrd"


def synthetic_label(synthetic: bool) -> str:
    """ " (SYNTHETIC world)" when the data are synthetic, else ""."""
    return " (SYNTHETIC world)" if synthetic else ""
