"""The commands (DESIGN 4.1): one table of stages with their modules, help and options.

The CLI builds its parser and calls from this table; `run` and `nightly` run the stages of
:data:`pipeline.graph.RULES` through it. A config stage's module has ``run(cfg, rep,
**options) -> list[Path]``; the others (``inspect``, ``hotair``, ``view``) declare their own
call. Modules are imported when their command runs, so no stage imports another.
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any


def parse_day(text: str) -> dt.date:
    """A ``--day`` value, YYYY-MM-DD."""
    try:
        return dt.date.fromisoformat(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a date YYYY-MM-DD, got {text!r}") from None


def parse_schedule(text: str) -> list[float]:
    """A ``--schedule`` value: comma-separated burner toggle times. [s]"""
    try:
        return [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated seconds like 85,579,626,656, got {text!r}"
        ) from None


def parse_list(text: str) -> tuple[str, ...]:
    """A comma-separated list, e.g. ``--what analysis,forecast``."""
    return tuple(w.strip() for w in text.split(",") if w.strip())


@dataclass(frozen=True)
class Option:
    """One command-line option: argparse's flags and keywords."""

    flags: tuple[str, ...]
    kwargs: dict[str, Any] = field(default_factory=dict)

    @property
    def dest(self) -> str:
        """The keyword the option reaches ``run`` as."""
        return self.kwargs.get("dest") or self.flags[-1].lstrip("-").replace("-", "_")


CONFIG = Option(("--config",), {"required": True, "help": "TOML configuration file"})
OUT = Option(("--out",), {"help": "output folder (overrides [output] dir)"})
DAY = Option(("--day",), {"type": parse_day, "help": "one launch day, YYYY-MM-DD"})
SCHEDULER = Option(("--scheduler",), {"help": 'dask scheduler: "in-process" or tcp://HOST:PORT'})
DRY_RUN = Option(("--dry-run",), {"action": "store_true", "help": "print the plan, change nothing"})


@dataclass(frozen=True)
class Stage:
    """A command: its module, one line of help, its options beyond -v/-q, and how it is
    called (None: load the config, then ``module.run(cfg, rep, **options)``)."""

    name: str
    module: str
    help: str
    options: tuple[Option, ...] = (CONFIG, OUT)
    call: Callable[[ModuleType, argparse.Namespace, Any], list[Path]] | None = None
    add_arguments: str | None = None
    """The name of a function of the module that adds the options itself (``view``)."""

    def load(self) -> ModuleType:
        """The stage's module."""
        return importlib.import_module(self.module)


STAGE_LIST: tuple[Stage, ...] = (
    Stage("synth", "pipeline.stages.synth", "write the synthetic world where [data] points"),
    Stage(
        "build-db",
        "pipeline.stages.build_db",
        "ascent trajectories of every source and day",
        (CONFIG, OUT, SCHEDULER),
    ),
    Stage("fit-stats", "pipeline.stages.fit_stats", "Gaussian statistics of the velocity errors"),
    Stage("indices", "pipeline.stages.indices", "reliability indices I1, I2 and thresholds"),
    Stage(
        "optimize",
        "pipeline.stages.optimize",
        "optimal free lift per campaign day and lead",
        (CONFIG, OUT, DAY, SCHEDULER),
    ),
    Stage("decide", "pipeline.stages.decide", "launch decisions and the post-flight table"),
    Stage(
        "record", "pipeline.stages.record", "rerun recordings of the results", (CONFIG, OUT, DAY)
    ),
    Stage(
        "verify-decisions",
        "pipeline.stages.verify_decisions",
        "scores of the decisions in and out of sample, with intervals; report.html",
    ),
    Stage(
        "climatology",
        "pipeline.stages.climatology",
        "success per month and launch hour of the history's actual trajectories",
        (CONFIG, OUT, SCHEDULER),
    ),
    Stage(
        "nightly",
        "pipeline.stages.nightly",
        "bring everything up to date for one day",
        (
            CONFIG,
            OUT,
            Option(("--fetch",), {"action": "store_true", "help": "fetch the usable runs first"}),
            DAY,
            SCHEDULER,
        ),
    ),
    Stage(
        "run",
        "pipeline.stages.run_all",
        "every stage, in order (--dry-run: what is up to date and what would run)",
        (
            CONFIG,
            OUT,
            SCHEDULER,
            Option(
                ("--dry-run",),
                {"action": "store_true", "help": "print the stage graph and what would run"},
            ),
        ),
    ),
    Stage(
        "verify-sounding",
        "pipeline.stages.verify_sounding",
        "predictions against a real ascent",
        (
            CONFIG,
            OUT,
            Option(
                ("--sounding",), {"help": "radiosonde file or glob (default: [data] soundings)"}
            ),
            Option(
                ("--wind",),
                {
                    "choices": ("analysis", "forecast", "sounding"),
                    "default": "forecast",
                    "help": "wind source of the prediction",
                },
            ),
            Option(
                ("--lead",), {"type": int, "help": "forecast lead in hours (with --wind forecast)"}
            ),
        ),
    ),
    Stage(
        "hotair",
        "pipeline.hotair.command",
        "hot-air balloon optimal trajectory planner",
        (
            CONFIG,
            OUT,
            Option(
                ("--schedule",),
                {
                    "type": parse_schedule,
                    "help": "fly this burner schedule (on/off toggles, s) instead of planning",
                },
            ),
        ),
        call=lambda m, args, rep: m.run(args.config, rep, out=args.out, schedule=args.schedule),
    ),
    Stage(
        "inspect",
        "pipeline.io.inspect",
        "what the readers make of each file",
        (
            Option(("files",), {"nargs": "+", "help": "netCDF, GRIB or sounding files"}),
            Option(("--config",), {"help": "check that each file's region holds this launch base"}),
        ),
        call=lambda m, args, rep: m.run(args.files, rep, config_path=args.config),
    ),
    Stage(
        "fetch",
        "pipeline.stages.fetch",
        "download what the config needs from public archives",
        (
            CONFIG,
            OUT,
            Option(
                ("--what",),
                {
                    "type": parse_list,
                    "help": "some of analysis,forecast,soundings (default: those [fetch] names)",
                },
            ),
            DRY_RUN,
            Option(
                ("--json",),
                {"dest": "json_plan", "action": "store_true", "help": "with --dry-run: as JSON"},
            ),
            Option(
                ("--jobs",), {"type": int, "default": 4, "help": "parallel downloads (default 4)"}
            ),
            DAY,
        ),
    ),
    Stage(
        "view",
        "pipeline.viewer",
        "open the recordings in rerun's viewer, or serve them (--web)",
        (),
        call=lambda m, args, rep: m.from_args(args, rep),
        add_arguments="add_arguments",
    ),
)
STAGES: dict[str, Stage] = {s.name: s for s in STAGE_LIST}


def load_stage(command: str) -> ModuleType:
    """The module of ``command``."""
    return STAGES[command].load()
