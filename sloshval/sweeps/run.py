"""Running a plan: the chain files kept in ``--out DIR`` (finished chains reused), the progress
bar, the scheduler (local threads or processes, or a Dask cluster) and ``execute``."""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import json
import math
import os
import pickle
import re
import socket
import struct
import sys
import time
import warnings
from collections.abc import Callable

from sloshval.core.errors import InputError
from sloshval.core.processes import WATCH_PERIOD_S, die_with_parent, process_pool
from sloshval.sweeps.chains import run_chain, run_lockstep
from sloshval.sweeps.output import atomic_write
from sloshval.sweeps.plan import ChainSpec, SweepPlan, check_count
from sloshval.sweeps.result import SweepResult, summarize
from sloshval.sweeps.theory import continuation_model, continue_theory

__all__ = ["execute", "Progress", "check_scheduler", "connect", "probe_scheduler", "die_with_parent",
           "HANDSHAKE_TIMEOUT", "WATCH_PERIOD_S"]


class _Store:
    """Chain files in DIR: chain-<key>.json, each written whole and renamed into place."""

    def __init__(self, out_dir: str | None):
        self.dir = out_dir

    def path(self, spec: ChainSpec) -> str:
        return os.path.join(self.dir, f"chain-{spec.key}.json")

    @staticmethod
    def _read(path: str):
        """The JSON value kept at ``path``, or None (no file, or not JSON)."""
        try:
            with open(path) as fh:
                return json.load(fh)
        except (OSError, ValueError):
            return None

    def load(self, spec: ChainSpec) -> dict | None:
        if self.dir is None:
            return None
        data = self._read(self.path(spec))
        return data if _whole_chain(data, spec) else None

    def _theory_path(self, plan: SweepPlan) -> str:
        data = dict(plan.chains[0].key_data(), direction=None, outer=[[a.path, list(a.values)] for a in plan.vary[1:]],
                    values=[repr(v) for v in plan.vary[0].values], model=continuation_model(plan.engine))
        key = hashlib.sha256(json.dumps(data, sort_keys=True, default=repr).encode()).hexdigest()[:20]
        return os.path.join(self.dir, f"continuation-{key}.json")

    def load_theory(self, plan: SweepPlan) -> dict | None:
        if self.dir is None:
            return None
        data = self._read(self._theory_path(plan))
        # a kept continuation is a table of branches; anything else in its place is computed again
        ok = isinstance(data, dict) and isinstance(data.get("branches"), list) and all(
            isinstance(b, dict) for b in data["branches"]) and isinstance(data.get("folds", []), list)
        return data if ok else None

    def save_theory(self, plan: SweepPlan, theory: dict) -> None:
        if self.dir is not None:
            _atomic_write(self._theory_path(plan), json.dumps(theory, allow_nan=True).encode())

    def save(self, spec: ChainSpec, result: dict) -> None:
        if self.dir is None:
            return
        _atomic_write(self.path(spec), json.dumps(result, allow_nan=True).encode())


def _whole_chain(data, spec: ChainSpec) -> bool:
    """Whether a chain file's content is a whole chain of ``spec``: anything else (``[]``, ``null``, a
    truncated or edited file) is corrupt and the chain is computed again."""
    if not isinstance(data, dict) or data.get("key") != spec.key or data.get("direction") != spec.direction:
        return False
    if data.get("outer") != [list(o) for o in spec.outer] or not isinstance(data.get("meta", {}), dict):
        return False
    n = len(spec.values)
    lists = [data.get(k) for k in ("points", "orbits", "states")]
    if not all(isinstance(v, list) and len(v) == n for v in lists):
        return False
    return all(isinstance(p, dict) and spec.swept in p and "diverged" in p and "x1_max" in p for p in lists[0])


def _atomic_write(path: str, data: bytes) -> None:
    atomic_write(path, data)


class Progress:
    """Points done, rate and time left, on stderr: a bar redrawn in place on a terminal, else a
    line every few seconds."""

    def __init__(self, total: int, enabled: bool = True, stream=None):
        self.total, self.done, self.enabled = total, 0, enabled
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self.last = 0.0
        self.tty = getattr(self.stream, "isatty", lambda: False)()

    def __call__(self, n: int) -> None:
        self.done += n
        if not self.enabled:
            return
        now = time.perf_counter()
        if not self.tty and now - self.last < 5.0 and self.done < self.total:
            return
        self.last = now
        el = now - self.t0
        rate = self.done / el if el > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        width = 24
        fill = int(round(width * self.done / max(self.total, 1)))
        eta = f"{left:.0f} s left" if math.isfinite(left) else "-- s left"
        line = f"[{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} points, {rate:.2f}/s, {eta}"
        self.stream.write(("\r" + line) if self.tty else line + "\n")
        if self.tty and self.done >= self.total:
            self.stream.write("\n")
        self.stream.flush()


def check_scheduler(address) -> str:
    """'local' or a Dask scheduler address ``[tcp://]HOST:PORT``."""
    if address == "local":
        return address
    m = re.fullmatch(r"(tcp://)?([A-Za-z0-9.\-]+|\[[0-9a-fA-F:]+\]):(\d{1,5})", str(address))
    if m is None or not 1 <= int(m.group(3)) <= 65535:
        raise InputError(f"--scheduler must be 'local' or a Dask scheduler address tcp://HOST:PORT, got {address!r}")
    return address if address.startswith("tcp://") else f"tcp://{address}"


#: seconds the scheduler has to accept the connection and send its handshake (a Dask scheduler sends its
#: first message at once; 5 s covers a loaded machine or a slow network without letting a wrong port hang)
HANDSHAKE_TIMEOUT = 5.0
#: the largest first message a Dask scheduler's handshake takes (about 100 bytes: compression, python and
#: pickle versions); a longer one is not a handshake (an HTTP reply read as a frame length asks for exabytes)
_HANDSHAKE_MAX = 65536


def _recv_exactly(sock, n: int, deadline: float) -> bytes:
    buf = b""
    while len(buf) < n:
        sock.settimeout(max(0.01, deadline - time.monotonic()))
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionError("the connection was closed")
        buf += chunk
    return buf


def probe_scheduler(address: str, timeout: float | None = None) -> None:
    """Check, within ``timeout`` seconds, that a Dask scheduler listens at ``address`` (tcp://HOST:PORT): it
    accepts the connection and its first message is a Dask handshake (a length-prefixed msgpack map naming
    its pickle protocol). One-line ValueError otherwise: nothing listening, a silent listener, another
    protocol (an HTTP server)."""
    m = re.fullmatch(r"tcp://(\[[0-9a-fA-F:]+\]|[^:]+):(\d+)", address)
    host, port = m.group(1).strip("[]"), int(m.group(2))
    where = f"--scheduler {address}"
    timeout = HANDSHAKE_TIMEOUT if timeout is None else timeout
    deadline = time.monotonic() + timeout
    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            try:
                (size,) = struct.unpack("Q", _recv_exactly(sock, 8, deadline))
                if not 0 < size <= _HANDSHAKE_MAX:
                    raise InputError(f"{where}: what listens there is not a Dask scheduler (its first message is "
                                     f"not a Dask handshake)")
                body = _recv_exactly(sock, size, deadline)
            except TimeoutError:
                raise InputError(f"{where}: something listens there but sent no Dask handshake within "
                                 f"{timeout:g} s: not a Dask scheduler") from None
    except ValueError:
        raise
    except OSError as exc:
        reason = exc.strerror or (str(exc).splitlines() or [""])[0]
        raise InputError(f"{where}: cannot connect to a Dask scheduler there ({type(exc).__name__}: {reason})"
                         ) from None
    if b"pickle-protocol" not in body:
        raise InputError(f"{where}: what listens there is not a Dask scheduler (its first message is not a Dask "
                         f"handshake)")


def connect(address: str, timeout: float | None = None):
    """A dask.distributed Client on a running scheduler (checked first by ``probe_scheduler``, bounded in
    time: ``timeout``, default HANDSHAKE_TIMEOUT), or one-line ValueError."""
    timeout = HANDSHAKE_TIMEOUT if timeout is None else timeout
    probe_scheduler(address, timeout)
    from distributed import Client  # noqa: PLC0415  (defers dask, distributed)

    try:
        return Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise InputError(f"--scheduler {address}: cannot connect to a Dask scheduler there "
                         f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})") from None


def _default_workers() -> int:
    return max(1, os.cpu_count() or 1)


def execute(plan: SweepPlan, *, out_dir: str | None = None, scheduler: str = "local", workers: int | None = None,
            progress: Callable[[int], None] | None = None, client=None, continuation: bool = True) -> SweepResult:
    """Run the chains of ``plan`` that ``out_dir`` does not already hold; return the whole result."""
    if workers is not None:
        workers = check_count("workers", workers, 1)
    store = _Store(out_dir)
    results: dict[int, dict] = {}
    for i, spec in enumerate(plan.chains):
        old = store.load(spec)
        if old is not None:
            results[i] = old
    reused = len(results)
    if progress is not None and reused:
        progress(sum(len(plan.chains[i].values) for i in results))
    todo = [i for i in range(len(plan.chains)) if i not in results]
    start = time.perf_counter()

    def done(i, res):
        store.save(plan.chains[i], res)
        results[i] = res

    if todo and scheduler != "local":
        own = client is None
        client = client or connect(scheduler)
        try:
            _run_dask(client, plan, todo, done, progress)
        finally:
            if own:
                client.close()
    elif todo and plan.engine.startswith("mujoco"):
        order = {plan.chains[i].key: i for i in todo}
        run_lockstep([plan.chains[i] for i in todo], workers or _default_workers(),
                     lambda res: done(order[res["key"]], res), progress)
    elif todo:
        _run_processes(plan, todo, workers or _default_workers(), done, progress)
    wall = time.perf_counter() - start
    chains = [results[i] for i in range(len(plan.chains))]
    summary = summarize(plan, chains, reused, wall, scheduler, workers or _default_workers())
    theory = None
    if continuation:
        t0 = time.perf_counter()
        theory = store.load_theory(plan)
        if theory is None:
            theory = continue_theory(plan, chains)
            theory["compute_wall_s"] = time.perf_counter() - t0
            # a branch that failed is not kept: a rerun (perhaps under fixed code, the same key) tries it again
            if theory.get("branches") and all(b.get("available") for b in theory["branches"]):
                store.save_theory(plan, theory)
        theory["wall_s"] = time.perf_counter() - t0  # this call's: loading a kept continuation, or computing it
        summary["folds"] = theory.get("folds", [])
        summary["continuation"] = {k: v for k, v in theory.items() if k != "branches"}
    return SweepResult(plan=plan, chains=chains, summary=summary, continuation=theory)


def chain_with_warnings(spec: ChainSpec) -> tuple[dict, list]:
    """``run_chain`` in another process (a pool or Dask worker), with the warnings it raised: (result,
    [(category, text, filename, lineno), ...]), each distinct warning once, in the order first raised. A
    worker's own warnings would never reach the command line's (a forked worker records them into its
    copy of the parent's list, a spawned one prints them raw): ``reemit`` raises them again in the sweep."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = run_chain(spec)
    seen = dict.fromkeys((_portable(w.category), str(w.message), w.filename, w.lineno) for w in caught)
    return result, list(seen)


def _portable(category: type) -> type:
    """The warning's category, or the nearest base class of it that pickles (a class defined in a function
    does not)."""
    for cls in category.__mro__:
        if issubclass(cls, Warning):
            try:
                pickle.dumps(cls)
                return cls
            except (pickle.PicklingError, AttributeError, TypeError):
                continue
    return UserWarning


def reemit(caught: dict[int, list]) -> None:
    """Raise the workers' warnings (``chain_with_warnings``) in this process, chain by chain in the plan's
    order (not the order the chains finished in), each distinct one once."""
    for w in dict.fromkeys(w for i in sorted(caught) for w in caught[i]):
        category, text, filename, lineno = w
        warnings.warn_explicit(text, category, filename, lineno)


def _run_processes(plan, todo, workers, done, progress):
    if workers == 1 or len(todo) == 1:
        for i in todo:
            done(i, run_chain(plan.chains[i]))
            if progress is not None:
                progress(len(plan.chains[i].values))
        return

    with process_pool(min(workers, len(todo))) as pool:  # its workers end with the sweep, however it ends
        futures = {pool.submit(chain_with_warnings, plan.chains[i]): i for i in todo}
        _collect(futures, cf.as_completed, plan, done, progress)


def _collect(futures: dict, as_completed, plan, done, progress) -> None:
    """Each chain's result as its future finishes (``futures``: future -> chain index, ``as_completed``: the
    pool's or Dask's): kept (``done``), counted (``progress``); the workers' warnings raised again at the
    end, in the plan's order, whether or not a chain failed (``reemit``)."""
    caught: dict[int, list] = {}
    try:
        for fut in as_completed(list(futures)):
            i = futures[fut]
            result, caught[i] = fut.result()
            done(i, result)
            if progress is not None:
                progress(len(plan.chains[i].values))
    finally:
        reemit(caught)


def _run_dask(client, plan, todo, done, progress):
    from distributed import as_completed  # noqa: PLC0415  (defers dask, distributed)

    # a chain is one task: a worker lost mid-map has its chains rerun elsewhere by the scheduler
    # (each from the chain's start, so the result is the same); retries cover a task that raised
    with client.as_current():
        futures = {client.submit(chain_with_warnings, plan.chains[i], key=f"sloshval-chain-{plan.chains[i].key}",
                                 pure=False, retries=2): i for i in todo}
        _collect(futures, as_completed, plan, done, progress)
