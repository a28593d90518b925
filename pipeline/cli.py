"""The `balloon-pipeline` command (DESIGN 4.1): parse, load the config, call a stage, report.

Exit codes: 0 success, 2 bad input or bad config (one line on stderr), 1 internal error.
"""

from __future__ import annotations

import argparse
import datetime as dt
import sys
import time
from pathlib import Path

from pipeline.errors import InputError
from pipeline.report import Reporter, route_library_output
from pipeline.stages.registry import STAGES, load_stage


def _day(text: str) -> dt.date:
    try:
        return dt.date.fromisoformat(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a date YYYY-MM-DD, got {text!r}") from None


def _schedule(text: str) -> list[float]:
    try:
        return [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated seconds like 85,579,626,656, got {text!r}"
        ) from None


def _what(text: str) -> tuple[str, ...]:
    return tuple(w.strip() for w in text.split(",") if w.strip())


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
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("-v", "--verbose", action="count", default=0, help="more detail")
    common.add_argument("-q", "--quiet", action="store_true", help="only errors")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, (_module, help_text) in STAGES.items():
        p = sub.add_parser(name, help=help_text, parents=[common], description=help_text)
        if name == "inspect":
            p.add_argument("files", nargs="+", help="netCDF, GRIB or sounding files")
            p.add_argument("--config", help="check that each file's region holds this launch base")
            continue
        if name == "view":  # its options live with it
            load_stage(name).add_arguments(p)
            continue
        p.add_argument("--config", required=True, help="TOML configuration file")
        p.add_argument("--out", help="output folder (overrides [output] dir)")
        if name == "fetch":  # fetch (DESIGN 4.5)
            p.add_argument(
                "--what",
                type=_what,
                help="some of analysis,forecast,soundings (default: those [fetch] names)",
            )
            p.add_argument("--dry-run", action="store_true", help="print the plan, change nothing")
            p.add_argument(
                "--json", dest="json_plan", action="store_true", help="with --dry-run: as JSON"
            )
            p.add_argument("--jobs", type=int, default=4, help="parallel downloads (default 4)")
        if name == "nightly":
            p.add_argument("--fetch", action="store_true", help="fetch the usable runs first")
        if name in ("optimize", "record", "nightly", "fetch"):
            p.add_argument("--day", type=_day, help="one launch day, YYYY-MM-DD")
        if name in ("build-db", "optimize", "nightly", "run"):
            p.add_argument("--scheduler", help='dask scheduler: "in-process" or tcp://HOST:PORT')
        if name == "hotair":
            p.add_argument(
                "--schedule",
                type=_schedule,
                help="fly this burner schedule (on/off toggles, s) instead of planning",
            )
        if name == "verify-sounding":
            p.add_argument("--sounding", help="radiosonde file or glob (default: [data] soundings)")
            p.add_argument(
                "--wind",
                choices=("analysis", "forecast", "sounding"),
                default="forecast",
                help="wind source of the prediction",
            )
            p.add_argument("--lead", type=int, help="forecast lead in hours (with --wind forecast)")
    return parser


def dispatch(args: argparse.Namespace, rep: Reporter) -> list[Path]:
    """Run one parsed command; return the paths it wrote."""
    if args.command == "inspect":
        return load_stage(args.command).run(args.files, rep, config_path=args.config)
    if args.command == "hotair":
        return load_stage(args.command).run(args.config, rep, out=args.out, schedule=args.schedule)
    if args.command == "view":
        return load_stage(args.command).from_args(args, rep)
    from pipeline.config import load_config

    cfg = load_config(args.config).with_out(args.out)
    cfg = cfg.with_scheduler(getattr(args, "scheduler", None))
    module = load_stage(args.command)
    options = {}
    for key in ("day", "sounding", "wind", "lead", "what", "dry_run", "json_plan", "jobs", "fetch"):
        if getattr(args, key, None) is not None:
            options[key] = getattr(args, key)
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
