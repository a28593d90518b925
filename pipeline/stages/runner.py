"""Running the stage graph: the steps of `run` and `nightly` in the order of
:data:`pipeline.graph.RULES`, and ``run --dry-run``'s view of what is up to date."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pipeline.errors import InputError
from pipeline.graph import DATA, RULES, Rule, downstream
from pipeline.io.inputs import input_paths
from pipeline.stages.registry import DAY, STAGES, load_stage


@dataclass(frozen=True)
class Step:
    """One step of a run: its name, the CLI command whose module it calls, and the call."""

    name: str
    command: str
    call: Callable


def graph_steps(day=None) -> list[Step]:
    """The stages of the graph in order: synth writes the world only when it is absent;
    with ``day``, the stages that take ``--day`` work on that day only (the nightly job)."""
    steps = []
    for r in RULES:
        if r.name == "synth":
            steps.append(Step(r.name, r.name, lambda m, cfg, rep: m.ensure_world(cfg, rep)))
            continue
        one = {"day": day} if day is not None and DAY in STAGES[r.name].options else {}
        steps.append(Step(r.name, r.name, lambda m, cfg, rep, one=one: m.run(cfg, rep, **one)))
    return steps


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
        t0 = time.monotonic()
        step.call(module, cfg, rep)
        timings[step.name] = round(time.monotonic() - t0, 3)
    return timings


def _files(cfg, names: tuple[str, ...]) -> list[Path]:
    """The paths of graph file names: OUT/name, or the input data for DATA."""
    paths: list[Path] = []
    for name in names:
        if name == DATA:
            try:
                analysis, forecast = input_paths(cfg)
            except InputError:
                continue
            paths += [*analysis, *forecast]
        else:
            paths.append(cfg.out_dir / name)
    return paths


def _own_status(cfg, r: Rule) -> str:
    """Why stage ``r`` would run by its own files ("" when they are up to date)."""
    if r.name == "synth":
        if not cfg.data.synthetic:
            return ""
        return "" if load_stage("synth").world_present(cfg) else "the synthetic world is absent"
    outputs = _files(cfg, r.writes)
    missing = [p.name for p in outputs if not p.exists()]
    if missing or not outputs:
        return f"{', '.join(missing) or 'outputs'} missing"
    inputs = [p for p in _files(cfg, r.reads) if p.exists()] + [cfg.path]
    newest = max(inputs, key=lambda p: p.stat().st_mtime)
    oldest = min(outputs, key=lambda p: p.stat().st_mtime)
    if newest.stat().st_mtime > oldest.stat().st_mtime:
        return f"{newest.name} is newer than {oldest.name}"
    return ""


def graph_status(cfg) -> list[tuple[Rule, str]]:
    """Each stage of the graph with why it would run ("" when up to date), as make does:
    a stage runs when an output is missing or older than an input (the config included),
    and so does everything downstream of a stage that runs."""
    own = {r.name: _own_status(cfg, r) for r in RULES}
    runs = downstream({name for name, why in own.items() if why})
    out = []
    for r in RULES:
        why = own[r.name] or ("upstream stage runs" if r.name in runs and r.name != "synth" else "")
        out.append((r, why))
    return out


def dry_run_text(cfg) -> str:
    """The graph as ``run --dry-run`` prints it: stage, reads, writes, status."""
    status = graph_status(cfg)
    rows = [("stage", "reads", "writes", "status")]
    for r, why in status:
        rows.append(
            (
                r.name,
                ", ".join(r.reads) or "-",
                ", ".join(r.writes),
                f"would run: {why}" if why else "up to date",
            )
        )
    widths = [max(len(row[i]) for row in rows) for i in range(3)]
    lines = [f"run --dry-run: {cfg.path} -> {cfg.out_dir}"]
    for row in rows:
        lines.append(
            "  " + "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=False)) + "  " + row[3]
        )
    n = sum(1 for _, why in status if why)
    lines.append(f"{n} of {len(RULES)} stage(s) would run; nothing was changed")
    return "\n".join(lines)
