"""Open a recording in rerun: the native viewer where a display exists, else the web viewer.

The web viewer is served on 127.0.0.1 only (rerun binds every interface unless told), with
its gRPC proxy on a free port of its own, so two viewers on one machine do not collide.
The viewer runs as a child process in its own session; stopping (Ctrl-C, SIGTERM) stops
that child and everything it started, then returns.
"""

from __future__ import annotations

import ctypes
import importlib.util
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.parse
from pathlib import Path

from sloshval.core.errors import InputError

__all__ = ["rerun_executable", "has_display", "free_port", "web_address", "native_command", "web_command",
           "ViewerProcess", "view", "HOST"]

HOST = "127.0.0.1"
#: the first bytes of every rerun recording file (rerun's "RRF" header, format version 2)
RRD_MAGIC = b"RRF2"
_PR_SET_PDEATHSIG = 1
_HOSTING = re.compile(r"Hosting a web-viewer at http://[^:/\s]+:(\d+)")
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def rerun_executable() -> str:
    """The rerun viewer binary shipped in the rerun-sdk wheel (not the Python wrapper script,
    which would stand between us and the process to stop)."""
    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin:
        binary = Path(spec.origin).with_name("rerun")
        if binary.is_file() and os.access(binary, os.X_OK):
            return str(binary)
    script = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    if not os.path.exists(script):
        raise FileNotFoundError("the rerun viewer is not installed: no `rerun_cli` package and no `rerun` "
                                "command (install rerun-sdk)")
    return script


def has_display(env=None) -> bool:
    env = os.environ if env is None else env
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


def free_port(host: str = HOST) -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def _check_port(port) -> int:
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise InputError(f"`port` must be an integer in [0, 65535] (0: any free port), got {port!r}")
    return port


def web_address(web_port: int, grpc_port: int) -> str:
    """The address to open: the web viewer page, pointed at the gRPC proxy that serves the file."""
    source = f"rerun+http://{HOST}:{grpc_port}/proxy"
    return f"http://{HOST}:{web_port}/?url={urllib.parse.quote(source, safe='')}"


def native_command(path) -> list[str]:
    return [rerun_executable(), os.fspath(path)]


def web_command(path, web_port: int, grpc_port: int) -> list[str]:
    return [rerun_executable(), os.fspath(path), "--serve-web", "--bind", HOST,
            "--web-viewer-port", str(web_port), "--port", str(grpc_port)]


def _check_file(path) -> Path:
    p = Path(os.fspath(path))
    if not p.exists():
        raise FileNotFoundError(f"recording {os.fspath(path)!r} does not exist")
    if not p.is_file():
        raise FileNotFoundError(f"recording {os.fspath(path)!r} is not a file")
    if p.suffix != ".rrd":
        raise InputError(f"recording {os.fspath(path)!r}: the file name must end in .rrd (a rerun recording)")
    try:
        with open(p, "rb") as fh:
            head = fh.read(len(RRD_MAGIC))
    except OSError as exc:
        raise InputError(f"recording {os.fspath(path)!r}: cannot read: {exc.strerror or exc}") from None
    if head != RRD_MAGIC:
        raise InputError(f"recording {os.fspath(path)!r} is not a rerun recording (it does not begin with rerun's "
                         f"{RRD_MAGIC.decode()} header; got {head!r})")
    return p


def _check_port_free(port: int) -> None:
    """Refuse at once a web-viewer port that something else holds (rerun would only say so in its log)."""
    if port == 0:
        return
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((HOST, port))
        except OSError as exc:
            raise RuntimeError(f"`--port {port}`: {HOST}:{port} is in use by another program "
                               f"({exc.strerror or exc}); choose another port, or 0 for any free one") from None


def _die_with_parent():
    """A ``preexec_fn``: the child gets SIGTERM when this process dies, even by SIGKILL (Linux prctl
    PR_SET_PDEATHSIG), so no viewer outlives the command that started it. Built before the fork."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        prctl = libc.prctl
    except (OSError, AttributeError):
        return None
    parent = os.getpid()

    def preexec():
        prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        if os.getppid() != parent:  # the parent died between fork and prctl
            os._exit(1)

    return preexec


def _listening(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.settimeout(0.2)
        return s.connect_ex((HOST, port)) == 0


class ViewerProcess:
    """A rerun viewer child process in its own session, with its output relayed to ``log``."""

    def __init__(self, argv: list[str], log=None, env=None):
        self.argv = argv
        self.log = sys.stderr if log is None else log
        self.lines: list[str] = []
        self._seen = threading.Condition()
        self.proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     start_new_session=True, env=env, text=True, errors="replace", bufsize=1,
                                     preexec_fn=_die_with_parent())
        self._reader = threading.Thread(target=self._relay, name="rerun-output", daemon=True)
        self._reader.start()

    def _relay(self):
        # a signal sent to the process may be delivered to any thread that does not block it; one
        # taken by this thread (blocked in read) leaves the main thread in waitpid, never
        # interrupted, and Ctrl-C is lost: this thread blocks SIGINT and SIGTERM
        if hasattr(signal, "pthread_sigmask"):
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        for line in self.proc.stdout:
            clean = _ANSI.sub("", line.rstrip("\n"))
            with self._seen:
                self.lines.append(clean)
                self._seen.notify_all()
            try:
                print(clean, file=self.log, flush=True)
            except (ValueError, OSError):  # our stderr went away: keep draining the pipe
                pass

    def wait_for(self, pattern: re.Pattern, timeout: float, stop: threading.Event | None = None):
        """The first match of ``pattern`` in the output, or None if the child exits, time runs out
        or ``stop`` is set."""
        deadline = time.monotonic() + timeout
        seen = 0
        with self._seen:
            while True:
                for line in self.lines[seen:]:
                    m = pattern.search(line)
                    if m:
                        return m
                seen = len(self.lines)
                left = deadline - time.monotonic()
                if left <= 0 or self.proc.poll() is not None or (stop is not None and stop.is_set()):
                    return None
                self._seen.wait(min(left, 0.2))

    def stop(self, grace: float = 5.0) -> int:
        """Stop the child and its process group: SIGTERM, then SIGKILL after ``grace`` seconds."""
        if self.proc.poll() is None:
            for sig in (signal.SIGTERM, signal.SIGKILL):
                try:
                    os.killpg(self.proc.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    self.proc.wait(timeout=grace)
                    break
                except subprocess.TimeoutExpired:
                    continue
        else:
            # the leader is gone; anything it left in its group goes too
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        self._reader.join(timeout=2.0)
        return self.proc.wait()


def view(path, web: bool | None = None, port: int = 9090, out=None, ready_timeout: float = 30.0) -> int:
    """Open ``path`` in rerun and block until the viewer exits or we are interrupted.

    ``web``: None picks the native viewer where DISPLAY or WAYLAND_DISPLAY is set, the web
    viewer otherwise. ``port``: the web viewer's HTTP port (0: any free one). The address to
    open is printed on ``out`` (stdout). Returns the exit status (0 after Ctrl-C).
    """
    out = sys.stdout if out is None else out
    file = _check_file(path)
    port = _check_port(port)
    use_web = (not has_display()) if web is None else bool(web)
    if use_web:
        _check_port_free(port)
    argv = web_command(file, port, free_port()) if use_web else native_command(file)
    # Ctrl-C (SIGINT) and SIGTERM only set a flag that the loops below look at: an exception raised
    # from a signal handler could land inside subprocess's own waiting (between taking its lock and
    # the try that releases it) and leave every later wait blocked
    stop = threading.Event()
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, lambda signum, frame: stop.set())
    viewer = ViewerProcess(argv)
    try:
        if use_web:
            m = viewer.wait_for(_HOSTING, ready_timeout, stop)
            if stop.is_set():
                return 0
            grpc_port = int(argv[argv.index("--port") + 1])
            if m is None:
                code = viewer.proc.poll()
                tail = "\n".join(viewer.lines[-5:])
                raise RuntimeError(f"the rerun web viewer did not start within {ready_timeout:g} s "
                                   f"({'exit status ' + str(code) if code is not None else 'still running'}): {tail}")
            web_port = int(m.group(1))
            deadline = time.monotonic() + ready_timeout
            while not (_listening(web_port) and _listening(grpc_port)):
                if stop.is_set():
                    return 0
                if viewer.proc.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"the rerun web viewer is not listening on {HOST}:{web_port} "
                                       f"and {HOST}:{grpc_port}")
                time.sleep(0.1)
            print(f"serving {file} on {HOST} only; open {web_address(web_port, grpc_port)}", file=out, flush=True)
            print("press Ctrl-C to stop", file=sys.stderr, flush=True)
        while not stop.is_set():  # waits in short slices, so that a signal is seen within 0.2 s
            try:
                code = viewer.proc.wait(timeout=0.2)
            except subprocess.TimeoutExpired:
                continue
            return 0 if code in (0, -signal.SIGINT, -signal.SIGTERM) else code
        return 0
    except KeyboardInterrupt:
        return 0
    finally:
        viewer.stop()
        for sig, handler in previous.items():
            if handler is not None:
                signal.signal(sig, handler)
