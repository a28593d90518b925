"""The stage registry: command name -> (module, help) (DESIGN 4.1).

Every module has ``run(cfg, rep, **options) -> list[Path]``, except `inspect` and `hotair`,
which take file paths (see their modules). The CLI and `run`/`nightly` import from here.
"""

from __future__ import annotations

import importlib

STAGES: dict[str, tuple[str, str]] = {
    "synth": ("pipeline.stages.synth", "write the synthetic world where [data] points"),
    "build-db": ("pipeline.stages.build_db", "ascent trajectories of every source and day"),
    "fit-stats": ("pipeline.stages.fit_stats", "Gaussian statistics of the velocity errors"),
    "indices": ("pipeline.stages.indices", "reliability indices I1, I2 and thresholds"),
    "optimize": ("pipeline.stages.optimize", "optimal free lift per campaign day and lead"),
    "decide": ("pipeline.stages.decide", "launch decisions and the post-flight table"),
    "record": ("pipeline.stages.record", "rerun recordings of the results"),
    "nightly": ("pipeline.stages.nightly", "bring everything up to date for one day"),
    "run": ("pipeline.stages.run_all", "every stage, in order"),
    "verify-sounding": ("pipeline.stages.verify_sounding", "predictions against a real ascent"),
    "hotair": ("pipeline.hotair.command", "hot-air balloon optimal trajectory planner"),
    "inspect": ("pipeline.io.inspect", "what the readers make of each file"),
    "fetch": ("pipeline.fetch.command", "download what the config needs from public archives"),
    "view": ("pipeline.viewer", "open the recordings in rerun's viewer, or serve them (--web)"),
}


def load_stage(command: str):
    """The module of ``command``."""
    return importlib.import_module(STAGES[command][0])
