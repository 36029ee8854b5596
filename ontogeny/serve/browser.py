"""Serving in a thread and a headless Chromium to look: what the browser test and the bench share.

``serving(url)`` runs the server on a free loopback port in a thread of this process; ``chromium()``
launches Debian's Chromium (``/usr/bin/chromium``) through Playwright's Python package, with the
flags a closed network needs (no background connections, no updates, no sync).
"""

from __future__ import annotations

import socket
import threading
import time
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_FLAGS = (
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
)  # fmt: skip
INSTALL_HINT = (
    "needs Debian's Chromium and Playwright's Python package: apt-get install -y chromium "
    "(as root) and pip install playwright (in the test extra); no browser download is needed"
)


def free_port() -> int:
    """A TCP port free on loopback now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def serving(url: str, port: int | None = None, timeout: float = 60.0) -> Iterator[str]:
    """Serve the knowledge base at ``url`` on loopback in a thread; yield the base address."""
    import uvicorn

    from ontogeny.serve.app import build

    port = port or free_port()
    config = uvicorn.Config(build(url).app(), host="127.0.0.1", port=port, log_level="warning")
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + timeout
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            server.should_exit = True
            raise RuntimeError(f"the server did not start on {base} within {timeout:g} s")
        time.sleep(0.05)
    try:
        with urllib.request.urlopen(f"{base}/-/ontogeny", timeout=timeout):
            pass
        yield base
    finally:
        server.should_exit = True
        thread.join(timeout=10)


@contextmanager
def chromium() -> Iterator[Any]:
    """A headless Chromium (Playwright ``Browser``) from ``/usr/bin/chromium``."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=str(CHROMIUM), headless=True, args=list(CHROMIUM_FLAGS)
        )
        try:
            yield browser
        finally:
            browser.close()
