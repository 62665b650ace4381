"""A real Dask cluster on this machine, started the way a user starts one: a ``dask scheduler``
process and ``dask worker`` processes on 127.0.0.1 (free ports), each worker single-threaded by
default. For the tests and the sweep benchmark; a user's own cluster needs none of this (pass
its address to ``sloshval sweep --scheduler``).

    with LocalDaskCluster(workers=2, logs="out/dask") as cluster:
        sloshval.sweep(..., scheduler=cluster.address)
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time

from sloshval.core.errors import InputError
from sloshval.core.processes import pdeathsig_preexec

__all__ = ["LocalDaskCluster", "dask_command"]


def dask_command() -> str:
    """The ``dask`` command installed beside this Python (dask[distributed] is a dependency)."""
    path = os.path.join(os.path.dirname(sys.executable), "dask")
    if not os.path.exists(path):
        raise RuntimeError(f"the `dask` command is missing beside {sys.executable}: install dask[distributed]")
    return path


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)


class LocalDaskCluster:
    """``dask scheduler`` + ``workers`` x ``dask worker --nthreads nthreads`` on 127.0.0.1.

    ``start()`` returns once every worker has registered (or raises, naming the log folder);
    ``stop()`` ends the processes (each in its own session, so exactly those processes and
    their children); they also end when this process dies, however it dies (Linux: the kernel's
    parent-death signal, ``sloshval.core.processes.pdeathsig_preexec``). ``workers`` maps the names
    w1, w2, ... to their processes.
    """

    def __init__(self, workers: int = 2, nthreads: int = 1, logs: str | None = None, timeout: float = 90.0):
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise InputError(f"`workers` must be an integer >= 1, got {workers!r}")
        if isinstance(nthreads, bool) or not isinstance(nthreads, int) or nthreads < 1:
            raise InputError(f"`nthreads` must be an integer >= 1, got {nthreads!r}")
        self.nworkers, self.nthreads, self.timeout = workers, nthreads, timeout
        self.logs = logs
        self.address = None
        self.scheduler: subprocess.Popen | None = None
        self.workers: dict[str, subprocess.Popen] = {}

    def _start(self, args, name):
        log = open(os.path.join(self.logs, f"{name}.log"), "w")
        env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
        try:
            # its own session (a Ctrl-C reaches this process alone, which stops the cluster), and the kernel's
            # parent-death signal: the cluster ends with this process even when it is killed with SIGKILL
            return subprocess.Popen([dask_command(), *args], stdout=log, stderr=subprocess.STDOUT,
                                    start_new_session=True, env=env, preexec_fn=pdeathsig_preexec(signal.SIGTERM))
        finally:
            log.close()

    def start(self) -> LocalDaskCluster:
        from distributed import Client  # noqa: PLC0415  (defers dask, distributed)

        if self.logs is None:
            self.logs = tempfile.mkdtemp(prefix="sloshval-dask-")
        os.makedirs(self.logs, exist_ok=True)
        port = _free_port()
        self.address = f"tcp://127.0.0.1:{port}"
        try:
            self.scheduler = self._start(["scheduler", "--host", "127.0.0.1", "--port", str(port),
                                          "--no-dashboard"], "scheduler")
            for i in range(1, self.nworkers + 1):
                name = f"w{i}"
                self.workers[name] = self._start(["worker", self.address, "--host", "127.0.0.1", "--nthreads",
                                                  str(self.nthreads), "--no-nanny", "--no-dashboard", "--name",
                                                  name, "--death-timeout", "60"], name)
            deadline = time.monotonic() + self.timeout
            with Client(self.address, timeout=self.timeout) as client:
                while len(client.scheduler_info()["workers"]) < self.nworkers:
                    if time.monotonic() > deadline:
                        raise RuntimeError(f"the Dask workers did not register in {self.timeout:g} s; "
                                           f"logs in {self.logs}")
                    time.sleep(0.3)
        except BaseException:
            self.stop()
            raise
        return self

    def stop(self) -> None:
        for proc in reversed(list(self.workers.values())):
            _stop(proc)
        if self.scheduler is not None:
            _stop(self.scheduler)

    def __enter__(self) -> LocalDaskCluster:
        return self.start()

    def __exit__(self, *exc) -> bool:
        self.stop()
        return False
