"""`run`: every stage in order on one config (DESIGN 2), then a summary of what was written.

The synthetic world is written first when the config asks for it and its files are absent.
Each stage's wall time goes into ``manifest.json`` (entry ``run``: ``stage_timings_s``) with
the days the stages skipped; no other output carries a timing.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pipeline.io.manifest import read_manifest, update_manifest
from pipeline.outputs import (
    CAMPAIGN_NAME,
    DECISIONS_NAME,
    ERROR_STATS_NAME,
    INDICES_NAME,
    OPTIMIZE_NAME,
    RECORDINGS_DIR,
    THRESHOLDS_NAME,
    TRAJECTORIES_NAME,
)
from pipeline.stages.registry import load_stage

PAUSE_ENV = "BALLOON_PIPELINE_PAUSE_AT"
"""Test hook: ``run``/``nightly`` stop (sleep until killed) as the named step starts."""
OUTPUT_NAMES = (
    TRAJECTORIES_NAME,
    ERROR_STATS_NAME,
    INDICES_NAME,
    THRESHOLDS_NAME,
    DECISIONS_NAME,
    OPTIMIZE_NAME,
    CAMPAIGN_NAME,
)
VIEW_HINT = "make view   (or: .venv/bin/rerun {recordings}/*.rrd, with `rerun analytics disable`)"


@dataclass(frozen=True)
class Step:
    """One step of a run: its name, the CLI command whose module it calls, and the call."""

    name: str
    command: str
    call: Callable


def standard_steps(day=None) -> list[Step]:
    """synth (if needed), build-db, fit-stats, indices, optimize, decide, record.

    With ``day``, optimize and record work on that day only (the nightly job).
    """
    one = {} if day is None else {"day": day}
    return [
        Step("synth", "synth", lambda m, cfg, rep: m.ensure_world(cfg, rep)),
        Step("build-db", "build-db", lambda m, cfg, rep: m.run(cfg, rep)),
        Step("fit-stats", "fit-stats", lambda m, cfg, rep: m.run(cfg, rep)),
        Step("indices", "indices", lambda m, cfg, rep: m.run(cfg, rep)),
        Step("optimize", "optimize", lambda m, cfg, rep: m.run(cfg, rep, **one)),
        Step("decide", "decide", lambda m, cfg, rep: m.run(cfg, rep)),
        Step("record", "record", lambda m, cfg, rep: m.run(cfg, rep, **one)),
    ]


def pause_if_asked(name: str, rep) -> None:
    """The kill-point hook of the tests: sleep forever when PAUSE_ENV names this step."""
    if os.environ.get(PAUSE_ENV) == name:
        rep.info(f"paused at {name} ({PAUSE_ENV}); pid {os.getpid()}")
        sys.stderr.flush()
        while True:
            time.sleep(3600)


def run_steps(
    cfg, rep, steps: list[Step], what: str, first: int = 1, total: int | None = None
) -> dict[str, float]:
    """Run ``steps`` in order, announcing each as step ``first``... of ``total``; return the
    wall time of each. [s]"""
    modules = [load_stage(step.command) for step in steps]
    timings = {}
    total = len(steps) if total is None else total
    for i, (step, module) in enumerate(zip(steps, modules, strict=True), first):
        rep.info(f"{what} [{i}/{total}] {step.name}")
        pause_if_asked(step.name, rep)
        t0 = time.monotonic()
        step.call(module, cfg, rep)
        timings[step.name] = round(time.monotonic() - t0, 3)
    return timings


def skipped_items(out_dir: Path) -> dict[str, dict]:
    """The skipped days each stage recorded in the manifest."""
    stages = read_manifest(out_dir).get("stages", {})
    return {
        name: entry["skipped"] for name, entry in sorted(stages.items()) if entry.get("skipped")
    }


def outputs_summary(out_dir: Path) -> list[str]:
    """Lines naming each output present under ``out_dir`` with its size."""
    lines = []
    for name in OUTPUT_NAMES:
        p = out_dir / name
        if p.exists():
            lines.append(f"  {p}  ({p.stat().st_size / 1e3:.0f} kB)")
    rec = sorted((out_dir / RECORDINGS_DIR).glob("*.rrd"))
    if rec:
        size = sum(p.stat().st_size for p in rec)
        lines.append(f"  {out_dir / 'recordings'}/  ({len(rec)} recordings, {size / 1e6:.1f} MB)")
    lines.append(f"  {out_dir / 'manifest.json'}  (inputs, versions, stage timings, skipped)")
    return lines


def run(cfg, rep, **options) -> list[Path]:
    """Every stage in order; stage timings and skipped days into manifest.json."""
    t0 = time.monotonic()
    out = cfg.out_dir
    timings = run_steps(cfg, rep, standard_steps(), "run")
    skipped = skipped_items(out)
    update_manifest(
        cfg,
        "run",
        timing_s=time.monotonic() - t0,
        extra={"stage_timings_s": timings, "skipped_by_stage": skipped},
    )
    lines = [
        f"run: done in {time.monotonic() - t0:.1f} s "
        f"({', '.join(f'{k} {v:.1f} s' for k, v in timings.items())})",
        "outputs:",
        *outputs_summary(out),
    ]
    for stage, days in skipped.items():
        lines.append(
            f"skipped by {stage}: {len(days)} day(s), e.g. "
            f"{next(iter(days.items()))[0]}: {next(iter(days.items()))[1]}"
        )
    lines.append("open the recordings: " + VIEW_HINT.format(recordings=out / RECORDINGS_DIR))
    rep.result("\n".join(lines))
    return [out / name for name in OUTPUT_NAMES if (out / name).exists()] + sorted(
        (out / "recordings").glob("*.rrd")
    )
