"""The CLI in processes of its own, for the tests whose point is the process (kill -9, the
output lock, exit codes), without an interpreter start and its imports for each.

``python -m tests.paused_cli STEP ARGS...``: the CLI with ARGS, sleeping (until killed)
as the graph step STEP starts, after saying "paused at STEP" on stderr.

:class:`CliProcess` is the same command in a process forked from a multiprocessing
forkserver that imported the pipeline once (per pytest worker): a real process with its
own pid, lock and exit status (2 for bad input, 1 and a traceback for a crash, -9 when
killed), started in a few milliseconds. Its stdout and stderr go to files the test reads.
The kill-point tests use :func:`pause_at` in these processes; production code carries no
such hook.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import time
from pathlib import Path

from pipeline import cli
from pipeline.stages import runner
from pipeline.stages.registry import STAGES

ROOT = Path(__file__).resolve().parents[1]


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


# ----------------------------------------------------------------------------- forked CLI


def _preload() -> list[str]:
    """The modules the forkserver imports once: this one, every command's module and the
    libraries they import when called."""
    lazy = ["netCDF4", "matplotlib.pyplot"]
    return [__name__, *(stage.module for stage in STAGES.values()), *lazy]


_CONTEXT = multiprocessing.get_context("forkserver")
_CONTEXT.set_forkserver_preload(_preload())


def _child(args: list[str], pause: str | None, env: dict, cwd: str, log: str) -> None:
    """The process body: stdout and stderr to ``log``.out/.err, then the CLI's exit status."""
    for fd, suffix in ((1, "out"), (2, "err")):
        target = os.open(f"{log}.{suffix}", os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(target, fd)
        os.close(target)
    os.environ.clear()
    os.environ.update(env)
    os.chdir(cwd)
    if pause is not None:
        pause_at(pause)
    sys.exit(cli.main(args))


class CliProcess:
    """``balloon-pipeline ARGS`` in a forked process (see the module docstring): ``pid``,
    ``kill()``, ``wait()`` (the exit status), ``stdout``/``stderr`` so far, and
    ``wait_for(text)`` on stderr."""

    _count = 0

    def __init__(
        self,
        *args: str,
        log_dir: Path,
        pause: str | None = None,
        env: dict | None = None,
        cwd: Path = ROOT,
    ):
        CliProcess._count += 1
        log_dir.mkdir(parents=True, exist_ok=True)
        self.log = log_dir / f"cli-{os.getpid()}-{CliProcess._count}"
        self.args = list(args)
        self.proc = _CONTEXT.Process(
            target=_child,
            args=(self.args, pause, {**os.environ, **(env or {})}, str(cwd), str(self.log)),
            daemon=True,
        )
        self.proc.start()

    @property
    def pid(self) -> int:
        return self.proc.pid

    def _read(self, suffix: str) -> str:
        path = Path(f"{self.log}.{suffix}")
        return path.read_text() if path.exists() else ""

    @property
    def stdout(self) -> str:
        return self._read("out")

    @property
    def stderr(self) -> str:
        return self._read("err")

    def wait_for(self, text: str, timeout: float = 600) -> bool:
        """Wait until ``text`` is on stderr (True) or the process ended without it (False)."""
        deadline = time.monotonic() + timeout
        while text not in self.stderr:
            if not self.proc.is_alive():
                return text in self.stderr
            if time.monotonic() > deadline:
                raise TimeoutError(f"{self.args}: no {text!r} on stderr in {timeout:g} s")
            time.sleep(0.02)
        return True

    def kill(self) -> None:
        """SIGKILL (kill -9)."""
        self.proc.kill()

    def wait(self, timeout: float = 600) -> int:
        """The exit status (negative: the signal that ended it)."""
        self.proc.join(timeout)
        if self.proc.exitcode is None:
            self.proc.kill()
            self.proc.join()
            raise TimeoutError(f"{self.args}: still running after {timeout:g} s")
        return self.proc.exitcode


if __name__ == "__main__":
    pause_at(sys.argv[1])
    sys.exit(cli.main(sys.argv[2:]))
