"""The key of trajectories.nc: which configuration shapes a trajectory (`build-db` cache).

``build_sha256`` hashes every field of the sections in KEY_SECTIONS, derived from the
dataclasses, except the fields listed in EXCLUDED_FIELDS (each with the reason); the other
sections are listed in EXCLUDED_SECTIONS. A field added to a key section is therefore in
the key unless someone excludes it on purpose, and tests/test_build_key.py fails when a new
section is neither in the key nor excluded.
"""

from __future__ import annotations

from pipeline.config import section_values, sha256_of

KEY_SECTIONS = ("site", "schedule", "balloon", "stats", "data", "synthetic")
EXCLUDED_SECTIONS = {
    "target": "the zone and band tag trajectories, they do not move them",
    "decision": "thresholds of the decisions",
    "output": "where results go",
    "compute": "where the work runs (same results)",
    "fetch": "where the input files come from (their paths are in [data])",
    "climatology": "the planning climatology's free-lift grid (it does not read the database)",
}
EXCLUDED_FIELDS = {
    "site.name": "a label",
    "schedule.history_start": "which days are built: days are kept or added one by one",
    "schedule.history_end": "which days are built",
    "schedule.campaign_start": "which days are built",
    "schedule.campaign_end": "which days are built",
    "schedule.season_months": "which days are built",
    "schedule.launch_hours_utc": "which launches are built (a day's datetime carries its hour)",
    "schedule.decision_lead_h": "when a decision is due",
    "balloon.free_lift_min": "optimize's free-lift grid (build-db flies the reference)",
    "balloon.free_lift_max": "optimize's free-lift grid",
    "balloon.free_lift_steps": "optimize's free-lift grid",
    "stats.delta": "accuracy of the indices",
    "stats.min_count": "when an index is defined",
    "stats.centre": "centre of P_good and the ellipses",
    "data.soundings": "where radiosondes are kept (verify-sounding, fetch)",
}
"""Fields of KEY_SECTIONS left out of the key, and why."""


def build_key_parts(cfg, scheme) -> dict:
    """The key's content: each key section's fields (paths of [data] resolved; [synthetic]
    only for a synthetic world), minus EXCLUDED_FIELDS, and the integration ``scheme``."""
    parts = {"scheme": scheme} | section_values(cfg, KEY_SECTIONS, EXCLUDED_FIELDS)
    parts["data"]["analysis"] = str(cfg.resolve(cfg.data.analysis))
    parts["data"]["forecast"] = str(cfg.resolve(cfg.data.forecast))
    if not cfg.data.synthetic:
        parts["synthetic"] = None
    return parts


def build_sha256(cfg, scheme) -> str:
    """Hash of :func:`build_key_parts` (sorted JSON)."""
    return sha256_of(build_key_parts(cfg, scheme))
