"""`balloon-pipeline view --web`: rerun's web viewer serving recordings on 127.0.0.1.

The fast test checks the served page, the data port and the bind address; the `browser`
test opens the page in headless Chromium (Debian's `chromium`, software WebGL) and waits
until the recording's own coloured entities are drawn. Both start the real command on free
ports and stop it as Ctrl-C does.
"""

from __future__ import annotations

import asyncio
import base64
import io
import json
import os
import queue
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

from pipeline.cli import build_parser
from tests.conftest import ROOT

# the module's fixtures build one world: its tests stay on one xdist worker (make test)
pytestmark = pytest.mark.xdist_group("view")

MARKER_RGB = (230, 30, 30)
LINE_RGB = (30, 200, 60)
BROWSER_TIMEOUT_S = 240.0
"""The web viewer compiles its wasm and draws with a software rasterizer: ~40 s here."""


def _free_ports(n: int) -> list[int]:
    socks = [socket.socket() for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    """A small recording with big red points and a green line: easy to find on screen."""
    path = tmp_path_factory.mktemp("view") / "markers.rrd"
    rec = rr.RecordingStream("balloon-pipeline-test", recording_id="view-test")
    rec.save(path)
    angle = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    ring = np.stack([np.cos(angle), np.sin(angle), np.zeros(8)], axis=1)
    rec.log("world/markers", rr.Points3D(ring, radii=rr.Radius.ui_points(30.0), colors=MARKER_RGB))
    rec.log(
        "world/line",
        rr.LineStrips3D([ring[[0, 4]]], radii=rr.Radius.ui_points(12.0), colors=LINE_RGB),
    )
    rec.flush()
    rec.disconnect()
    return path


@pytest.fixture
def served(recording):
    """`balloon-pipeline view --web` on free ports: (process, url, web port, gRPC port).
    Started with SIGINT ignored, as a background job of a non-interactive shell is (and as
    a test process may be): Ctrl-C must stop it all the same."""
    port, grpc_port = _free_ports(2)
    cmd = [sys.executable, "-m", "pipeline", "view", "--web", "--port", str(port)]
    proc = subprocess.Popen(
        [*cmd, "--grpc-port", str(grpc_port), str(recording)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),
    )
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()
    url, seen, deadline = None, [], time.monotonic() + 60
    while url is None and time.monotonic() < deadline and proc.poll() is None:
        try:
            seen.append(lines.get(timeout=1.0))
        except queue.Empty:
            continue
        if seen[-1].strip().startswith("open http"):
            url = seen[-1].split()[-1]
    try:
        assert url is not None, f"no URL printed: {seen}"
        yield proc, url, port, grpc_port
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()


def _listening_addresses(port: int) -> set[str]:
    """Local IPv4 addresses with a listening TCP socket on ``port`` (from /proc/net/tcp)."""
    found = set()
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        addr, hex_port = local.split(":")
        if state == "0A" and int(hex_port, 16) == port:
            found.add(socket.inet_ntoa(bytes.fromhex(addr)[::-1]))
    return found


def test_view_host_defaults_to_loopback():
    args = build_parser().parse_args(["view", "--web"])
    assert args.host == "127.0.0.1"


def test_view_web_serves_page_and_data_on_loopback(served):
    proc, url, port, grpc_port = served
    assert url.startswith(f"http://127.0.0.1:{port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A")
    assert f"%3A{grpc_port}%2Fproxy" in url
    with urllib.request.urlopen(url, timeout=10) as page:
        assert page.status == 200
        html = page.read().decode()
    assert "<html" in html and "rerun" in html.lower()
    with socket.create_connection(("127.0.0.1", grpc_port), timeout=5):
        pass  # the data endpoint accepts a connection
    if Path("/proc/net/tcp").exists():
        assert _listening_addresses(port) == {"127.0.0.1"}
        assert _listening_addresses(grpc_port) == {"127.0.0.1"}
    os.killpg(proc.pid, signal.SIGINT)
    assert proc.wait(timeout=20) == 0
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", port), timeout=2).close()


def test_view_port_in_use_is_one_line_exit_2(recording, cli):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        res = cli("view", "--web", "--port", str(port), str(recording), timeout=60)
    assert res.returncode == 2
    assert f"port {port}" in res.stderr and "--port" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


# ----------------------------------------------------------------------------- browser

CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-gl=swiftshader",
    "--enable-unsafe-swiftshader",
    "--window-size=1600,1000",
    "--remote-debugging-port=0",
)


def _chromium() -> str:
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None:
        pytest.skip("headless Chromium not installed (Debian: apt-get install chromium)")
    pytest.importorskip("tornado", reason="tornado (dask.distributed's) talks to Chromium")
    return found


def _colour_pixels(png: bytes, rgb, tol: int = 40) -> int:
    """Pixels of the screenshot within ``tol`` of ``rgb`` in every channel."""
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int16)
    return int(np.all(np.abs(img - np.array(rgb)) <= tol, axis=-1).sum())


async def _screenshots_until_drawn(ws_url: str, page_url: str, deadline: float) -> dict:
    """Through the DevTools protocol: a screenshot of the viewer without a data source, then
    of ``page_url`` until the recording's markers show."""
    from tornado.websocket import websocket_connect

    ws = await websocket_connect(ws_url, max_message_size=64 * 2**20)
    ids = iter(range(1, 10**6))

    async def call(method: str, **params):
        n = next(ids)
        await ws.write_message(json.dumps({"id": n, "method": method, "params": params}))
        while True:
            msg = json.loads(await ws.read_message())
            if msg.get("id") == n:
                return msg.get("result", {})

    async def counts() -> dict:
        png = base64.b64decode((await call("Page.captureScreenshot", format="png"))["data"])
        return {
            "marker": _colour_pixels(png, MARKER_RGB),
            "line": _colour_pixels(png, LINE_RGB),
            "png": png,
        }

    await call("Page.enable")
    # control: the same viewer without a data source, once it has had time to load
    await call("Page.navigate", url=page_url.split("?")[0])
    await asyncio.sleep(8.0)
    without = await counts()
    await call("Page.navigate", url=page_url)
    last = None
    while time.monotonic() < deadline:
        await asyncio.sleep(2.0)
        last = await counts()
        if last["marker"] > 2000 and last["line"] > 200:
            break
    ws.close()
    return {"without": without, "last": last}


@pytest.mark.browser
def test_web_viewer_draws_the_recording_in_chromium(served, tmp_path):
    chromium = _chromium()
    _proc, url, _port, _grpc = served
    profile = tmp_path / "chromium-profile"
    browser = subprocess.Popen(
        [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", "about:blank"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + BROWSER_TIMEOUT_S
        active = profile / "DevToolsActivePort"
        while not (active.exists() and active.read_text().strip()):
            assert time.monotonic() < deadline and browser.poll() is None, "Chromium did not start"
            time.sleep(0.2)
        debug_port = int(active.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{debug_port}/json/list", timeout=10) as r:
            page = next(t for t in json.load(r) if t["type"] == "page")
        seen = asyncio.run(_screenshots_until_drawn(page["webSocketDebuggerUrl"], url, deadline))
    finally:
        os.killpg(browser.pid, signal.SIGTERM)
        browser.wait(timeout=20)
    last = seen["last"]
    (tmp_path / "viewer.png").write_bytes(last["png"])
    (tmp_path / "viewer-without-data.png").write_bytes(seen["without"]["png"])
    assert seen["without"]["marker"] < 2000, "red markers on screen without the recording"
    assert seen["without"]["line"] < 200, "green line on screen without the recording"
    assert last["marker"] > 2000, f"red markers not drawn: {last['marker']} px ({tmp_path})"
    assert last["line"] > 200, f"green line not drawn: {last['line']} px ({tmp_path})"
