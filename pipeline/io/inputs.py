"""The gridded inputs of a config: the files its ``[data]`` globs match."""

from __future__ import annotations

from pathlib import Path

from pipeline.io.readers import expand_paths


def analysis_paths(cfg) -> tuple[Path, ...]:
    """The analysis files the config's ``[data] analysis`` glob matches (DataError if none)."""
    return tuple(expand_paths(str(cfg.resolve(cfg.data.analysis))))


def input_paths(cfg) -> tuple[tuple[Path, ...], tuple[Path, ...]]:
    """The analysis and forecast files the config's ``[data]`` globs match (DataError if none)."""
    return analysis_paths(cfg), tuple(expand_paths(str(cfg.resolve(cfg.data.forecast))))
