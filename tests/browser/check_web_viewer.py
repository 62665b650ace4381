"""End-to-end check: `sloshval view FILE --web` renders the recording in a real browser.

    python tests/browser/check_web_viewer.py [--rrd FILE] [--out DIR] [--wait S]

Serves FILE (by default a validation recording made here: one real case, scipy against
scipy-eq14)
with `sloshval view --web`, opens the printed address in headless Chromium driven over the
DevTools protocol (a WebSocket client written on the standard library below), takes
screenshots until the page has settled (the recording streams in for a while), and checks the
last one is not blank: enough spread of brightness, enough distinct colours, and pixels in the
colours of the recorded engines (which only the drawn data has, not the viewer's own
interface), in the time-series column too.

Writes DIR/web_viewer.png and DIR/web_viewer.json (the pixel statistics). Exit 0 when the
screenshot passes, 1 when it does not, 2 when the check could not run (no Chromium...).
"""

from __future__ import annotations

import argparse
import base64
import hashlib
import io
import json
import os
import re
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent

# Chromium flags that render WebGL/WebGPU in a headless container (software GL through
# SwiftShader); the rest keep a throwaway profile quiet and offline.
CHROMIUM_FLAGS = (
    "--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
    "--disable-default-apps", "--disable-extensions", "--mute-audio", "--hide-scrollbars",
)


class CheckError(Exception):
    """The check could not run (exit 2)."""


# ------------------------------------------------------------------ a minimal WebSocket client (RFC 6455)
class WebSocket:
    """Text-frame WebSocket client over a plain TCP socket: enough for the DevTools protocol."""

    GUID = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11"

    def __init__(self, url: str, timeout: float = 30.0):
        u = urllib.parse.urlsplit(url)
        if u.scheme != "ws":
            raise CheckError(f"only ws:// DevTools addresses are supported, got {url!r}")
        self.sock = socket.create_connection((u.hostname, u.port or 80), timeout=timeout)
        key = base64.b64encode(os.urandom(16)).decode()
        path = u.path + (f"?{u.query}" if u.query else "")
        request = (f"GET {path} HTTP/1.1\r\nHost: {u.hostname}:{u.port}\r\nUpgrade: websocket\r\n"
                   f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n")
        self.sock.sendall(request.encode())
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise CheckError("DevTools closed the connection during the WebSocket handshake")
            head += chunk
        head, self.buffer = head.split(b"\r\n\r\n", 1)
        lines = head.decode("latin-1").split("\r\n")
        if " 101 " not in lines[0] + " ":
            raise CheckError(f"WebSocket handshake refused: {lines[0]!r}")
        accept = base64.b64encode(hashlib.sha1((key + self.GUID).encode()).digest()).decode()
        headers = {k.strip().lower(): v.strip() for k, v in (ln.split(":", 1) for ln in lines[1:] if ":" in ln)}
        if headers.get("sec-websocket-accept") != accept:
            raise CheckError("WebSocket handshake: wrong Sec-WebSocket-Accept")

    def _read(self, n: int) -> bytes:
        while len(self.buffer) < n:
            chunk = self.sock.recv(max(65536, n - len(self.buffer)))
            if not chunk:
                raise CheckError("DevTools closed the WebSocket")
            self.buffer += chunk
        out, self.buffer = self.buffer[:n], self.buffer[n:]
        return out

    def _send_frame(self, opcode: int, payload: bytes) -> None:
        head = bytes([0x80 | opcode])
        n = len(payload)
        if n < 126:
            head += bytes([0x80 | n])
        elif n < 1 << 16:
            head += bytes([0x80 | 126]) + struct.pack("!H", n)
        else:
            head += bytes([0x80 | 127]) + struct.pack("!Q", n)
        mask = os.urandom(4)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload)) if n < 4096 else _mask(payload, mask)
        self.sock.sendall(head + mask + masked)

    def send(self, text: str) -> None:
        self._send_frame(0x1, text.encode())

    def recv(self) -> str:
        parts = []
        while True:
            b0, b1 = self._read(2)
            opcode, n = b0 & 0x0F, b1 & 0x7F
            if n == 126:
                n = struct.unpack("!H", self._read(2))[0]
            elif n == 127:
                n = struct.unpack("!Q", self._read(8))[0]
            mask = self._read(4) if b1 & 0x80 else None
            payload = self._read(n)
            if mask:
                payload = _mask(payload, mask)
            if opcode == 0x9:  # ping
                self._send_frame(0xA, payload)
                continue
            if opcode == 0x8:
                raise CheckError("DevTools closed the WebSocket")
            if opcode in (0x0, 0x1, 0x2):
                parts.append(payload)
                if b0 & 0x80:
                    return b"".join(parts).decode()

    def close(self) -> None:
        try:
            self._send_frame(0x8, b"")
        except OSError:
            pass
        self.sock.close()


def _mask(payload: bytes, mask: bytes) -> bytes:
    n = len(payload)
    key = (mask * (n // 4 + 1))[:n]
    return (int.from_bytes(payload, "little") ^ int.from_bytes(key, "little")).to_bytes(n, "little")


class DevTools:
    """Commands over one page's DevTools WebSocket; events are kept aside."""

    def __init__(self, ws_url: str):
        self.ws = WebSocket(ws_url)
        self.next_id = 0
        self.events: list[dict] = []

    def call(self, method: str, timeout: float = 60.0, **params):
        self.next_id += 1
        self.ws.sock.settimeout(timeout)
        self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == self.next_id:
                if "error" in msg:
                    raise CheckError(f"DevTools {method} failed: {msg['error']}")
                return msg.get("result", {})
            self.events.append(msg)

    def close(self):
        self.ws.close()


# ------------------------------------------------------------------ processes
def _make_recording(path: Path) -> None:
    """A validation recording of one real case: the linearised eq. 14 against the full eqs. 8-9,
    decided and reported by the same machinery as `sloshval validate`."""
    sys.path.insert(0, str(ROOT))
    import numpy as np
    from scipy.linalg import eigh

    from sloshval import DimensionlessParams, matrix_B, matrix_K, simulate
    from sloshval.validation.cases import Case, Measurement, Result, decide
    from sloshval.viz.recording import record_validation

    p = DimensionlessParams()

    def _linear_frequencies(base):
        # the rig's two linear natural frequencies against nu: K w = omega^2 B w (walls off)
        nus = np.linspace(0.2, 2.0, 91)
        w = np.array([np.sqrt(eigh(matrix_K(base.replace(nu=nu)), matrix_B(base.replace(nu=nu)),
                                   eigvals_only=True)) for nu in nus])
        return {"omega_1(nu)": (nus, w[:, 0]), "omega_2(nu)": (nus, w[:, 1])}

    def run(quick: bool) -> Measurement:
        full = simulate(p, [0.0, 0.0], [0.6, 0.0], 60.0)
        lin = simulate(p, [0.0, 0.0], [0.6, 0.0], 60.0, engine="scipy-eq14")
        err = float(lin.max_error(full).max())
        amp = [full.amplitude(0), lin.amplitude(0)]
        return Measurement(measured=amp[1], expected=amp[0], error=err,
                           trajectories={"scipy": full, "scipy-eq14": lin},
                           curves=_linear_frequencies(p), axes=("nu = omega_L/omega_l", "linear frequency (per unit t_bar)"))

    case = Case(id="eq14-vs-full", figure="cross-check", title="linearised eq. 14 against the full eqs. 8-9",
                engines=("scipy", "scipy-eq14"), quantity="max |x| difference over 60 t_bar", tolerance=0.1,
                reason="theta0 = 0.1: linearisation errors of order theta0^2 grow with the run", run=run)
    start = time.perf_counter()
    m = case.run(False)
    status, note = decide(case, m)
    result = Result(case=case, measurement=m, status=status, note=note, wall_s=time.perf_counter() - start)
    report = {"cases": [result.as_dict()]}
    record_validation(path, report, {case.id: m.trajectories}, {case.id: m.curves})


def _find_chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        found = shutil.which(name)
        if found:
            return found
    raise CheckError("no Chromium found: `make browser-check` installs Debian's chromium "
                     "(apt-get install -y chromium)")


def _stop(proc: subprocess.Popen, sig=signal.SIGTERM, grace: float = 10.0) -> int | None:
    """Stop ``proc``'s process group with ``sig``, then SIGTERM, then SIGKILL; None if it had to be killed."""
    for s in dict.fromkeys((sig, signal.SIGTERM)):
        if proc.poll() is not None:
            return proc.returncode
        try:
            os.killpg(proc.pid, s)
        except ProcessLookupError:
            return proc.wait()
        try:
            return proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            continue
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    return None


def _serve(rrd: Path, log) -> tuple[subprocess.Popen, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    sloshval = BIN / "sloshval"
    argv = [str(sloshval) if sloshval.exists() else sys.executable, *([] if sloshval.exists() else ["-m", "sloshval"]),
            "view", str(rrd), "--web", "--port", "0"]
    # SIGINT back to its default in the child, so that its Ctrl-C handler is installed even when
    # this script runs where SIGINT is ignored (a background job)
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=log, text=True, env=env, start_new_session=True,
                            cwd=str(ROOT), preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    line = proc.stdout.readline()
    m = re.search(r"open (http://127\.0\.0\.1:\d+/\S+)", line)
    if not m:
        _stop(proc)
        raise CheckError(f"`sloshval view --web` printed no address: {line!r}")
    return proc, m.group(1)


def _chromium(binary: str, profile: Path, size: tuple[int, int], log) -> tuple[subprocess.Popen, int]:
    argv = [binary, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", "--remote-debugging-port=0",
            "--remote-debugging-address=127.0.0.1", f"--window-size={size[0]},{size[1]}", "about:blank"]
    proc = subprocess.Popen(argv, stdout=log, stderr=log, stdin=subprocess.DEVNULL, start_new_session=True)
    port_file = profile / "DevToolsActivePort"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if port_file.exists():
            text = port_file.read_text().split()
            if text:
                return proc, int(text[0])
        if proc.poll() is not None:
            raise CheckError(f"Chromium exited with status {proc.returncode} before DevTools came up")
        time.sleep(0.2)
    _stop(proc)
    raise CheckError("Chromium's DevTools did not come up within 60 s")


def _page_ws(port: int) -> str:
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as resp:
        targets = json.load(resp)
    pages = [t for t in targets if t.get("type") == "page" and t.get("webSocketDebuggerUrl")]
    if not pages:
        raise CheckError(f"Chromium shows no page target: {targets!r}")
    return pages[0]["webSocketDebuggerUrl"]


# ------------------------------------------------------------------ pixels
def _pixels(png: bytes):
    import numpy as np
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)


def _near(img, colour, tol: int) -> int:
    import numpy as np

    return int(np.sum(np.all(np.abs(img - np.array(colour)) <= tol, axis=-1)))


#: Where the time series of the default run layout sit (its middle column, column shares 3:3:2),
#: as fractions of the width and height of the page.
SERIES_REGION = ((0.40, 0.72), (0.10, 0.80))


def pixel_stats(png: bytes, colours: dict[str, tuple[int, int, int]], previous=None, tol: int = 40) -> dict:
    """Brightness spread, distinct colours, pixels near each engine colour (everywhere and in the
    series column), and the share of pixels changed since the ``previous`` screenshot."""
    import numpy as np

    img = _pixels(png)
    h, w, _ = img.shape
    lum = 0.299 * img[..., 0] + 0.587 * img[..., 1] + 0.114 * img[..., 2]
    q = (img >> 3).reshape(-1, 3)
    codes = (q[:, 0] << 10) | (q[:, 1] << 5) | q[:, 2]
    values, counts = np.unique(codes, return_counts=True)
    (x0, x1), (y0, y1) = SERIES_REGION
    series = img[int(y0 * h):int(y1 * h), int(x0 * w):int(x1 * w)]
    changed = None
    if previous is not None and previous.shape == img.shape:
        changed = float(np.mean(np.max(np.abs(img - previous), axis=-1) > 24))
    return {
        "width": int(w), "height": int(h),
        "luminance_mean": float(lum.mean()), "luminance_std": float(lum.std()),
        "distinct_colours_5bit": int(values.size),
        "modal_colour_fraction": float(counts.max() / codes.size),
        "pixels_near_engine_colour": {name: _near(img, c, tol) for name, c in colours.items()},
        "series_pixels_near_engine_colour": {name: _near(series, c, tol) for name, c in colours.items()},
        "changed_since_previous": changed,
    }, img


def verdict(stats: dict, min_engine_pixels: int) -> list[str]:
    """Reasons the screenshot fails (empty when it passes)."""
    problems = []
    # A blank or single-colour page has a brightness spread near 0 and a handful of colours;
    # the viewer's own light interface alone has a few dozen 5-bit colours.
    if stats["luminance_std"] < 8.0:
        problems.append(f"brightness spread {stats['luminance_std']:.2f} < 8 (blank page)")
    if stats["distinct_colours_5bit"] < 64:
        problems.append(f"{stats['distinct_colours_5bit']} distinct colours < 64 (blank or flat page)")
    if stats["modal_colour_fraction"] > 0.97:
        problems.append(f"{stats['modal_colour_fraction']:.1%} of the pixels are one colour")
    for name, n in stats["pixels_near_engine_colour"].items():
        if n < min_engine_pixels:
            problems.append(f"only {n} pixels in the colour of `{name}` (< {min_engine_pixels}): its data is not drawn")
    first = next(iter(stats["series_pixels_near_engine_colour"].items()), None)
    if first is not None and first[1] < min_engine_pixels:
        problems.append(f"only {first[1]} pixels of `{first[0]}` in the time-series column: its series are not drawn")
    # the recording streams into the page for a while: judge a settled page (< 1% pixels changed)
    if stats["changed_since_previous"] is None:
        problems.append("no earlier screenshot to tell whether the page has settled")
    elif stats["changed_since_previous"] > 0.01:
        problems.append(f"{stats['changed_since_previous']:.1%} of the pixels changed in the last interval: still loading")
    return problems


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rrd", help="recording to show (default: a validation recording made here)")
    ap.add_argument("--out", default=str(ROOT / "build" / "browser-check"), help="folder for the PNG and JSON")
    ap.add_argument("--wait", type=float, default=25.0, help="seconds before the first screenshot (wasm load)")
    ap.add_argument("--interval", type=float, default=5.0, help="seconds between screenshots")
    ap.add_argument("--timeout", type=float, default=180.0, help="give up after this many seconds")
    ap.add_argument("--size", default="1600x1000", help="viewport WIDTHxHEIGHT")
    ap.add_argument("--min-engine-pixels", type=int, default=200)
    args = ap.parse_args(argv)
    try:
        size = tuple(int(v) for v in args.size.lower().split("x"))
        if len(size) != 2 or min(size) < 200:
            raise ValueError
    except ValueError:
        ap.error(f"--size must be WIDTHxHEIGHT with both >= 200, got {args.size!r}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log_path = out / "processes.log"
    sys.path.insert(0, str(ROOT))

    with tempfile.TemporaryDirectory(prefix="sloshval-browser-") as tmp, open(log_path, "w") as log:
        tmp = Path(tmp)
        rrd = Path(args.rrd) if args.rrd else tmp / "browser-check.rrd"
        server = browser = devtools = None
        try:
            if not args.rrd:
                _make_recording(rrd)
            elif not rrd.is_file():
                raise CheckError(f"--rrd {args.rrd!r} does not exist")
            from rerun.chunk import RrdReader

            from sloshval.viz.recording import engine_colour

            engines = sorted({c.entity_path.split("/")[-1] for c in RrdReader(str(rrd)).stream().to_chunks()
                              if re.search(r"/series/x1/[^/]+$", c.entity_path)}, key=lambda e: (e != "scipy", e))
            # only the first few engines' colours are looked for: the layout may not show all at once
            colours = {e: engine_colour(e, k) for k, e in enumerate(engines[:2])}
            binary = _find_chromium()
            server, address = _serve(rrd, log)
            print(f"viewer: {address}", flush=True)
            profile = tmp / "profile"
            profile.mkdir()
            browser, port = _chromium(binary, profile, size, log)
            devtools = DevTools(_page_ws(port))
            devtools.call("Page.enable")
            devtools.call("Emulation.setDeviceMetricsOverride", width=size[0], height=size[1], deviceScaleFactor=1,
                          mobile=False)
            devtools.call("Page.navigate", url=address)
            start = time.monotonic()
            time.sleep(args.wait)
            shots, previous = [], None
            while True:
                png = base64.b64decode(devtools.call("Page.captureScreenshot", format="png")["data"])
                stats, previous = pixel_stats(png, colours, previous)
                stats["seconds_after_navigation"] = round(time.monotonic() - start, 1)
                problems = verdict(stats, args.min_engine_pixels)
                shots.append(stats)
                print(f"screenshot at {stats['seconds_after_navigation']:.0f} s: "
                      f"{'ok' if not problems else '; '.join(problems)}", flush=True)
                if not problems or time.monotonic() - start > args.timeout:
                    break
                time.sleep(args.interval)
            (out / "web_viewer.png").write_bytes(png)
            info = devtools.call("Runtime.evaluate", expression="JSON.stringify({title: document.title, "
                                 "canvases: [...document.querySelectorAll('canvas')].map(c => [c.width, c.height])})",
                                 returnByValue=True)
            page = json.loads(info.get("result", {}).get("value", "{}"))
            report = {"address": address, "recording": str(rrd) if args.rrd else "made by the check",
                      "engines": engines, "colours": colours, "page": page, "screenshots": shots,
                      "problems": problems, "chromium_flags": list(CHROMIUM_FLAGS)}
            (out / "web_viewer.json").write_text(json.dumps(report, indent=2))
        except CheckError as exc:
            print(f"browser-check: cannot run: {exc}", file=sys.stderr)
            return 2
        finally:
            if devtools is not None:
                try:
                    devtools.call("Browser.close", timeout=5)
                except (CheckError, OSError):
                    pass
                devtools.close()
            if browser is not None:
                _stop(browser)
            if server is not None:
                # Ctrl-C, as a user would stop it: `sloshval view` then stops its viewer child
                status = _stop(server, sig=signal.SIGINT, grace=20.0)
                if status != 0:
                    print(f"browser-check: `sloshval view` ended with status {status} on Ctrl-C", file=sys.stderr)
    print(f"screenshot: {out / 'web_viewer.png'} ({stats['width']}x{stats['height']}, "
          f"brightness spread {stats['luminance_std']:.1f}, {stats['distinct_colours_5bit']} colours, "
          f"engine pixels {stats['pixels_near_engine_colour']}, in the series column "
          f"{stats['series_pixels_near_engine_colour']})")
    if problems:
        print("browser-check: FAIL: " + "; ".join(problems), file=sys.stderr)
        return 1
    print("browser-check: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
