"""`make bench` (alone: `python -m benchmarks long_history`): the stages at the scale of a real
history, 18 winters x 90 days (issue 19), against the default world's 2 winters measured in
the same run.

World: configs/default.toml with the history moved back to the winters 1988/89-2005/06
(December-February, 1624 days) and the same campaign, 8 sources (sounding, 6 leads, actual);
written once under data/bench-18-winters (the time of `synth` is printed when it runs).
Each of build-db, fit-stats, indices and optimize runs in its own process on both worlds:
wall time and peak memory (ru_maxrss). Goal: under 2 minutes and 1 GB in all, memory flat in
days. Then the Hoeffding accuracy of each lead's threshold (thresholds.csv), which the longer
history buys.
"""

from __future__ import annotations

import csv
import tempfile
import time
from pathlib import Path

from benchmarks.bench_build_db import CONFIG, ROOT, _line
from benchmarks.common import replace_keys, timed_stage
from pipeline.config import load_config
from pipeline.days import history_days
from pipeline.report import Reporter

WORLD_DIR = ROOT / "data" / "bench-18-winters"
FIRST_WINTER = 1988
"""December of the first history winter; the default history ends in February 2006."""
STAGES = ("build-db", "fit-stats", "indices", "optimize")
MAX_TOTAL_S = 120.0
MAX_PEAK_MB = 1024.0


def long_history_config() -> Path:
    """configs/default.toml with 18 winters of history and its own synthetic world."""
    text = replace_keys(
        CONFIG.read_text(),
        {
            "history_start": f"{FIRST_WINTER}-12-01",
            "analysis": '"analysis_*.nc"',
            "forecast": '"forecast_*.nc"',
        },
    )
    WORLD_DIR.mkdir(parents=True, exist_ok=True)
    path = WORLD_DIR / "config.toml"
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
    return path


def accuracies(out: Path) -> dict[int, float]:
    """Lead [h] -> the Hoeffding accuracy of its threshold I1 (thresholds.csv)."""
    with (out / "thresholds.csv").open() as fh:
        return {int(row["lead_h"]): float(row["accuracy"]) for row in csv.DictReader(fh)}


def stages_on(config: Path, out: Path) -> dict[str, tuple[float, float]]:
    """(wall [s], peak memory [MB]) of each stage in a fresh process."""
    timed = {stage: timed_stage(stage, config, out) for stage in STAGES}
    return {stage: (wall_s, mb) for stage, (wall_s, _, mb) in timed.items()}


def main() -> None:
    from pipeline.stages.synth import ensure_world

    default = load_config(CONFIG)
    ensure_world(default, Reporter(-1))
    long = load_config(long_history_config())
    t0 = time.perf_counter()
    wrote = ensure_world(long, Reporter(-1))
    if wrote:
        _line(
            "long_history_synth", f"{time.perf_counter() - t0:.0f} s to write the 18-winter world"
        )
    n_short, n_long = history_days(default).size, history_days(long).size
    with tempfile.TemporaryDirectory() as tmp:
        short_out, long_out = Path(tmp) / "short", Path(tmp) / "long"
        base = stages_on(CONFIG, short_out)
        got = stages_on(long.path, long_out)
        acc_short, acc_long = accuracies(short_out), accuracies(long_out)
    for stage in STAGES:
        (s_t, s_m), (l_t, l_m) = base[stage], got[stage]
        _line(
            f"long_history_{stage.replace('-', '_')}",
            f"{l_t:.1f} s, {l_m:.0f} MB peak for {n_long} history days "
            f"(x{l_t / s_t:.1f} time, x{l_m / s_m:.2f} memory vs {n_short} days: {s_t:.1f} s, "
            f"{s_m:.0f} MB)",
        )
    total = sum(t for t, _ in got.values())
    peak = max(m for _, m in got.values())
    base_total = sum(t for t, _ in base.values())
    base_peak = max(m for _, m in base.values())
    met = "met" if total < MAX_TOTAL_S and peak < MAX_PEAK_MB else "MISSED"
    _line(
        "long_history_total",
        f"{total:.1f} s, {peak:.0f} MB peak for 18 winters x 8 sources (goal {MAX_TOTAL_S:.0f} s, "
        f"{MAX_PEAK_MB:.0f} MB: {met}); x{total / base_total:.1f} time, "
        f"x{peak / base_peak:.2f} memory for x{n_long / n_short:.1f} days",
    )
    _line(
        "long_history_hoeffding",
        "+- accuracy of the threshold I1 per lead, 18 vs 2 winters: "
        + ", ".join(
            f"{lead} h {acc:.3f} vs {acc_short.get(lead, float('nan')):.3f}"
            for lead, acc in acc_long.items()
        ),
    )


if __name__ == "__main__":
    main()
