"""The stage graph (DESIGN 2): which stage reads and writes which file, declared once.

A rule names a stage, the stage outputs it reads (file names under OUT, or the input data
``DATA``) and the files it writes. `run` and `nightly` run the rules in their declared order
(upstream first, checked by :func:`order`), ``run --dry-run`` compares the files' times as
make does, and the message for a missing upstream file names the stage that writes it
(:func:`writer_of`). The commands behind the rules live in :mod:`pipeline.stages.registry`.
"""

from __future__ import annotations

from dataclasses import dataclass

from pipeline.outputs import (
    CAMPAIGN_NAME,
    CAMPAIGN_RECORDING,
    CLIMATOLOGY_DETAIL_NAME,
    CLIMATOLOGY_NAME,
    CLIMATOLOGY_RECORDING,
    DECISION_REPORT_NAME,
    DECISIONS_CV_NAME,
    DECISIONS_NAME,
    ERROR_STATS_NAME,
    HISTORY_NAME,
    INDICES_NAME,
    OPTIMIZE_NAME,
    RECORDINGS_DIR,
    RELIABILITY_NAME,
    REPORT_HTML_NAME,
    SCORES_NAME,
    THRESHOLDS_NAME,
    TRAJECTORIES_NAME,
    VALUE_NAME,
    VERIFICATION_RECORDING,
    VERIFY_DIR,
    VERIFY_RELIABILITY_NAME,
)

DATA = "[data]"
"""The input files the config's ``[data] analysis`` and ``forecast`` globs match."""


@dataclass(frozen=True)
class Rule:
    """One stage of the graph: its name (the command), what it reads and what it writes."""

    name: str
    reads: tuple[str, ...]
    writes: tuple[str, ...]


RULES: tuple[Rule, ...] = (
    Rule("synth", (), (DATA,)),
    Rule("build-db", (DATA,), (TRAJECTORIES_NAME,)),
    Rule("fit-stats", (TRAJECTORIES_NAME,), (ERROR_STATS_NAME,)),
    Rule("indices", (TRAJECTORIES_NAME, ERROR_STATS_NAME), (INDICES_NAME, THRESHOLDS_NAME)),
    Rule(
        "optimize",
        (DATA, TRAJECTORIES_NAME, ERROR_STATS_NAME, THRESHOLDS_NAME),
        (DECISIONS_NAME, OPTIMIZE_NAME, HISTORY_NAME, DECISIONS_CV_NAME),
    ),
    Rule(
        "decide",
        (DECISIONS_NAME, HISTORY_NAME),
        (CAMPAIGN_NAME, SCORES_NAME, RELIABILITY_NAME),
    ),
    Rule(
        "record",
        (DECISIONS_NAME, OPTIMIZE_NAME, ERROR_STATS_NAME, CAMPAIGN_NAME),
        (f"{RECORDINGS_DIR}/{CAMPAIGN_RECORDING}",),
    ),
    Rule(
        "verify-decisions",
        (
            TRAJECTORIES_NAME,
            ERROR_STATS_NAME,
            THRESHOLDS_NAME,
            DECISIONS_NAME,
            HISTORY_NAME,
            DECISIONS_CV_NAME,
        ),
        (
            f"{VERIFY_DIR}/{DECISION_REPORT_NAME}",
            f"{VERIFY_DIR}/{VERIFY_RELIABILITY_NAME}",
            f"{VERIFY_DIR}/{VALUE_NAME}",
            f"{VERIFY_DIR}/{REPORT_HTML_NAME}",
            f"{RECORDINGS_DIR}/{VERIFICATION_RECORDING}",
        ),
    ),
    Rule(
        "climatology",
        (DATA,),
        (CLIMATOLOGY_NAME, CLIMATOLOGY_DETAIL_NAME, f"{RECORDINGS_DIR}/{CLIMATOLOGY_RECORDING}"),
    ),
)
"""The stages of `run` and `nightly`, in the order they run."""
PLANNING = ("climatology",)
"""Stages of `run` that `nightly` leaves out: they read only the history, which a new day
does not change."""


def rule(name: str) -> Rule:
    """The rule of stage ``name``; KeyError if there is none."""
    for r in RULES:
        if r.name == name:
            return r
    raise KeyError(name)


def writer_of(name: str) -> str:
    """The stage that writes file ``name`` (a name under OUT); KeyError if none does."""
    for r in RULES:
        if name in r.writes:
            return r.name
    raise KeyError(name)


def order(rules: tuple[Rule, ...] = RULES) -> list[str]:
    """The stage names in run order; ValueError when a rule reads a file that no earlier
    rule writes (other than the input data) or two rules write the same file."""
    written: set[str] = set()
    names = []
    for r in rules:
        early = [f for f in r.reads if f not in written and f != DATA]
        if early:
            raise ValueError(f"stage {r.name} reads {early} before any stage writes them")
        again = written.intersection(r.writes)
        if again:
            raise ValueError(f"stage {r.name} writes {sorted(again)}, written before")
        written |= set(r.writes)
        names.append(r.name)
    return names


def downstream(names: set[str], rules: tuple[Rule, ...] = RULES) -> set[str]:
    """``names`` and every stage that reads, directly or not, what they write."""
    out = set(names)
    for r in rules:
        if r.name in out:
            continue
        upstream_writes = {f for u in rules if u.name in out for f in u.writes}
        if upstream_writes.intersection(r.reads):
            out.add(r.name)
    return out
