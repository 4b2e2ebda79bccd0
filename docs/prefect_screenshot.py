"""Screenshot a page of the Prefect UI with headless Chromium over the DevTools protocol (real time).

    python docs/prefect_screenshot.py URL OUT.png [--wait 12] [--size 1600x1000] [--width 1100]
                                      [--click TEXT]

``chromium --screenshot --virtual-time-budget`` gives a blank page with "Can't connect to
Server API": virtual time runs the UI's request timeouts out before the local server answers.
This script opens ``URL`` in headless Chromium, waits ``--wait`` real seconds (the UI loads
the run, its logs and artifacts), optionally clicks the first element whose text is
``--click`` (a tab such as "Logs" or "Artifacts") and waits again, then writes the page as a
256-colour PNG ``--width`` pixels wide (README pictures stay small).  Dismisses the UI's
"V1 UI will be removed" banner and its "Join the Prefect Community" dialog first.

Needs Chromium, ``websockets`` and Pillow.  The README's pictures: a ``prefect server start``
with its own ``PREFECT_HOME`` on a free port, one ``ertchd run`` of a one-task tiny profile
against it, then this script on ``/runs/flow-run/<id>`` (with ``--click Logs`` and
``--click Artifacts``).
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import io
import json
import shutil
import socket
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

import websockets


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _page_ws(port: int, timeout: float = 30.0) -> str:
    t0 = time.monotonic()
    while True:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json") as r:
                pages = [p for p in json.load(r) if p.get("type") == "page"]
            if pages:
                return pages[0]["webSocketDebuggerUrl"]
        except OSError:
            pass
        if time.monotonic() - t0 > timeout:
            raise TimeoutError("Chromium's DevTools endpoint did not come up")
        time.sleep(0.3)


async def _shoot(ws_url: str, url: str, wait: float, clicks: list[str]) -> bytes:
    async with websockets.connect(ws_url, max_size=64 << 20) as ws:
        ids = iter(range(1, 10_000))

        async def call(method: str, **params: object) -> dict:
            n = next(ids)
            await ws.send(json.dumps({"id": n, "method": method, "params": params}))
            while True:
                msg = json.loads(await ws.recv())
                if msg.get("id") == n:
                    return msg.get("result", {})

        async def click(text: str) -> None:
            js = ("(() => { const t = " + json.dumps(text) + ";"
                  " const els = [...document.querySelectorAll('button, a, [role=tab], li')]"
                  ".filter(e => e.textContent.trim() === t); if (els.length) { els[0].click(); return true; }"
                  " return false; })()")
            res = await call("Runtime.evaluate", expression=js, returnByValue=True)
            if not res.get("result", {}).get("value"):
                raise SystemExit(f"no element with the text {text!r} on {url}")

        await call("Page.enable")
        await call("Page.navigate", url=url)
        await asyncio.sleep(wait)
        await call("Runtime.evaluate", expression="[...document.querySelectorAll('button')]"
                   ".filter(b => ['Dismiss', 'Skip'].includes(b.textContent.trim())).forEach(b => b.click())")
        await asyncio.sleep(1.0)
        for text in clicks:
            await click(text)
            await asyncio.sleep(wait / 2)
        shot = await call("Page.captureScreenshot", format="png")
        return base64.b64decode(shot["data"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("url")
    ap.add_argument("out", type=Path)
    ap.add_argument("--wait", type=float, default=12.0, help="real seconds for the page to load")
    ap.add_argument("--size", default="1600x1000")
    ap.add_argument("--width", type=int, default=1100, help="width of the written PNG")
    ap.add_argument("--click", action="append", default=[], help="click the element with this text")
    args = ap.parse_args()
    from PIL import Image

    browser = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
    if browser is None:
        raise SystemExit("no Chromium found; apt-get install -y chromium")
    w, h = (int(v) for v in args.size.split("x"))
    port = _free_port()
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.Popen([browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                                 f"--window-size={w},{h}", f"--remote-debugging-port={port}",
                                 f"--user-data-dir={profile}", "about:blank"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            png = asyncio.run(_shoot(_page_ws(port), args.url, args.wait, args.click))
        finally:
            proc.terminate()
            proc.wait(timeout=10)
    img = Image.open(io.BytesIO(png)).convert("RGB")
    img = img.resize((args.width, round(img.height * args.width / img.width)), Image.LANCZOS)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    img.quantize(256).save(args.out, optimize=True)
    print(f"{args.out}: {img.width} x {img.height}")


if __name__ == "__main__":
    main()
