"""Readers of the stage outputs (DESIGN 4.4): one place that opens every file a stage wrote.

Every reader names the file in its errors; a missing upstream file is one message,
``PATH: not found; run `balloon-pipeline STAGE` first`` (InputError, exit 2).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.errors import DataError, InputError
from pipeline.outputs import FAILURE, SUCCESS

LEGACY_OUTCOME = {"true": SUCCESS, "1": SUCCESS, "1.0": SUCCESS}
LEGACY_OUTCOME |= {"false": FAILURE, "0": FAILURE, "0.0": FAILURE}
"""Outcomes as earlier versions wrote them (True/False, 1/0)."""


def need(path: Path, stage: str) -> Path:
    """``path``, or InputError naming the stage that writes it."""
    if not path.exists():
        raise InputError(f"{path}: not found; run `balloon-pipeline {stage}` first")
    return path


def outcome_text(values) -> pd.Series:
    """actual_success as success | failure | unknown | pending ("" where empty)."""
    text = pd.Series(values).astype(str).str.strip().str.lower()
    text = text.replace(LEGACY_OUTCOME)
    return text.where(~pd.Series(values).isna(), "")


def outcome_value(values) -> np.ndarray:
    """actual_success as 1.0 (success), 0.0 (failure) or NaN (unknown, pending, empty)."""
    text = outcome_text(values)
    return np.select([text == SUCCESS, text == FAILURE], [1.0, 0.0], np.nan)


def read_decisions_csv(path: Path, required=()) -> pd.DataFrame:
    """decisions.csv (or optimize_history.csv) with ``day`` as launch datetimes, ``decision``
    as text and ``actual_success`` as success | failure | unknown | pending."""
    need(path, "optimize")
    try:
        df = pd.read_csv(path, parse_dates=["day"])
    except (OSError, ValueError) as err:
        raise DataError(f"{path}: cannot read as CSV ({err})") from None
    missing = [c for c in required if c not in df.columns]
    if missing:
        raise DataError(f"{path}: missing column(s) {', '.join(missing)}")
    df["decision"] = df["decision"].fillna("").astype(str)
    for text in ("reason", "outcome_reason"):
        if text in df:
            df[text] = df[text].astype(object).fillna("").astype(str)
    df["actual_success"] = outcome_text(df["actual_success"]).to_numpy()
    return df
