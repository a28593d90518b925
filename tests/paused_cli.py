"""``python -m tests.paused_cli STEP ARGS...``: the CLI with ARGS, sleeping (until killed)
as the graph step STEP starts, after saying "paused at STEP" on stderr. The kill-point
tests use it; production code carries no such hook."""

from __future__ import annotations

import os
import sys
import time

from pipeline import cli
from pipeline.stages import runner


def pause_at(step: str) -> None:
    """Make :func:`pipeline.stages.runner.run_steps` sleep as ``step`` starts."""
    run_steps = runner.run_steps

    def paused(cfg, rep, steps, what, first=1, total=None):
        for i, s in enumerate(steps):
            if s.name == step:
                run_steps(cfg, rep, steps[:i], what, first, total)
                print(f"paused at {step}; pid {os.getpid()}", file=sys.stderr, flush=True)
                while True:
                    time.sleep(3600)
        return run_steps(cfg, rep, steps, what, first, total)

    runner.run_steps = paused
    for module in ("pipeline.stages.nightly", "pipeline.stages.run_all"):
        __import__(module)
        sys.modules[module].run_steps = paused


if __name__ == "__main__":
    pause_at(sys.argv[1])
    sys.exit(cli.main(sys.argv[2:]))
