"""What the benchmarks share: configs derived from the default, stages timed in their own
process with their CPU time and peak memory (ru_maxrss)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_CONFIG = ROOT / "configs" / "default.toml"
MAX_PEAK_MB = 1024.0
_MAXRSS_OF_CHILD = (
    "import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True); "
    "u = resource.getrusage(resource.RUSAGE_CHILDREN); "
    "print(u.ru_utime + u.ru_stime, u.ru_maxrss)"
)
"""Run a command and print its CPU time [s] and ru_maxrss [KiB]. A process started straight
from the benchmark would count the benchmark's memory too: Linux keeps the peak of the
memory it had before exec."""


def replace_keys(text: str, keys: dict[str, str], where: Path = DEFAULT_CONFIG) -> str:
    """``text`` of a config with the ``key = value`` line of each key replaced; AssertionError
    naming ``where`` for a key it has no line of."""
    for key, value in keys.items():
        text, n = re.subn(rf"^{key} = .*$", f"{key} = {value}", text, count=1, flags=re.M)
        assert n == 1, f"{where}: no {key} line"
    return text


def derived_config(folder: Path, name: str, keys: dict[str, str], extra: str = "") -> Path:
    """``folder/name``: configs/default.toml with the ``key = value`` lines of ``keys``
    replaced (or added under [schedule]), data globs and output resolved under ``folder``."""
    text = DEFAULT_CONFIG.read_text()
    keys = {
        "analysis": f'"{folder / "data" / "analysis_*.nc"}"',
        "forecast": f'"{folder / "data" / "forecast_*.nc"}"',
        "dir": f'"{folder / ("out-" + Path(name).stem)}"',
        **keys,
    }
    for key, value in keys.items():
        text, n = re.subn(rf"^{key} = .*$", f"{key} = {value}", text, count=1, flags=re.M)
        if n == 0:
            text = text.replace("[schedule]\n", f"[schedule]\n{key} = {value}\n", 1)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    text += extra
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
    return path


def timed_stage(stage: str, config: Path, out: Path | None = None) -> tuple[float, float, float]:
    """(wall time [s], CPU time [s], peak memory [MB]) of ``balloon-pipeline STAGE --config
    C [--out OUT]`` in a fresh process (the CPU time tells the work apart from other jobs'
    load)."""
    cmd = [sys.executable, "-m", "pipeline", stage, "-q", "--config", str(config)]
    cmd += [] if out is None else ["--out", str(out)]
    t0 = time.perf_counter()
    res = subprocess.run(
        [sys.executable, "-c", _MAXRSS_OF_CHILD, *cmd],
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        capture_output=True,
        text=True,
        check=True,
    )
    cpu_s, rss_kib = res.stdout.split()[-2:]
    return time.perf_counter() - t0, float(cpu_s), int(rss_kib) / 1024.0


def report(name: str, goal_s: float, stages: list, half: list) -> None:
    """Print the stage lines (wall, CPU, peak), the total against the goal and the ratios
    against half the work (wall and CPU)."""
    total, cpu = (sum(s[i] for s in stages) for i in (1, 2))
    half_wall, half_cpu = (sum(s[i] for s in half) for i in (1, 2))
    peak = max(s[3] for s in stages)
    for stage, wall_s, cpu_s, mb in stages:
        print(f"  {stage:<12} {wall_s:7.1f} s wall {cpu_s:7.1f} s CPU  peak {mb:6.0f} MB")
    print(
        f"{name}: {total:.1f} s wall, {cpu:.1f} s CPU (goal < {goal_s:.0f} s: "
        f"{'met' if total < goal_s else 'NOT met'}), peak {peak:.0f} MB (goal < "
        f"{MAX_PEAK_MB:.0f}: {'met' if peak < MAX_PEAK_MB else 'NOT met'}); half the work "
        f"{half_wall:.1f} s wall, {half_cpu:.1f} s CPU, ratio {total / half_wall:.2f} wall, "
        f"{cpu / half_cpu:.2f} CPU (linear: 2.00)"
    )
