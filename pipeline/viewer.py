"""`balloon-pipeline view`: the recordings in rerun's viewer, or served to a browser (--web).

Without --web the native viewer opens the files (it needs a display), as `make view` does.
With --web, for a campaign server without a display, the rerun CLI serves its web viewer
over HTTP on ``port`` and the recordings over gRPC on ``grpc_port``, both bound to ``host``
(127.0.0.1 unless told otherwise: reach them through an SSH tunnel of both ports, or give
--host 0.0.0.0 on a trusted network); the command prints the URL to open and serves until
Ctrl-C. The page reads its data from the gRPC server named in its ``?url=``.

The rerun CLI writes settings under $HOME and has analytics on: it runs with HOME in the
environment's own folder (<prefix>/home, the Makefile's .venv/home) after
`rerun analytics disable`, and logs only warnings.
"""

from __future__ import annotations

import errno
import importlib.util
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import quote

from pipeline.errors import InputError

DEFAULT_HOST = "127.0.0.1"
DEFAULT_WEB_PORT = 9090
"""rerun's default web-viewer port."""
DEFAULT_GRPC_PORT = 9876
"""rerun's default gRPC (data) port."""
STARTUP_TIMEOUT_S = 60.0


def recording_paths(files, out_dir: Path | None) -> list[Path]:
    """The .rrd files named, or those of OUT/recordings; InputError if there are none."""
    if files:
        paths = [Path(f) for f in files]
        missing = [str(p) for p in paths if not p.is_file()]
        if missing:
            raise InputError(f"view: no such recording {', '.join(missing)}")
        return paths
    if out_dir is None:
        raise InputError("view: give recordings (.rrd files), --out DIR or --config")
    paths = sorted((Path(out_dir) / "recordings").glob("*.rrd"))
    if not paths:
        raise InputError(
            f"view: no recordings in {Path(out_dir) / 'recordings'} (run `balloon-pipeline "
            "record` or `run` first)"
        )
    return paths


def rerun_binary() -> str:
    """The rerun CLI shipped with rerun-sdk (the package's binary, not its Python wrapper)."""
    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin is not None:
        binary = Path(spec.origin).parent / "rerun"
        if binary.is_file():
            return str(binary)
    found = shutil.which("rerun")
    if found is None:
        raise InputError("view: the rerun CLI is not installed (pip install rerun-sdk)")
    return found


def rerun_env() -> dict[str, str]:
    """Environment for the rerun CLI: HOME in <prefix>/home, analytics disabled there."""
    home = Path(sys.prefix) / "home"
    try:
        home.mkdir(parents=True, exist_ok=True)
    except OSError:
        raise InputError(f"view: cannot create {home} for the rerun CLI's settings") from None
    env = dict(os.environ, HOME=str(home), RUST_LOG=os.environ.get("RUST_LOG", "warn"))
    subprocess.run(
        [rerun_binary(), "analytics", "disable"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        check=False,
    )
    return env


def public_host(host: str) -> str:
    """The name a browser uses for ``host`` (this machine's name for a wildcard bind)."""
    return socket.getfqdn() if host in ("0.0.0.0", "::", "") else host


def web_url(host: str, port: int, grpc_port: int) -> str:
    """The page to open: the web viewer, its data source in ``?url=``."""
    name = public_host(host)
    name = f"[{name}]" if ":" in name else name
    source = f"rerun+http://{name}:{grpc_port}/proxy"
    return f"http://{name}:{port}/?url={quote(source, safe='')}"


def serve_command(paths, host: str, port: int, grpc_port: int) -> list[str]:
    """The rerun CLI serving ``paths`` to browsers (web viewer on port, data on grpc_port)."""
    return [
        rerun_binary(),
        "--serve-web",
        "--bind",
        host,
        "--web-viewer-port",
        str(port),
        "--port",
        str(grpc_port),
        *(str(p) for p in paths),
    ]


def _check_free(host: str, port: int, option: str) -> None:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as err:
            why = "in use" if err.errno == errno.EADDRINUSE else err.strerror
            raise InputError(
                f"view: port {port} on {host}: {why}; choose another with {option}"
            ) from None


def _accepts(host: str, port: int) -> bool:
    target = "127.0.0.1" if host in ("0.0.0.0", "") else ("::1" if host == "::" else host)
    try:
        with socket.create_connection((target, port), timeout=1.0):
            return True
    except OSError:
        return False


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def run(
    files,
    rep,
    *,
    out_dir: Path | None = None,
    web: bool = False,
    host: str = DEFAULT_HOST,
    port: int = DEFAULT_WEB_PORT,
    grpc_port: int = DEFAULT_GRPC_PORT,
) -> list[Path]:
    """Open (or with ``web`` serve until Ctrl-C) the recordings; returns [] (writes nothing)."""
    paths = recording_paths(files, out_dir)
    env = rerun_env()
    if not web:
        rep.info(f"view: opening {len(paths)} recording(s) in the rerun viewer")
        subprocess.run([rerun_binary(), *map(str, paths)], env=env, check=False)
        return []
    if port == grpc_port:
        raise InputError(f"view: --port and --grpc-port must differ (both {port})")
    _check_free(host, port, "--port")
    _check_free(host, grpc_port, "--grpc-port")
    # Ctrl-C stops the server even when this process started with SIGINT ignored (a
    # background job of a non-interactive shell, a parent that ignores it): an ignored
    # signal would be inherited by the rerun server too, and neither would stop.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    proc = subprocess.Popen(serve_command(paths, host, port, grpc_port), env=env)
    try:
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        while not (_accepts(host, port) and _accepts(host, grpc_port)):
            if proc.poll() is not None:
                raise InputError(f"view: the rerun web viewer stopped (exit {proc.returncode})")
            if time.monotonic() > deadline:
                raise InputError(
                    f"view: the rerun web viewer did not start in {STARTUP_TIMEOUT_S:.0f} s"
                )
            time.sleep(0.1)
        rep.result(
            f"view: serving {len(paths)} recording(s) on {host} (Ctrl-C stops)\n"
            f"  open {web_url(host, port, grpc_port)}"
        )
        proc.wait()
        if proc.returncode:
            raise InputError(f"view: the rerun web viewer stopped (exit {proc.returncode})")
    except KeyboardInterrupt:
        rep.info("view: stopped")
    finally:
        _stop(proc)
    return []


def add_arguments(parser) -> None:
    """The `view` command's options."""
    parser.add_argument("files", nargs="*", help=".rrd recordings (default: OUT/recordings)")
    parser.add_argument("--config", help="TOML configuration whose output folder to view")
    parser.add_argument("--out", help="output folder whose recordings/*.rrd to view")
    parser.add_argument("--web", action="store_true", help="serve the web viewer to browsers")
    parser.add_argument(
        "--host", default=DEFAULT_HOST, help=f"address to bind with --web (default {DEFAULT_HOST})"
    )
    parser.add_argument(
        "--port", type=int, default=DEFAULT_WEB_PORT, help="port of the web page (--web)"
    )
    parser.add_argument(
        "--grpc-port", type=int, default=DEFAULT_GRPC_PORT, help="port of the data (--web)"
    )


def from_args(args, rep) -> list[Path]:
    """:func:`run` with the parsed options (--out, else the config's output folder)."""
    out_dir = args.out
    if out_dir is None and args.config:
        from pipeline.config import load_config

        out_dir = load_config(args.config).out_dir
    return run(
        args.files,
        rep,
        out_dir=None if out_dir is None else Path(out_dir),
        web=args.web,
        host=args.host,
        port=args.port,
        grpc_port=args.grpc_port,
    )
