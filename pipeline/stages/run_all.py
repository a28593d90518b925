"""`run`: every stage of the graph in order on one config (DESIGN 2), then a summary of what
was written; ``--dry-run`` prints the graph and what would run (:mod:`pipeline.stages.runner`).

The synthetic world is written first when the config asks for it and its files are absent.
Each stage's wall time goes into ``manifest.json`` (entry ``run``: ``stage_timings_s``) with
the days the stages skipped; no other output carries a timing.
"""

from __future__ import annotations

import time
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
from pipeline.stages.runner import dry_run_text, graph_steps, run_steps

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


def run(cfg, rep, dry_run: bool = False, **options) -> list[Path]:
    """Every stage of the graph in order; stage timings and skipped days into manifest.json.
    ``dry_run``: print the graph with what is up to date and what would run, change nothing."""
    if dry_run:
        rep.result(dry_run_text(cfg))
        return []
    t0 = time.monotonic()
    out = cfg.out_dir
    timings = run_steps(cfg, rep, graph_steps(), "run")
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
