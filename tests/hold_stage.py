"""Runs the command line with a fault injected at one stage of sloshval.core.atomic's writing.

    python tests/hold_stage.py STAGE ACTION FLAG -- sloshval-args...

ACTION ``hold``: at STAGE, create FLAG.reached and wait until FLAG.go exists (a forced
interleaving of two commands); ``SIGTERM``/``SIGINT``/``SIGHUP``: send that signal to this process
at STAGE (the first time only).
"""

import os
import signal
import sys
import time

import sloshval.core.atomic as atomic
from sloshval.cli import main


def _install(stage: str, action: str, flag: str) -> None:
    done = []

    def hook(name, path):
        if name != stage or done:
            return
        done.append(name)
        if action == "hold":
            open(flag + ".reached", "w").close()
            deadline = time.monotonic() + 60
            while not os.path.exists(flag + ".go") and time.monotonic() < deadline:
                time.sleep(0.01)
        else:
            os.kill(os.getpid(), getattr(signal, action))
            time.sleep(0.05)  # the handler runs at the next bytecode of the main thread

    atomic._stage = hook


if __name__ == "__main__":
    stage, action, flag, sep, *args = sys.argv[1:]
    assert sep == "--"
    _install(stage, action, flag)
    sys.exit(main(args))
