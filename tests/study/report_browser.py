#!/usr/bin/env python3
"""Load a report.html in headless Chromium through the DevTools protocol and check it.

Usage: report_browser.py CHROMIUM PAGE.html SCREENSHOT.png

Fails (exit 1, the reasons on stderr) on any console error or uncaught exception, any image
that did not load (or none at all), and any request that leaves the page (every URL must be
file: or data:). Saves a screenshot of the top of the page and checks that it is not blank
(its pixels are not all one colour). Prints a JSON summary on stdout.

Standard library only (no pip install anywhere): a minimal WebSocket client (RFC 6455: the
handshake, masked text frames out, unmasked frames in) is enough for the protocol's JSON
messages on the loopback interface, and a minimal PNG decoder (zlib and the five scanline
filters) for the blank check.
"""

import base64
import json
import os
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import time
import zlib


class WebSocket:
    def __init__(self, url):
        assert url.startswith("ws://"), url
        hostport, _, path = url[5:].partition("/")
        host, _, port = hostport.partition(":")
        self.sock = socket.create_connection((host, int(port)), timeout=30)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall(
            (
                f"GET /{path} HTTP/1.1\r\nHost: {hostport}\r\nUpgrade: websocket\r\n"
                f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
            ).encode()
        )
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise RuntimeError("websocket handshake: connection closed")
            head += chunk
        status = head.split(b"\r\n", 1)[0]
        if b" 101 " not in status:
            raise RuntimeError(f"websocket handshake refused: {status!r}")
        self.buf = head.split(b"\r\n\r\n", 1)[1]

    def send(self, text):
        data = text.encode()
        n = len(data)
        if n < 126:
            header = struct.pack("!BB", 0x81, 0x80 | n)
        elif n < 65536:
            header = struct.pack("!BBH", 0x81, 0x80 | 126, n)
        else:
            header = struct.pack("!BBQ", 0x81, 0x80 | 127, n)
        mask = os.urandom(4)
        self.sock.sendall(header + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    def _read(self, n):
        while len(self.buf) < n:
            chunk = self.sock.recv(1 << 20)
            if not chunk:
                raise RuntimeError("websocket closed")
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def recv(self):
        message = b""
        while True:
            b0, b1 = self._read(2)
            n = b1 & 0x7F
            if n == 126:
                (n,) = struct.unpack("!H", self._read(2))
            elif n == 127:
                (n,) = struct.unpack("!Q", self._read(8))
            payload = self._read(n)
            opcode = b0 & 0x0F
            if opcode == 0x8:
                raise RuntimeError("websocket closed by the browser")
            if opcode in (0x9, 0xA):  # ping / pong: not used by the protocol's client side
                continue
            message += payload
            if b0 & 0x80:
                return message.decode()


def png_pixels_all_one_colour(data):
    """True when every pixel of the PNG `data` has the same value (8-bit, non-interlaced)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, width, height, bpp = 8, b"", 0, 0, 0
    while pos < len(data):
        (length,) = struct.unpack("!I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour, _, _, interlace = struct.unpack("!IIBBBBB", body)
            assert depth == 8 and interlace == 0, "only 8-bit non-interlaced PNGs"
            bpp = {0: 1, 2: 3, 4: 2, 6: 4}[colour]
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    raw = zlib.decompress(idat)
    stride = width * bpp
    prev = bytearray(stride)
    first = None
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 0xFF
            elif f == 2:
                line[i] = (line[i] + b) & 0xFF
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 0xFF
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pr = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pr) & 0xFF
        if first is None:
            first = bytes(line[:bpp])
        if line != bytearray(first * width):
            return False
        prev = line
    return True


def main():
    chromium, page, shot = sys.argv[1], os.path.abspath(sys.argv[2]), sys.argv[3]
    profile = tempfile.mkdtemp(prefix="paquad-chromium-")
    # Chromium's own log (not the page's console): a file, so that a full pipe never blocks it.
    log = open(os.path.join(profile, "chromium.log"), "wb")
    proc = subprocess.Popen(
        [
            chromium,
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-extensions",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--remote-debugging-port=0",
            "--remote-allow-origins=*",
            f"--user-data-dir={profile}",
            "--window-size=1280,1000",
            "about:blank",
        ],
        stdout=subprocess.DEVNULL,
        stderr=log,
    )
    problems, info = [], {}
    try:
        port_file = os.path.join(profile, "DevToolsActivePort")
        deadline = time.time() + 60
        while not os.path.exists(port_file) or not open(port_file).read().strip():
            if time.time() > deadline or proc.poll() is not None:
                err = open(os.path.join(profile, "chromium.log"), errors="replace").read()
                raise RuntimeError(f"chromium did not start its DevTools server: {err[-2000:]}")
            time.sleep(0.1)
        port, browser_path = open(port_file).read().split("\n")[:2]
        ws = WebSocket(f"ws://127.0.0.1:{port}{browser_path}")
        ids = iter(range(1, 1 << 30))
        session = None

        def call(method, params=None, wait=True):
            i = next(ids)
            msg = {"id": i, "method": method, "params": params or {}}
            if session:
                msg["sessionId"] = session
            ws.send(json.dumps(msg))
            while wait:
                m = json.loads(ws.recv())
                if m.get("id") == i:
                    if "error" in m:
                        raise RuntimeError(f"{method}: {m['error']}")
                    return m.get("result", {})
                handle(m)

        loaded = []

        def handle(m):
            method, p = m.get("method"), m.get("params", {})
            if method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                problems.append("console error: " + " ".join(str(a.get("value", a.get("description"))) for a in p.get("args", [])))
            elif method == "Runtime.exceptionThrown":
                problems.append("exception: " + json.dumps(p.get("exceptionDetails", {}))[:500])
            elif method == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                problems.append("log error: " + p["entry"].get("text", "") + " " + p["entry"].get("url", ""))
            elif method == "Network.requestWillBeSent":
                url = p.get("request", {}).get("url", "")
                if not (url.startswith("file:") or url.startswith("data:")):
                    problems.append("request outside the page: " + url[:200])
            elif method == "Network.loadingFailed":
                problems.append("failed to load: " + json.dumps(p)[:300])
            elif method == "Page.loadEventFired":
                loaded.append(True)

        target = call("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            call(f"{domain}.enable")
        call("Emulation.setDeviceMetricsOverride", {"width": 1280, "height": 1000, "deviceScaleFactor": 1, "mobile": False})
        call("Page.navigate", {"url": "file://" + page})
        deadline = time.time() + 60
        while not loaded:
            if time.time() > deadline:
                raise RuntimeError("the page did not finish loading in 60 s")
            handle(json.loads(ws.recv()))
        # Let late console messages arrive (images decode asynchronously).
        check = (
            "new Promise(r => setTimeout(() => r(JSON.stringify({"
            "images: document.images.length,"
            "broken: Array.from(document.images).filter(i => !i.complete || i.naturalWidth === 0).map(i => i.alt),"
            "tables: document.querySelectorAll('table').length,"
            "figures: document.querySelectorAll('figure').length,"
            "title: document.title})), 500))"
        )
        r = call("Runtime.evaluate", {"expression": check, "awaitPromise": True, "returnByValue": True})
        info = json.loads(r["result"]["value"])
        if info["images"] == 0:
            problems.append("no image on the page")
        for alt in info["broken"]:
            problems.append("broken image: " + alt)
        png = base64.b64decode(call("Page.captureScreenshot", {"format": "png"})["data"])
        os.makedirs(os.path.dirname(os.path.abspath(shot)), exist_ok=True)
        with open(shot, "wb") as f:
            f.write(png)
        info["screenshot_bytes"] = len(png)
        if png_pixels_all_one_colour(png):
            problems.append("the screenshot is blank (one colour)")
        session = None
        try:
            call("Browser.close", wait=False)
        except Exception:
            pass
    finally:
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()
        shutil.rmtree(profile, ignore_errors=True)
    info["problems"] = problems
    print(json.dumps(info))
    if problems:
        for p in problems:
            print("report_browser: " + p, file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
