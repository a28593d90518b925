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
DECISIONS_CV_NAME = "decisions_cv.csv"
"""The decisions of the history days out of sample (DESIGN 4.7): leave one winter out."""
CAMPAIGN_NAME = "campaign.csv"
SCORES_NAME = "scores.csv"
RELIABILITY_NAME = "reliability.csv"
VERIFY_DIR = "verify"
DECISION_REPORT_NAME = "decision_report.csv"
VERIFY_RELIABILITY_NAME = "reliability.csv"
VALUE_NAME = "value.csv"
REPORT_HTML_NAME = "report.html"
"""`verify-decisions` writes these under OUT/verify (DESIGN 4.7)."""
RECORDINGS_DIR = "recordings"
CAMPAIGN_RECORDING = "campaign.rrd"
VERIFICATION_RECORDING = "verification.rrd"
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
    "p_opt_cv",
    "threshold",
    "decision",
    "actual_success",
    "reason",
)
"""optimize_history.csv: p_opt in sample (statistics and thresholds fitted on every history
day), p_opt_cv out of sample (fitted on the other winters, DESIGN 4.7; empty with one
winter); threshold and decision are the in-sample ones."""


def lead_source(lead_h) -> str:
    """The source name of a forecast lead, "fc-LL" (lead 6 h -> "fc-06"). [h]"""
    return f"fc-{int(lead_h):02d}"


def day_recording_path(out_dir: Path, day: dt.date) -> Path:
    """OUT/recordings/YYYY-MM-DD.rrd, the recording of launch day ``day``."""
    return out_dir / RECORDINGS_DIR / f"{day.isoformat()}.rrd"


SYNTHETIC_WORLD = "SYNTHETIC world"
"""The one label of synthetic data in every title, report, table and recording."""


def synthetic_label(synthetic: bool) -> str:
    """The suffix of a title: " (SYNTHETIC world)" when the data are synthetic, else ""."""
    return f" ({SYNTHETIC_WORLD})" if synthetic else ""


def data_label(synthetic: bool) -> str:
    """What the data are, for a table or a recording: "SYNTHETIC world, not real data" or
    "real data"."""
    return f"{SYNTHETIC_WORLD}, not real data" if synthetic else "real data"


CF_CONVENTIONS = "CF-1.8"
"""The ``Conventions`` of every netCDF file the package writes."""


def product_attrs(cfg, *, title: str, history: str, source: str, **extra) -> dict:
    """Global attributes of an output netCDF: ``Conventions`` (CF_CONVENTIONS), ``title``,
    ``history``, ``source``, ``config_sha256`` of ``cfg``, then ``extra`` in order (the
    ``synthetic`` flag 0/1 among them where the data can be synthetic)."""
    return {
        "Conventions": CF_CONVENTIONS,
        "title": title,
        "history": history,
        "source": source,
        "config_sha256": cfg.sha256,
        **extra,
    }
