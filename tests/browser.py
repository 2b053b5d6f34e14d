"""A real headless Chromium driven over the DevTools protocol on a pipe (no extra packages, no network port).

``--remote-debugging-pipe`` makes Chromium read protocol commands on its fd 3 and write replies and events
on its fd 4, one JSON message per NUL-terminated chunk.  :func:`open_page` loads a file and returns what
a test needs: the browser's console errors and exceptions, every request it made, the state of each
image, the page's title and section ids, and a full-page screenshot (PNG bytes).
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--remote-debugging-pipe", "--window-size=1280,1000", "--hide-scrollbars")
#: a guard against a hung browser (not a speed assertion)
GUARD_S = 120.0


def chromium() -> str | None:
    """The Chromium executable on the PATH (Debian names it ``chromium``), or None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        exe = shutil.which(name)
        if exe:
            return exe
    return None


@dataclass
class PageResult:
    title: str
    section_ids: list[str]
    images: list[dict]
    console_errors: list[str]
    requests: list[str]
    screenshot: bytes
    size: tuple[int, int]
    text: str = ""
    failed_loads: list[str] = field(default_factory=list)


class _Browser:
    def __init__(self, exe: str, profile: str) -> None:
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()
        # copies above fd 10 (closed on exec), so that putting them on 3 and 4 cannot clobber each other
        hi_r = fcntl.fcntl(to_child_r, fcntl.F_DUPFD_CLOEXEC, 10)
        hi_w = fcntl.fcntl(from_child_w, fcntl.F_DUPFD_CLOEXEC, 10)

        def wire():            # in the child, before exec: its fd 3 reads our commands, fd 4 writes replies
            os.dup2(hi_r, 3)   # dup2 clears close-on-exec: these two survive the exec
            os.dup2(hi_w, 4)

        # close_fds=False: the parent's own descriptors are close-on-exec (Python's default) and 3, 4 must stay
        self.proc = subprocess.Popen([exe, *FLAGS, f"--user-data-dir={profile}", "about:blank"],
                                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL, close_fds=False, preexec_fn=wire)
        for fd in (to_child_r, from_child_w, hi_r, hi_w):
            os.close(fd)
        self._buf = b""
        self._id = 0
        self.events: list[dict] = []

    def _read_message(self, deadline: float) -> dict:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no answer from chromium")
            ready, _, _ = select.select([self._from_child], [], [], left)
            if ready:
                chunk = os.read(self._from_child, 1 << 20)
                if not chunk:
                    raise ConnectionError("chromium closed the pipe")
                self._buf += chunk
        msg, self._buf = self._buf.split(b"\0", 1)
        return json.loads(msg)

    def call(self, method: str, params: dict | None = None, session: str | None = None) -> dict:
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._to_child, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + GUARD_S
        while True:
            m = self._read_message(deadline)
            if m.get("id") == self._id:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            self.events.append(m)

    def wait_event(self, method: str, session: str) -> dict:
        for i, e in enumerate(self.events):
            if e.get("method") == method and e.get("sessionId") == session:
                return self.events.pop(i)
        deadline = time.monotonic() + GUARD_S
        while True:
            m = self._read_message(deadline)
            if m.get("method") == method and m.get("sessionId") == session:
                return m
            self.events.append(m)

    def close(self) -> None:
        try:
            self.call("Browser.close")
        except (OSError, RuntimeError, TimeoutError, ConnectionError):
            pass
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        for fd in (self._to_child, self._from_child):
            try:
                os.close(fd)
            except OSError:
                pass


def _value(b: _Browser, session: str, expr: str):
    r = b.call("Runtime.evaluate", {"expression": expr, "returnByValue": True, "awaitPromise": True}, session)
    if "exceptionDetails" in r:
        raise RuntimeError(f"{expr}: {r['exceptionDetails']}")
    return r["result"].get("value")


def open_page(path: Path, exe: str) -> PageResult:
    """Load ``path`` in headless Chromium; wait for the load event and for every image to decode."""
    with tempfile.TemporaryDirectory(prefix="lmict-chromium-") as profile:
        b = _Browser(exe, profile)
        try:
            target = b.call("Target.createTarget", {"url": "about:blank"})["targetId"]
            s = b.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
            for domain in ("Page", "Runtime", "Log", "Network"):
                b.call(f"{domain}.enable", {}, s)
            b.call("Page.navigate", {"url": path.resolve().as_uri()}, s)
            b.wait_event("Page.loadEventFired", s)
            _value(b, s, "Promise.all(Array.from(document.images).map(i => i.decode().catch(() => null)))")
            images = _value(b, s, "Array.from(document.images).map(i => ({complete: i.complete, "
                                  "width: i.naturalWidth, height: i.naturalHeight, alt: i.alt, "
                                  "scheme: i.currentSrc.split(':')[0]}))")
            title = _value(b, s, "document.title")
            ids = _value(b, s, "Array.from(document.querySelectorAll('section[id]')).map(e => e.id)")
            text = _value(b, s, "document.body.innerText")
            m = b.call("Page.getLayoutMetrics", {}, s)["cssContentSize"]
            w, h = int(m["width"]), int(m["height"])
            shot = b.call("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True,
                                                     "clip": {"x": 0, "y": 0, "width": w, "height": h,
                                                              "scale": 1}}, s)
            errors, requests, failed = [], [], []
            for e in b.events:
                meth, p = e.get("method"), e.get("params", {})
                if meth == "Runtime.exceptionThrown":
                    errors.append(str(p.get("exceptionDetails", {}).get("text")))
                elif meth == "Runtime.consoleAPICalled" and p.get("type") in ("error", "warning", "assert"):
                    errors.append(" ".join(str(a.get("value", a.get("description"))) for a in p.get("args", [])))
                elif meth == "Log.entryAdded" and p.get("entry", {}).get("level") in ("error", "warning"):
                    errors.append(p["entry"].get("text", ""))
                elif meth == "Network.requestWillBeSent":
                    requests.append(p["request"]["url"])
                elif meth == "Network.loadingFailed":
                    failed.append(p.get("errorText", ""))
            return PageResult(title=title, section_ids=ids, images=images, console_errors=errors,
                              requests=requests, screenshot=base64.b64decode(shot["data"]), size=(w, h), text=text,
                              failed_loads=failed)
        finally:
            b.close()
