"""`fetch`: download what the config needs from the public archives (DESIGN 4.5, 4.6); the
procedure is :func:`pipeline.fetch.session.fetch_needs`."""

from __future__ import annotations

from pathlib import Path

from pipeline.fetch.session import fetch_needs


def run(cfg, rep, **options) -> list[Path]:
    """Plan, then (unless ``dry_run``) download what is missing; the written paths."""
    return fetch_needs(cfg, rep, **options)
