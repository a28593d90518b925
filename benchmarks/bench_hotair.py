"""Benchmark of the hot-air planner: the relaxation's linear algebra, the nonlinear model's
right-hand side and the whole `hotair` command (target under 2 s).

Baselines measured in the same run: the band-matrix Newton step against a dense one (201
points, where the dense 2412 x 2412 matrix still fits) and the condensed step against the
band one (1001 points, the Sec. V mesh); the RHS on one state as Python floats (the
time-stepping path) against the same formulas on a (1, 7) array (numpy ufuncs on scalars).
The command runs as a user runs it, in a fresh interpreter, imports included; the best of
REPEATS is reported (the machine is shared), with its CPU time.
"""

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pipeline.hotair.linear import build_linear_problem
from pipeline.hotair.linearise import ScaledParams
from pipeline.hotair.model import NonlinearModel
from pipeline.hotair.relaxation import solve_relaxation

ROOT = Path(__file__).resolve().parents[1]
EQ32 = ScaledParams(0.025350, 0.009433, -0.000803, 0.146690, -0.040604, 0.003785)
S0 = np.array([-2000.0, -3000.0, 13_000.0, 0.0, 250.0, 300.0, 40.0])
REPEATS = 3
TARGET_S = 2.0


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _problem(model, duration_s):
    return build_linear_problem(
        model,
        EQ32,
        S0,
        (0, 0, 13_000),
        duration_s=duration_s,
        mesh_step_s=1.0,
        fuel_weight=1e-7,
        max_vertical_speed_m_s=4.0,
    )


def _rhs_us(model, state, calls=3000) -> float:
    t0 = time.perf_counter()
    for _ in range(calls):
        model.rhs(state, 1.0)
    return (time.perf_counter() - t0) / calls * 1e6


def _command() -> tuple[float, float]:
    """Best wall time [s] of `balloon-pipeline hotair` in a fresh interpreter, and its CPU time."""
    best = (np.inf, np.inf)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    for _ in range(REPEATS):
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [sys.executable, "-m", "pipeline", "hotair", "-q"]
            cmd += ["--config", str(ROOT / "configs" / "das2003.toml"), "--out", tmp]
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, env=env)
            wall = time.perf_counter() - t0
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        best = min(best, (wall, cpu))
    return best


def main() -> None:
    model = NonlinearModel()
    small = _problem(model, 200.0)
    banded = _timed(lambda: solve_relaxation(small, linear_solver="banded"))
    dense = _timed(lambda: solve_relaxation(small, linear_solver="dense"))
    print(
        f"bench hotair_relaxation_201: {banded:.3f} s banded "
        f"(x{dense / banded:.1f} vs dense Newton {dense:.3f} s)"
    )
    full = _problem(model, 1000.0)
    band_full = _timed(lambda: solve_relaxation(full, linear_solver="banded"))
    condensed = _timed(lambda: solve_relaxation(full))
    print(
        f"bench hotair_relaxation_1001: {condensed:.3f} s condensed "
        f"(x{band_full / condensed:.1f} vs banded LU {band_full:.3f} s)"
    )
    on_floats = _rhs_us(model, S0)
    on_arrays = _rhs_us(model, S0[None, :])
    print(
        f"bench hotair_rhs_per_call: {on_floats:.1f} us on floats "
        f"(x{on_arrays / on_floats:.1f} vs the same on a (1, 7) array, {on_arrays:.1f} us)"
    )
    wall, cpu = _command()
    print(
        f"bench hotair_command: {wall:.2f} s wall, {cpu:.2f} s CPU, imports included "
        f"(x{TARGET_S / wall:.2f} vs the {TARGET_S:.0f} s target; best of {REPEATS})"
    )


if __name__ == "__main__":
    main()
