"""A tiny Chrome DevTools Protocol client over ``--remote-debugging-pipe`` (stdlib only).

Opens a page in headless chromium, waits for the load event, and returns the console
errors, the uncaught exceptions, the failed resource loads, every ``<img>``'s
``complete``/``naturalWidth``, and a PNG screenshot. No websocket package is needed: with
``--remote-debugging-pipe`` chromium reads CDP messages from fd 3 and writes to fd 4, each
message JSON terminated by NUL.
"""

from __future__ import annotations

import base64
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

CHROMIUM_CANDIDATES = ("/usr/bin/chromium", "chromium", "chromium-browser", "google-chrome")


def find_chromium() -> str | None:
    """Path of a chromium binary, or None."""
    for c in CHROMIUM_CANDIDATES:
        p = shutil.which(c)
        if p:
            return p
    return None


class CDPPipe:
    def __init__(self, binary: str, timeout: float = 60.0):
        self.timeout = timeout
        self.profile = tempfile.mkdtemp(prefix="labkit-chromium-")
        to_r, self._w = os.pipe()   # we write, chromium reads on fd 3
        self._r, from_w = os.pipe()  # chromium writes on fd 4, we read

        def _child_fds():
            # dup first: os.pipe() fds are close-on-exec and may already be 3 or 4.
            a, b = os.dup(to_r), os.dup(from_w)
            os.dup2(a, 3)
            os.dup2(b, 4)

        self.proc = subprocess.Popen(
            [binary, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
             "--no-first-run", "--disable-background-networking", "--disable-component-update",
             "--disable-sync", "--disable-extensions", "--hide-scrollbars",
             f"--user-data-dir={self.profile}", "--remote-debugging-pipe", "about:blank"],
            preexec_fn=_child_fds, close_fds=False, stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        os.close(to_r)
        os.close(from_w)
        self._buf = b""
        self._id = 0
        self.events: list[dict] = []

    def _recv(self, deadline: float) -> dict:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("chromium did not answer in time")
            ready, _, _ = select.select([self._r], [], [], left)
            if ready:
                chunk = os.read(self._r, 1 << 20)
                if not chunk:
                    raise EOFError("chromium closed the debugging pipe")
                self._buf += chunk
        msg, self._buf = self._buf.split(b"\0", 1)
        return json.loads(msg)

    def call(self, method: str, params: dict | None = None, session: str | None = None):
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + self.timeout
        while True:
            m = self._recv(deadline)
            if m.get("id") == self._id:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            self.events.append(m)

    def wait_event(self, method: str):
        deadline = time.monotonic() + self.timeout
        while not any(e.get("method") == method for e in self.events):
            self.events.append(self._recv(deadline))

    def close(self):
        try:
            self.call("Browser.close")
        except (OSError, EOFError, TimeoutError, RuntimeError):
            pass
        try:
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._w)
        os.close(self._r)
        shutil.rmtree(self.profile, ignore_errors=True)


def load_page(path, screenshot: Path, binary: str | None = None, width: int = 1280,
              height: int = 900) -> dict:
    """Load ``path`` (a local HTML file) headless and report what a reader would see.

    Returns
    -------
    dict
        ``console_errors`` (console.error / console.assert messages and log entries of
        level error, e.g. a resource that failed to load), ``exceptions`` (uncaught),
        ``images`` (list of {src, complete, natural_width}), ``title``, ``text_length``,
        and ``screenshot`` (the PNG path, full page).
    """
    binary = binary or find_chromium()
    cdp = CDPPipe(binary)
    try:
        target = cdp.call("Target.createTarget", {"url": "about:blank"})
        session = cdp.call("Target.attachToTarget",
                           {"targetId": target["targetId"], "flatten": True})["sessionId"]
        for domain in ("Page.enable", "Runtime.enable", "Log.enable"):
            cdp.call(domain, session=session)
        cdp.call("Emulation.setDeviceMetricsOverride",
                 {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False},
                 session=session)
        cdp.call("Page.navigate", {"url": Path(path).resolve().as_uri()}, session=session)
        cdp.wait_event("Page.loadEventFired")
        js = ("JSON.stringify({title: document.title, text: document.body.innerText.length,"
              " images: Array.from(document.images).map(i => ({src: i.src.slice(0, 40),"
              " complete: i.complete, natural_width: i.naturalWidth}))})")
        info = json.loads(cdp.call("Runtime.evaluate", {"expression": js, "returnByValue": True},
                                   session=session)["result"]["value"])
        shot = cdp.call("Page.captureScreenshot",
                        {"format": "png", "captureBeyondViewport": True}, session=session)
        screenshot = Path(screenshot)
        screenshot.parent.mkdir(parents=True, exist_ok=True)
        screenshot.write_bytes(base64.b64decode(shot["data"]))
        errors, exceptions = [], []
        for e in cdp.events:
            m, p = e.get("method"), e.get("params", {})
            if m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                errors.append(" ".join(str(a.get("value", a.get("description", "")))
                                       for a in p.get("args", [])))
            elif m == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                errors.append(p["entry"].get("text", "") + " " + p["entry"].get("url", ""))
            elif m == "Runtime.exceptionThrown":
                exceptions.append(p.get("exceptionDetails", {}).get("text", ""))
    finally:
        cdp.close()
    return {"console_errors": errors, "exceptions": exceptions, "images": info["images"],
            "title": info["title"], "text_length": info["text"], "screenshot": screenshot}
