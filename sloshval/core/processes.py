"""Child processes end with the command that started them.

Every process pool a command starts (``validate``'s workers, a sweep's chains, the identification
case's seeds) is made by ``process_pool``:

- each worker runs ``die_with_parent`` first: it ends when the command ends, however the command
  ends (SIGKILL included): on Linux the kernel sends the worker SIGKILL at the parent's death
  (``prctl(PR_SET_PDEATHSIG)``); everywhere, a daemon thread looks every ``WATCH_PERIOD_S`` whether
  the worker's parent is still the process it started under;
- a worker takes SIGTERM and SIGHUP with their default action (it ends) and ignores SIGINT: a
  Ctrl-C in the terminal reaches the whole process group, and the command, not each worker, answers
  it (the workers would otherwise each print a traceback and take their next task);
- when the block that uses the pool is left by an exception (the command line turns SIGTERM, SIGHUP
  and SIGINT into one, see ``sloshval.cli``), the pool's pending tasks are cancelled and its workers
  are ended (SIGTERM, then SIGKILL after ``TERMINATE_GRACE_S``) before the exception goes on: the
  pool's own exit would wait for every running task to finish first.

A process started with ``subprocess`` gets the same parent-death signal from ``pdeathsig_preexec``.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor

__all__ = ["die_with_parent", "process_pool", "terminate_pool", "pdeathsig_preexec", "WATCH_PERIOD_S",
           "TERMINATE_GRACE_S"]

_PR_SET_PDEATHSIG = 1  # linux/prctl.h
#: how often a pool worker looks whether the command that started it is still there (the fallback where the
#: kernel's parent-death signal is not to be had)
WATCH_PERIOD_S = 1.0
#: how long an ended pool's workers have between SIGTERM and SIGKILL
TERMINATE_GRACE_S = 5.0


def _prctl_pdeathsig(sig: int) -> bool:
    if not sys.platform.startswith("linux"):
        return False
    try:
        return ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def die_with_parent(parent_pid: int) -> None:
    """A pool worker's initializer (see the module docstring): end this worker when the command that started
    it (``parent_pid``) ends, instead of running on reparented to init; SIGTERM and SIGHUP end it, SIGINT is
    the command's to answer."""
    for name in ("SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _prctl_pdeathsig(signal.SIGKILL)  # where it fails, the watchdog below still ends the worker
    ppid = os.getppid()  # the command (fork) or the fork server that dies with it

    def orphaned() -> bool:
        if os.getppid() != ppid or ppid == 1:
            return True
        try:
            os.kill(parent_pid, 0)
        except ProcessLookupError:
            return True
        except PermissionError:  # a process of another user holds the number: not ours, but alive
            return False
        return False

    if orphaned():  # the command died before the death signal was armed
        os._exit(1)

    def watch():
        while not orphaned():
            time.sleep(WATCH_PERIOD_S)
        os._exit(1)

    threading.Thread(target=watch, name="sloshval-parent-watch", daemon=True).start()


def terminate_pool(pool: ProcessPoolExecutor, grace: float = TERMINATE_GRACE_S) -> None:
    """Cancel the pool's pending tasks and end its workers now (SIGTERM, SIGKILL after ``grace`` seconds)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        with contextlib.suppress(OSError, ValueError, AttributeError):
            p.terminate()
    deadline = time.monotonic() + grace
    for p in procs:
        with contextlib.suppress(OSError, ValueError, AttributeError, AssertionError):
            p.join(max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()
                p.join(1.0)


@contextlib.contextmanager
def process_pool(max_workers: int, mp_context=None):
    """A ``ProcessPoolExecutor`` whose workers end with this process (see the module docstring)."""
    pool = ProcessPoolExecutor(max_workers=max_workers, mp_context=mp_context, initializer=die_with_parent,
                               initargs=(os.getpid(),))
    try:
        yield pool
    except BaseException:
        terminate_pool(pool)
        raise
    pool.shutdown(wait=True)


def pdeathsig_preexec(sig: int = signal.SIGTERM):
    """A ``subprocess.Popen`` ``preexec_fn``: the child gets ``sig`` when this process dies (Linux), even by
    SIGKILL; None where the kernel offers no parent-death signal. libc is opened here, before the fork (the
    child of a threaded process must not load libraries)."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    parent = os.getpid()

    def preexec():
        prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
        if os.getppid() != parent:  # the parent died between fork and prctl
            os._exit(1)

    return preexec
