"""The command line: usage errors are one line and exit 2; every contract command exists."""

from __future__ import annotations

from pipeline.cli import build_parser
from pipeline.stages.registry import STAGES, load_stage
from tests.conftest import run_cli

CONTRACT = {
    "synth",
    "build-db",
    "fit-stats",
    "indices",
    "optimize",
    "decide",
    "record",
    "nightly",
    "run",
    "hotair",
    "inspect",
    "verify-sounding",
}


def test_every_contract_command_is_registered():
    assert CONTRACT <= set(STAGES)


def test_common_options_parse():
    args = build_parser().parse_args(
        ["optimize", "--config", "c.toml", "--day", "2007-01-20", "--out", "o", "-v"]
    )
    assert str(args.day) == "2007-01-20" and args.out == "o" and args.verbose == 1
    args = build_parser().parse_args(["hotair", "--config", "c.toml", "--schedule", "85,579"])
    assert args.schedule == [85.0, 579.0]


def test_usage_errors_exit_2_one_line():
    """Through ``python -m pipeline`` itself (the other exit-status tests fork the CLI)."""
    done = {}
    for argv in (["optimize", "--config", "c.toml", "--day", "20-01-2007"], ["launch"], []):
        done[tuple(argv)] = proc = run_cli(*argv)
        assert proc.returncode == 2, argv
        assert "Traceback" not in proc.stderr
    proc = done[("optimize", "--config", "c.toml", "--day", "20-01-2007")]
    assert "expected a date YYYY-MM-DD" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_every_registered_command_has_its_entry_point():
    """Each module of the registry imports and has the entry point the CLI calls."""
    for command in STAGES:
        module = load_stage(command)
        assert callable(module.run), command
    assert callable(load_stage("synth").ensure_world)
