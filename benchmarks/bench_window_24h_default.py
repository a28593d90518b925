"""`python -m benchmarks window_24h_default`: 24 launch hours over the default history and
campaign (221 days x 24 h x 8 sources, about 42 000 ascents in build-db): build-db,
fit-stats, indices, optimize, climatology, each timed in its own process with its peak
memory; goal under 60 s and 1 GB. Baseline in the same run: the same stages with 12 hours
(half the work), on the same files (the 24-hour synthetic world, written once under
data/bench-window-24h)."""

from __future__ import annotations

import tempfile
from pathlib import Path

from benchmarks.common import ROOT, derived_config, report, timed_stage
from pipeline.config import load_config
from pipeline.report import Reporter
from pipeline.stages.synth import ensure_world

FOLDER = ROOT / "data" / "bench-window-24h"
STAGES = ("build-db", "fit-stats", "indices", "optimize", "climatology")
GOAL_S = 60.0


def main() -> None:
    full = derived_config(FOLDER, "window24.toml", {"launch_hours_utc": str(list(range(24)))})
    half = derived_config(
        FOLDER,
        "window12.toml",
        {"launch_hours_utc": str(list(range(0, 24, 2))), "synthetic": "false"},
    )
    ensure_world(load_config(full), Reporter(-1))
    with tempfile.TemporaryDirectory() as tmp:  # fresh outputs: build-db computes every day
        halves = [(s, *timed_stage(s, half, Path(tmp) / "half")) for s in STAGES]
        stages = [(s, *timed_stage(s, full, Path(tmp) / "full")) for s in STAGES]
    report("window_24h_default", GOAL_S, stages, halves)


if __name__ == "__main__":
    main()
