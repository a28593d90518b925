"""The one downloader of every source: HTTP GET with byte ranges, retries with back-off on
timeouts, resets and 5xx, one-line errors for 4xx and unreachable hosts (DataError), and
the byte count the progress bar shows. 429 and 503 wait what ``Retry-After`` asks (capped); an
answer that its source's check refuses (an HTML page with status 200, a cut body) is retried
and never returned."""

from __future__ import annotations

import email.utils
import http.client
import threading
import time
import urllib.error
import urllib.request

from pipeline.errors import DataError

USER_AGENT = "balloon-pipeline-fetch"
BACKOFF_S = 1.0
"""First wait between tries [s]; doubled at each further try."""
RETRY_AFTER_MAX_S = 300.0
"""Longest ``Retry-After`` honoured [s]."""


class NotFound(DataError):
    """HTTP 404: a file the plan named is not in the archive."""


class Unusable(DataError):
    """An answer with status 200 that is not what was asked (a check refused it): retried."""


def retry_after_s(value: str | None, now_s: float | None = None) -> float | None:
    """Seconds a ``Retry-After`` header asks to wait (delta-seconds or an HTTP date), capped
    at RETRY_AFTER_MAX_S; None when absent or unreadable."""
    if not value:
        return None
    value = value.strip()
    if value.isdigit():
        return min(float(value), RETRY_AFTER_MAX_S)
    try:
        when = email.utils.parsedate_to_datetime(value).timestamp()
    except (TypeError, ValueError):
        return None
    return min(max(when - (time.time() if now_s is None else now_s), 0.0), RETRY_AFTER_MAX_S)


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

    def get(self, url: str, start: int | None = None, end: int | None = None, check=None) -> bytes:
        """The bytes of ``url`` (``start``..``end`` inclusive when given; end None = to EOF);
        ``check(data)`` raises :class:`Unusable` for an answer to retry."""
        headers = {"User-Agent": USER_AGENT}
        if start is not None:
            headers["Range"] = f"bytes={start}-{'' if end is None else end}"
        what = url if start is None else f"{url} (bytes {start}-{'' if end is None else end})"
        for attempt in range(self.tries):
            wait_s = None
            try:
                with urllib.request.urlopen(
                    urllib.request.Request(url, headers=headers), timeout=self.timeout_s
                ) as resp:
                    if start is not None and resp.status != 206:
                        raise DataError(f"{what}: the server ignored the byte range")
                    data = self._read(resp)
                if check is not None:
                    check(data)
                with self._lock:
                    self.requests += 1
                return data
            except urllib.error.HTTPError as err:
                if err.code == 404:
                    raise NotFound(f"{url}: HTTP 404 not found") from None
                if err.code < 500 and err.code != 429:
                    raise DataError(f"{what}: HTTP {err.code} {err.reason}") from None
                last = f"HTTP {err.code} {err.reason}"
                if err.code in (429, 503):
                    wait_s = retry_after_s(err.headers.get("Retry-After"))
            except Unusable as err:
                last = str(err)
            except (TimeoutError, ConnectionError, http.client.HTTPException) as err:
                last = f"{type(err).__name__}: {err}"
            except urllib.error.URLError as err:
                last = f"cannot reach the host ({err.reason})"
            if attempt + 1 < self.tries:
                time.sleep(self.backoff_s * 2**attempt if wait_s is None else wait_s)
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
