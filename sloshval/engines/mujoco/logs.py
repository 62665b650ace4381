"""MuJoCo's own warnings and log file, captured: installed when the engine package is imported.

MuJoCo's default warning handler prints each warning (``WARNING: Nan, Inf or huge value in QACC
at DOF 0. The simulation is unstable. Time = 0.0000.``) on stdout and appends it to
``MUJOCO_LOG.TXT`` in the current folder. Neither belongs to sloshval's output: ``install``
turns MuJoCo's file and console logging off (``mujoco.MjLogConfig``) and replaces the warning
handler (``mujoco.set_mju_user_warning``) by one that keeps the distinct warnings (the time
stamp dropped) and raises a Python ``MujocoWarning`` with the text, which Python's filters show
once per text and place. The engines already
turn the divergence those warnings announce into an ``EngineError``, and the command line prints
a warning only for a command that succeeds (``sloshval.cli``), as one line.
"""

from __future__ import annotations

import re
import threading
import warnings

import mujoco

__all__ = ["MujocoWarning", "install", "seen", "clear"]


class MujocoWarning(RuntimeWarning):
    """A warning MuJoCo gave (its text, without the simulation time)."""


_TIME = re.compile(r"\s*Time\s*=\s*[-+0-9.eE]+\.?\s*$")
_lock = threading.Lock()
_seen: dict[str, int] = {}
#: distinct warning texts kept (MuJoCo's are few: one per kind and DOF)
MAX_KEPT = 100
_installed = False


def _handler(text) -> None:
    msg = " ".join(str(text).split())
    msg = _TIME.sub("", msg).rstrip(" .")
    with _lock:
        if msg in _seen or len(_seen) < MAX_KEPT:
            _seen[msg] = _seen.get(msg, 0) + 1
    # Python's warning filters show one text once per place (the command line once per command)
    warnings.warn(f"MuJoCo: {msg}", MujocoWarning, stacklevel=2)


def seen() -> dict[str, int]:
    """The distinct MuJoCo warnings since the last ``clear``, with how often each came."""
    with _lock:
        return dict(_seen)


def clear() -> None:
    with _lock:
        _seen.clear()


def install() -> None:
    """Capture MuJoCo's warnings and stop its log file and console output (idempotent)."""
    global _installed
    if _installed:
        return
    config = mujoco.MjLogConfig.get()
    config.logto_file = False
    config.logto_console = False
    config.set()
    mujoco.set_mju_user_warning(_handler)
    _installed = True


install()
