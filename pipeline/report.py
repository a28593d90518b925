"""Console reporting for commands: verbosity levels, progress on long work, what was written."""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")


class Reporter:
    """Prints to stderr by verbosity: -1 quiet (errors only), 0 normal, 1 verbose.

    Results a user asked for (summaries, tables) go to stdout with :meth:`result`.
    """

    def __init__(self, verbosity: int = 0, stream=None):
        self.verbosity = verbosity
        self.stream = stream if stream is not None else sys.stderr

    def info(self, msg: str) -> None:
        if self.verbosity >= 0:
            print(msg, file=self.stream, flush=True)

    def detail(self, msg: str) -> None:
        if self.verbosity >= 1:
            print(msg, file=self.stream, flush=True)

    def warn(self, msg: str) -> None:
        print(f"warning: {msg}", file=self.stream, flush=True)

    def result(self, text: str) -> None:
        """A summary or table for the user (stdout; printed unless quiet)."""
        if self.verbosity >= 0:
            print(text, flush=True)

    def wrote(self, path: str | Path) -> None:
        self.info(f"wrote {path}")

    def progress(
        self, items: Iterable[T], total: int | None = None, label: str = ""
    ) -> Iterator[T]:
        """Iterate over ``items`` printing a one-line progress bar (only on a terminal)."""
        items = list(items) if total is None else items
        total = len(items) if total is None else total  # type: ignore[arg-type]
        show = self.verbosity >= 0 and total > 1 and getattr(self.stream, "isatty", lambda: False)()
        t0 = time.monotonic()
        for i, item in enumerate(items, 1):
            yield item
            if show:
                frac = i / total
                bar = "#" * int(30 * frac)
                eta = (time.monotonic() - t0) / frac * (1 - frac)
                print(
                    f"\r{label} [{bar:<30}] {i}/{total} eta {eta:4.0f} s",
                    end="",
                    file=self.stream,
                    flush=True,
                )
        if show:
            print(file=self.stream, flush=True)


LIBRARY_LOG_FORMAT = "%(name)s: %(levelname)s: %(message)s"


def route_library_output(verbosity: int) -> None:
    """Log records and Python warnings of the libraries (cfgrib, xarray, dask, ...) reach
    stderr only with -v (warnings and above) or -vv (everything); at the default verbosity
    the user sees the pipeline's own one-line messages only."""
    logging.captureWarnings(False)  # anew: whoever replaced warnings.showwarning since then
    logging.captureWarnings(True)
    root = logging.getLogger()
    for handler in list(root.handlers):
        root.removeHandler(handler)
    if verbosity >= 1:
        handler: logging.Handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter(LIBRARY_LOG_FORMAT))
        root.setLevel(logging.DEBUG if verbosity >= 2 else logging.WARNING)
    else:
        handler = logging.NullHandler()  # replaces logging's last-resort stderr handler
    root.addHandler(handler)


class ByteProgress:
    """A progress bar of bytes with the rate and the time left (stderr, on a terminal, not
    when quiet); ``add`` may be called from several threads. ``total_bytes`` None: the total
    is what the answers announce (:meth:`expect`), for sources that publish no sizes."""

    def __init__(self, rep: Reporter, total_bytes: int | None, label: str = ""):
        import threading

        self.rep, self.label = rep, label
        self.announced = total_bytes is None
        self.total = 0 if total_bytes is None else int(total_bytes)
        self.done = 0
        self.files_total = 0
        self.files_done = 0
        self.t0 = time.monotonic()
        self._lock = threading.Lock()
        self.show = rep.verbosity >= 0 and getattr(rep.stream, "isatty", lambda: False)()

    def add(self, n: int) -> None:
        with self._lock:
            self.done += n
            if self.show:
                print(f"\r{self.line()}", end="", file=self.rep.stream, flush=True)

    def expect(self, n: int) -> None:
        """An answer of ``n`` bytes has started: part of the total if none was given."""
        if self.announced:
            with self._lock:
                self.total += n

    def files(self, total: int) -> None:
        """Count files too: ``total`` to write, :meth:`file_done` as each one is."""
        self.files_total = int(total)

    def file_done(self) -> None:
        with self._lock:
            self.files_done += 1

    def line(self) -> str:
        """``label [#####     ] 12.3/40.0 MB 1.2 MB/s eta 23 s`` (and ``, 3/10 files``)"""
        total = max(self.total, 1)
        frac = min(self.done / total, 1.0)
        elapsed = max(time.monotonic() - self.t0, 1e-9)
        rate = self.done / elapsed
        eta = max(total - self.done, 0) / rate if rate > 0 else float("inf")
        bar = "#" * int(30 * frac)
        files = f", {self.files_done}/{self.files_total} files" if self.files_total else ""
        return (
            f"{self.label} [{bar:<30}] {self.done / 1e6:.1f}/{total / 1e6:.1f} MB "
            f"{rate / 1e6:.1f} MB/s eta {eta:4.0f} s{files}"
        )

    def close(self) -> None:
        if self.show and self.done:
            print(file=self.rep.stream, flush=True)
