"""The `balloon-pipeline` command (DESIGN 4.1): parse, load the config, call a stage, report.

Exit codes: 0 success, 2 bad input or bad config (one line on stderr), 1 internal error.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from pipeline.errors import InputError
from pipeline.report import Reporter, route_library_output
from pipeline.stages.registry import STAGES


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's usage errors: one line, exit 2
        print(f"{self.prog}: {message}", file=sys.stderr)
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="balloon-pipeline",
        description="Launch decisions for stratospheric balloon campaigns from the statistics "
        "of wind-forecast error (Morani et al. 2009), and a hot-air balloon trajectory planner "
        "(Das et al. 2003).",
        epilog="Exit status: 0 success, 2 bad input or configuration (one line on stderr), "
        "1 internal error. `balloon-pipeline COMMAND -h` for a command's options.",
    )
    common = _Parser(add_help=False)
    common.add_argument("-v", "--verbose", action="count", default=0, help="more detail")
    common.add_argument("-q", "--quiet", action="store_true", help="only errors")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for stage in STAGES.values():
        p = sub.add_parser(stage.name, help=stage.help, parents=[common], description=stage.help)
        if stage.add_arguments:
            getattr(stage.load(), stage.add_arguments)(p)
        for option in stage.options:
            p.add_argument(*option.flags, **option.kwargs)
    return parser


def dispatch(args: argparse.Namespace, rep: Reporter) -> list[Path]:
    """Run one parsed command; return the paths it wrote."""
    stage = STAGES[args.command]
    module = stage.load()
    if stage.call is not None:
        return stage.call(module, args, rep)
    from pipeline.config import load_config

    cfg = load_config(args.config).with_out(args.out)
    cfg = cfg.with_scheduler(getattr(args, "scheduler", None))
    skip = {"config", "out", "scheduler"}
    options = {
        o.dest: getattr(args, o.dest)
        for o in stage.options
        if o.dest not in skip and getattr(args, o.dest, None) is not None
    }
    return module.run(cfg, rep, **options)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    rep = Reporter(-1 if args.quiet else args.verbose)
    route_library_output(rep.verbosity)
    t0 = time.monotonic()
    try:
        dispatch(args, rep)
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    rep.detail(f"{args.command}: done in {time.monotonic() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
