"""Reading the user's input files (scenarios, excitation tables): bounded, regular files only, UTF-8.

``read_text(path, what, limit)`` returns the text or raises ``ValueError`` with one line that names
the file: a missing file, a folder, a device or FIFO (``/dev/zero``, a named pipe: refused
before anything is read, so nothing blocks or fills memory), a file over ``limit`` bytes, bytes
that are not UTF-8 (line, column and the bytes shown), a UTF-8 byte-order mark (shown as such:
it is invisible in an editor). ``excerpt`` shortens a piece of a file's content for a message.
"""

from __future__ import annotations

import os
import stat

__all__ = ["read_text", "excerpt", "shorten", "MiB", "BOM"]

MiB = 1 << 20
BOM = b"\xef\xbb\xbf"


def shorten(text: str, limit: int = 60) -> str:
    """``text`` for a message, unquoted: a BOM shown as <BOM>, control characters escaped, at most
    ``limit`` characters (then "...")."""
    shown = text.replace("\ufeff", "<BOM>")
    cut = shown[:limit] + ("..." if len(shown) > limit else "")
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in cut)


def excerpt(text: str, limit: int = 60) -> str:
    """``text`` quoted for a message: control characters escaped, at most ``limit`` characters."""
    shown = text.replace("\ufeff", "<BOM>")
    return repr(shown[:limit] + ("..." if len(shown) > limit else ""))


def _size(n: int) -> str:
    return f"{n / MiB:.3g} MiB" if n >= MiB else f"{n} bytes"


def read_text(path, what: str, limit: int) -> str:
    """The content of ``path`` (a ``what``: "scenario file", "table") as text; see the module docstring."""
    path = os.fspath(path)
    try:
        # O_NONBLOCK: opening a FIFO without a writer must not wait; it is refused just below
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise ValueError(f"{path}: no such {what}") from None
    except IsADirectoryError:
        raise ValueError(f"{path}: is a folder, not a {what}") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the {what}: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise ValueError(f"{path}: is a folder, not a {what}")
        if not stat.S_ISREG(st.st_mode):
            raise ValueError(f"{path}: is not a regular file (a device, FIFO or socket); a {what} must be one")
        if st.st_size > limit:
            raise ValueError(f"{path}: the {what} is {_size(st.st_size)}, more than the {_size(limit)} allowed")
        os.set_blocking(fd, True)
        chunks, total = [], 0
        while True:  # a file that grows while read is still bounded
            chunk = os.read(fd, min(limit + 1 - total, MiB))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise ValueError(f"{path}: the {what} is more than the {_size(limit)} allowed")
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the {what}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if data.startswith(BOM):
        raise ValueError(f"{path}: the {what} starts with a UTF-8 byte-order mark (BOM, bytes EF BB BF); "
                         f"save it as UTF-8 without a BOM")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        bad = data[exc.start:exc.end][:8].hex(" ").upper()
        raise ValueError(f"{path}:{line}:{col}: the {what} is not UTF-8 text (bytes {bad}); save it as UTF-8") from None
