"""Screenshots of a Meshcat page in headless Chromium, for tests, docs and machines with no display.

Load a page, wait until its Meshcat scene is drawn, take a screenshot: ``screenshot(viewer.url,
Path("arm.png"), min_meshes=8)``. Needs Debian's ``chromium`` (or any Chromium on the PATH).

Chromium's own ``--screenshot`` fires on a virtual-time budget, which the Meshcat websocket does not
advance: a large scene (the Panda's meshes are 15 MB) can still be arriving when it fires. This drives
Chromium through the DevTools protocol instead (over tornado's websocket client, which meshcat already
needs), waits until the page's three.js scene holds the expected number of meshes and has stopped
changing, and then captures.
"""

from __future__ import annotations

import asyncio
import base64
import itertools
import json
import shutil
import socket
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np

from nnac.exceptions import NnacError

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
#: Counts the meshes of the Meshcat page's three.js scene (-1 before the viewer exists).
COUNT_MESHES = (
    "(() => { if (typeof viewer === 'undefined' || !viewer.scene) return -1; let n = 0;"
    " viewer.scene.traverse(o => { if (o.isMesh || o.isLine) n++; }); return n; })()"
)


class ScreenshotError(NnacError):
    """Chromium is missing, or the page did not draw its scene in time."""


def chromium() -> str | None:
    """The Chromium executable, or None where it is not installed."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


#: Resolves once the page has drawn two more frames (what a script just changed is on screen).
TWO_FRAMES = (
    "new Promise(done => requestAnimationFrame(() => requestAnimationFrame(() => done(1))))"
)


async def _capture(ws_url: str, url: str, min_meshes: int, timeout: float, settle: float,
                   then: str | None) -> bytes:  # fmt: skip
    from tornado.websocket import websocket_connect

    connection = await websocket_connect(ws_url, max_message_size=256 * 1024 * 1024)
    ids = itertools.count(1)

    async def call(method: str, **params):
        request = next(ids)
        connection.write_message(json.dumps({"id": request, "method": method, "params": params}))
        while True:
            message = json.loads(await connection.read_message())
            if message.get("id") == request:
                if "error" in message:
                    raise ScreenshotError(f"{method}: {message['error']}")
                return message.get("result", {})

    await call("Page.enable")
    await call("Page.navigate", url=url)
    deadline = time.monotonic() + timeout
    last, stable_since = None, time.monotonic()
    while True:
        result = await call("Runtime.evaluate", expression=COUNT_MESHES, returnByValue=True)
        count = result.get("result", {}).get("value", -1)
        now = time.monotonic()
        if count != last:
            last, stable_since = count, now
        if count >= min_meshes and now - stable_since >= settle:
            break
        if now > deadline:
            raise ScreenshotError(
                f"{url}: {count} meshes after {timeout:g} s, expected {min_meshes}"
            )
        await asyncio.sleep(0.2)
    if then is not None:
        result = await call("Runtime.evaluate", expression=then, awaitPromise=True)
        if "exceptionDetails" in result:
            raise ScreenshotError(f"{url}: {then!r} failed: {result['exceptionDetails']}")
        await call("Runtime.evaluate", expression=TWO_FRAMES, awaitPromise=True)
    shot = await call("Page.captureScreenshot", format="png")
    connection.close()
    return base64.b64decode(shot["data"])


def screenshot(url: str, path: Path, min_meshes: int = 1, timeout: float = 90.0, settle: float = 1.5,
               size: tuple[int, int] = (800, 600), then: str | None = None) -> Path:  # fmt: skip
    """Load ``url`` in headless Chromium, wait for at least ``min_meshes`` meshes, save a PNG.

    Args:
        url: An http:// page of a Meshcat server, or the file:// URI of an exported page.
        path: Where to write the PNG.
        min_meshes: Wait until the scene holds this many meshes and lines, and has settled.
        timeout: Give up after this long [s].  settle: how long the count must hold still [s].
        size: Window size in pixels.
        then: JavaScript to run once the scene has settled, before the capture (its promise
            awaited), e.g. :func:`at_time` to show an exported page's animation at one instant.

    Raises:
        ScreenshotError: no Chromium, or the scene did not appear in time.
    """
    if chromium() is None:
        raise ScreenshotError("no chromium on the PATH (Debian: apt-get install chromium)")
    port = free_port()
    profile = tempfile.mkdtemp(prefix="nnac-chromium-")
    process = subprocess.Popen(
        [chromium(), *FLAGS, f"--user-data-dir={profile}", f"--remote-debugging-port={port}",
         f"--window-size={size[0]},{size[1]}", "about:blank"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 30
        while True:
            try:
                with urllib.request.urlopen(
                    f"http://127.0.0.1:{port}/json/list", timeout=2
                ) as reply:
                    pages = [t for t in json.load(reply) if t.get("type") == "page"]
                if pages:
                    break
            except OSError:
                pass
            if time.monotonic() > deadline:
                raise ScreenshotError("Chromium's DevTools endpoint did not come up")
            time.sleep(0.2)
        png = asyncio.run(
            _capture(pages[0]["webSocketDebuggerUrl"], url, min_meshes, timeout, settle, then)
        )
    finally:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
        shutil.rmtree(profile, ignore_errors=True)
    path.write_bytes(png)
    return path


def at_time(seconds: float) -> str:
    """JavaScript that stops a Meshcat page's animation at ``seconds`` [s] of simulated time (for
    :func:`screenshot`'s ``then``)."""
    return f"viewer.animator.pause(); viewer.animator.seek({float(seconds)!r}); 1"


def read_png(path: Path) -> np.ndarray:
    """A PNG as an (H, W, 3) uint8 array (for comparing screenshots)."""
    from PIL import Image

    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"))
