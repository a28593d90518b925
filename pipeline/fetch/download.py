"""The one downloader of every source: HTTP GET with byte ranges, retries with back-off on
timeouts, resets and 5xx, one-line errors for 4xx and unreachable hosts (DataError), and
the byte count the progress bar shows."""

from __future__ import annotations

import http.client
import threading
import time
import urllib.error
import urllib.request

from pipeline.errors import DataError

USER_AGENT = "balloon-pipeline-fetch"
BACKOFF_S = 1.0
"""First wait between tries [s]; doubled at each further try."""


class NotFound(DataError):
    """HTTP 404: a file the plan named is not in the archive."""


class Downloader:
    """GETs with retries: ``tries`` attempts, waiting ``backoff_s * 2**k`` between them."""

    def __init__(
        self, progress=None, tries: int = 5, backoff_s: float | None = None, timeout_s=60.0
    ):
        self.progress = progress
        self.tries, self.timeout_s = tries, timeout_s
        self.backoff_s = BACKOFF_S if backoff_s is None else backoff_s
        self.bytes_read = 0
        self.requests = 0
        self._lock = threading.Lock()

    def get(self, url: str, start: int | None = None, end: int | None = None) -> bytes:
        """The bytes of ``url`` (``start``..``end`` inclusive when given; end None = to EOF)."""
        headers = {"User-Agent": USER_AGENT}
        if start is not None:
            headers["Range"] = f"bytes={start}-{'' if end is None else end}"
        what = url if start is None else f"{url} (bytes {start}-{'' if end is None else end})"
        for attempt in range(self.tries):
            try:
                with urllib.request.urlopen(
                    urllib.request.Request(url, headers=headers), timeout=self.timeout_s
                ) as resp:
                    if start is not None and resp.status != 206:
                        raise DataError(f"{what}: the server ignored the byte range")
                    data = self._read(resp)
                with self._lock:
                    self.requests += 1
                return data
            except urllib.error.HTTPError as err:
                if err.code == 404:
                    raise NotFound(f"{url}: HTTP 404 not found") from None
                if err.code < 500:
                    raise DataError(f"{what}: HTTP {err.code} {err.reason}") from None
                last = f"HTTP {err.code} {err.reason}"
            except (TimeoutError, ConnectionError, http.client.HTTPException) as err:
                last = f"{type(err).__name__}: {err}"
            except urllib.error.URLError as err:
                last = f"cannot reach the host ({err.reason})"
            if attempt + 1 < self.tries:
                time.sleep(self.backoff_s * 2**attempt)
        raise DataError(f"{what}: {last} after {self.tries} tries")

    def _read(self, resp) -> bytes:
        if self.progress is not None:
            self.progress.expect(int(resp.headers.get("Content-Length") or 0))
        chunks = []
        while block := resp.read(1 << 16):
            chunks.append(block)
            with self._lock:
                self.bytes_read += len(block)
            if self.progress is not None:
                self.progress.add(len(block))
        return b"".join(chunks)

    def text(self, url: str) -> str:
        return self.get(url).decode("utf-8", errors="replace")
