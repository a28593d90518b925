"""The day's decision table (markdown) and its height in the layout."""

from __future__ import annotations

import numpy as np
import pandas as pd
import rerun as rr

from pipeline.outputs import NO_DATA, data_label, lead_source
from pipeline.recording.day.data import NOTE_SHARE, TABLE_SHARE, DayData


def _format(value: float, fmt: str) -> str:
    return "-" if not np.isfinite(value) else format(value, fmt)


def usable_text(value: float) -> str:
    return "n/a" if not np.isfinite(value) else ("yes" if value else "**NO**")


DECISION_TEXT = {"confirm": "**CONFIRM**", "board": "board", "stop": "**STOP**"}
ACTING_MARK = "▶"
"""Marks the row of the update the board acts on in the day's table."""


def decision_text(decision: str) -> str:
    return DECISION_TEXT.get(decision, f"**{decision.upper()}**")


def utc_text(time, fmt: str = "%m-%d %H:%M") -> str:
    """A datetime64 as UTC text ("01-19 18:00"), "-" for NaT or None."""
    if time is None or np.isnat(np.datetime64(time)):
        return "-"
    return pd.Timestamp(time).strftime(fmt)


def _times(data: DayData, times) -> np.ndarray:
    n = len(data.leads_h)
    return np.full(n, np.datetime64("NaT"), "datetime64[ns]") if times is None else times


def acting_markdown(data: DayData) -> str:
    """Which update the board acts on: the last one usable before the decision was due, its
    run and issue time and its decision; or that no update was usable in time."""
    due = f"the decision due {utc_text(data.decision_due, '%Y-%m-%d %H:%M')} UTC"
    names = data.lead_names
    if data.acting < 0:
        return (
            f"**No update was usable before {due}**; the actual flight shown is "
            f"{names[-1]}'s f_opt."
        )
    i = data.acting
    run = utc_text(_times(data, data.run_init)[i], "%Y-%m-%d %H UTC")
    issued = utc_text(_times(data, data.issued_at)[i], "%Y-%m-%d %H:%M UTC")
    return (
        f"{ACTING_MARK} **The board acts on {names[i]}: {decision_text(str(data.decision[i]))}**"
        f" (run {run}, issued {issued}; the last update usable before {due}); "
        f"the actual flight (red) is at its f_opt."
    )


def summary_markdown(data: DayData) -> str:
    """The decision table of the day (markdown): the data label, which update the board acts
    on, one row per forecast update, then why each update without data has none."""
    day = str(data.day.astype("datetime64[m]")).replace("T", " ")
    label = f"**{data_label(data.synthetic)}**"
    issued = _times(data, data.issued_at)
    # a no-data update has no optimum: its f_opt is a fallback, its gas mass not a proposal
    optimum = np.where(np.asarray(data.decision) == NO_DATA, np.nan, 1.0)
    f_opt, m_gas = data.f_opt * optimum, data.m_gas_opt_kg * optimum
    rows = [
        f"| {f'**{ACTING_MARK} {name}**' if i == data.acting else name} | "
        f"{utc_text(issued[i])} | {usable_text(data.usable[i])} | "
        f"{_format(data.p_opt[i], '.3f')} | {_format(data.threshold[i], '.3f')} | "
        f"{decision_text(str(data.decision[i]))} | {_format(100 * f_opt[i], '.2f')} | "
        f"{_format(m_gas[i], '.1f')} | "
        f"{_format(data.dm_lower_kg[i], '+.1f')} | {_format(data.dm_upper_kg[i], '+.1f')} | "
        f"{data.actual_success[i]} |"
        for i, name in enumerate(data.lead_names)
    ]
    notes = [
        f"- {name} {data.decision[i]}: {data.reason[i]}"
        for i, name in enumerate(data.lead_names)
        if str(data.reason[i]).strip()
    ]
    return (
        f"### Launch {day} UTC, {data.site_name}\n\n"
        f"{label}. Zone {data.h1_m / 1e3:g}-{data.h2_m / 1e3:g} km, p0 = {data.p0:g}; "
        "gas margins keep P_hat >= p0 (Eq. 24).\n\n"
        f"{acting_markdown(data)}\n\n"
        "| update | issued UTC | usable | P_opt | threshold | decision | f_opt % | M_gas kg | "
        "dM lower kg | dM upper kg | outcome |\n"
        "|---|---|---|--:|--:|---|--:|--:|--:|--:|---|\n"
        + "\n".join(rows)
        + "\n"
        + ("\n" + "\n".join(notes) + "\n" if notes else "")
    )


def table_share(data: DayData) -> float:
    """The table's height share: room for its rows and a line per note below it."""
    notes = sum(bool(str(r).strip()) for r in data.reason)
    return min(TABLE_SHARE + NOTE_SHARE * notes, 0.55)


def log_summary(rec: rr.RecordingStream, data: DayData) -> None:
    rec.log(
        "summary", rr.TextDocument(summary_markdown(data), media_type="text/markdown"), static=True
    )
    if data.window is not None:
        rec.log(
            "window",
            rr.TextDocument(window_markdown(data), media_type="text/markdown"),
            static=True,
        )


WINDOW_LETTER = {"confirm": "C", "board": "B", "stop": "S", "no-data": "N"}
BEST_MARK = "★"


def window_markdown(data: DayData) -> str:
    """The launch window (markdown): one row per hour, one column per forecast update with
    its decision letter and P_opt (the update the board acts on in bold), the best hour
    marked; its flight is the one on the map."""
    w = data.window
    if w is None:
        return ""
    day = str(data.day.astype("datetime64[D]"))
    names = [lead_source(lead) for lead in w.leads_h]
    rows = []
    for i, hour in enumerate(w.hours):
        cells = []
        for j in range(len(names)):
            text = (
                f"{WINDOW_LETTER.get(str(w.decision[i, j]), '?')} {_format(w.p_opt[i, j], '.2f')}"
            )
            cells.append(f"**{ACTING_MARK} {text}**" if j == w.acting[i] else text)
        mark = f" **{BEST_MARK} best**" if i == w.best else ""
        rows.append(f"| {int(hour):02d} UTC{mark} | " + " | ".join(cells) + " |")
    label = f"**{data_label(data.synthetic)}**"
    return (
        f"### Launch window {day}, {data.site_name}\n\n"
        f"{label}. Per launch hour and forecast update: decision (C confirm, B board, "
        f"S stop, N no data) and P_opt; {ACTING_MARK} the update the board acts on (the last "
        f"usable in time); {BEST_MARK} the hour whose acted-on P_opt is highest: its flight "
        "is on the map and in the Decisions tab.\n\n"
        "| hour | " + " | ".join(names) + " |\n"
        "|---|" + "---|" * len(names) + "\n" + "\n".join(rows) + "\n"
    )
