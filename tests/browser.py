"""Helpers for tests/test_browser.py: serve the Lichtblick web app and a log, drive Chromium.

Lichtblick (the open-source continuation of Foxglove Studio 1.x) is a folder of
static files. :class:`StaticServer` serves it, and a folder with the log and
the layout, from one threaded HTTP server on 127.0.0.1 (port 0: the kernel
picks the port, the server reports it). The app's ``remote-file`` data source
reads the MCAP file with HTTP Range requests from JavaScript, so the handler
answers them (206 + Content-Range) and sends CORS headers.

Where to find things (environment):

- ``HFPC_LICHTBLICK_APP``: the app folder (default ``../shared/lichtblick/app``
  beside the repository, if it exists).
- ``HFPC_CHROMIUM``: the Chromium binary (default ``/usr/bin/chromium``).

Outside CI a missing app, Chromium or playwright skips the browser tests
with a one-line reason; with ``CI=true`` it fails them, so CI cannot skip
silently.
"""

from __future__ import annotations

import contextlib
import http.server
import importlib.util
import mimetypes
import os
import re
import shutil
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from urllib.parse import quote, unquote, urlsplit

from helpers import require

REPO = Path(__file__).resolve().parents[1]
LAYOUT = REPO / "src" / "hfpc" / "view" / "layouts" / "hfpc.json"
SCREENSHOTS = REPO / "tests" / "screenshots"
"""Where the browser tests write their screenshots (git-ignored)."""

CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--no-first-run",
    "--disable-quic",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    # WebGL2 for the 3D and Image panels, on the CPU: ANGLE on SwiftShader
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist",
]
VIEWPORT = {"width": 1600, "height": 1000}


def app_dir() -> Path:
    env = os.environ.get("HFPC_LICHTBLICK_APP")
    return Path(env) if env else REPO.parent / "shared" / "lichtblick" / "app"


def chromium_path() -> Path:
    return Path(os.environ.get("HFPC_CHROMIUM", "/usr/bin/chromium"))


def missing() -> str | None:
    """Why the browser tests cannot run here (one line), or None."""
    app = app_dir()
    if not (app / "index.html").is_file():
        return f"no Lichtblick web app at {app} (set HFPC_LICHTBLICK_APP)"
    chromium = chromium_path()
    if not (chromium.is_file() and os.access(chromium, os.X_OK)) and shutil.which(str(chromium)) is None:
        return f"no Chromium at {chromium} (set HFPC_CHROMIUM; Debian: apt-get install chromium)"
    if importlib.util.find_spec("playwright") is None:
        return "playwright is not installed (pip install playwright)"
    return None


def require_browser() -> None:
    """Skip (or, with CI=true, fail) unless the app, Chromium and playwright are all here."""
    require(missing())


# --- HTTP: static files with Range and CORS ------------------------------------------------

_RANGE = re.compile(r"bytes=(\d*)-(\d*)$")


class _Handler(http.server.BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"
    roots: dict[str, Path] = {}  # URL prefix -> folder, longest prefix first; set per server

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - the base class's name
        pass

    def _cors(self) -> None:
        self.send_header("Access-Control-Allow-Origin", "*")
        self.send_header("Access-Control-Allow-Headers", "Range, Content-Type")
        self.send_header("Access-Control-Allow-Methods", "GET, HEAD, OPTIONS")
        self.send_header("Access-Control-Expose-Headers", "Content-Length, Content-Range, Accept-Ranges")

    def _file(self) -> Path | None:
        path = unquote(urlsplit(self.path).path)
        for prefix, root in self.roots.items():
            if path.startswith(prefix):
                rel = path[len(prefix) :] or "index.html"
                f = (root / rel).resolve()
                if f.is_relative_to(root) and f.is_file():
                    return f
                return None
        return None

    def _error(self, code: int, extra: dict[str, str] | None = None) -> None:
        self.send_response(code)
        self._cors()
        for k, v in (extra or {}).items():
            self.send_header(k, v)
        self.send_header("Content-Length", "0")
        self.end_headers()

    def do_OPTIONS(self) -> None:  # noqa: N802 - http.server's naming
        self.send_response(204)
        self._cors()
        self.send_header("Content-Length", "0")
        self.end_headers()

    def do_HEAD(self) -> None:  # noqa: N802
        self._serve(body=False)

    def do_GET(self) -> None:  # noqa: N802
        self._serve(body=True)

    def _serve(self, body: bool) -> None:
        f = self._file()
        if f is None:
            self._error(404)
            return
        size = f.stat().st_size
        start, end, status = 0, size - 1, 200
        header = self.headers.get("Range")
        if header:
            m = _RANGE.match(header.strip())
            if m is None or m.groups() == ("", ""):
                self._error(416, {"Content-Range": f"bytes */{size}"})
                return
            a, b = m.groups()
            if a == "":  # the last b bytes
                start, end = max(0, size - int(b)), size - 1
            else:
                start, end = int(a), min(size - 1, int(b)) if b else size - 1
            if start >= size or start > end:
                self._error(416, {"Content-Range": f"bytes */{size}"})
                return
            status = 206
        self.send_response(status)
        self._cors()
        ctype = mimetypes.guess_type(f.name)[0] or "application/octet-stream"
        if f.suffix == ".wasm":
            ctype = "application/wasm"
        self.send_header("Content-Type", ctype)
        self.send_header("Accept-Ranges", "bytes")
        self.send_header("Cache-Control", "no-store")
        if status == 206:
            self.send_header("Content-Range", f"bytes {start}-{end}/{size}")
        self.send_header("Content-Length", str(end - start + 1))
        self.end_headers()
        if not body:
            return
        with f.open("rb") as fh:
            fh.seek(start)
            left = end - start + 1
            while left > 0:
                chunk = fh.read(min(left, 1 << 20))
                if not chunk:
                    break
                self.wfile.write(chunk)
                left -= len(chunk)


class _Server(http.server.ThreadingHTTPServer):
    daemon_threads = True

    def handle_error(self, request: Any, client_address: Any) -> None:
        # the browser drops connections it no longer needs (aborted range reads): not an error
        exc = sys.exc_info()[1]
        if not isinstance(exc, (ConnectionResetError, BrokenPipeError)):
            super().handle_error(request, client_address)


class StaticServer:
    """The app at ``/`` and a data folder at ``/data/``, on 127.0.0.1, in a thread."""

    def __init__(self, app: Path, data: Path) -> None:
        handler = type("Handler", (_Handler,), {"roots": {"/data/": data.resolve(), "/": app.resolve()}})
        self._httpd = _Server(("127.0.0.1", 0), handler)  # port 0: the kernel picks a free port
        self.port = int(self._httpd.server_address[1])
        self._thread = threading.Thread(target=self._httpd.serve_forever, name="static-http", daemon=True)
        self._thread.start()

    @property
    def base(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def data_url(self, name: str) -> str:
        return f"{self.base}/data/{quote(name)}"

    def close(self) -> None:
        self._httpd.shutdown()
        self._httpd.server_close()
        self._thread.join(timeout=10)


@contextlib.contextmanager
def static_server(app: Path, data: Path) -> Iterator[StaticServer]:
    server = StaticServer(app, data)
    try:
        yield server
    finally:
        server.close()


def file_url(server: StaticServer, log: str, layout: str, seek_s: float) -> str:
    """The app's URL that opens data/``log`` with data/``layout`` and seeks to seek_s [s]."""
    sec, frac = divmod(round(seek_s * 1e9), 10**9)
    hh, rem = divmod(sec, 3600)
    mm, ss = divmod(rem, 60)
    time = f"1970-01-01T{hh:02d}:{mm:02d}:{ss:02d}.{frac:09d}Z"
    return (
        f"{server.base}/?ds=remote-file&ds.url={quote(server.data_url(log), safe='')}"
        f"&layoutUrl={quote(server.data_url(layout), safe='')}&time={time}"
    )


def live_url(server: StaticServer, ws_port: int, layout: str) -> str:
    """The app's URL that connects to the foxglove WebSocket server on ws_port, with data/``layout``."""
    ws = f"ws://127.0.0.1:{ws_port}"
    return (
        f"{server.base}/?ds=foxglove-websocket&ds.url={quote(ws, safe='')}"
        f"&layoutUrl={quote(server.data_url(layout), safe='')}"
    )
