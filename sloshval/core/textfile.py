"""Reading the user's input files (scenarios, excitation tables): bounded, regular files only, UTF-8.

``read_text(path, what, limit)`` returns the text or raises ``ValueError`` with one line that names
the file (``read_bytes``, with the same checks, returns the bytes of a binary file: a Parquet record):
a missing file, a folder, a device or FIFO (``/dev/zero``, a named pipe: refused before anything is
read, so nothing blocks or fills memory), a file over ``limit`` bytes, bytes that are not UTF-8 (line,
column and the bytes shown), a UTF-8 byte-order mark (shown as such: it is invisible in an editor).
Every reader of a file the user names (scenario, table, ``fit --data`` record) goes through
``read_text`` or ``read_bytes``.

Messages about a file's content name the file, the line and what was expected, and quote at
most ``EXCERPT_CHARS`` characters of printable ASCII (``shorten``/``excerpt``: anything else
shows as ``?``), and nothing when the file does not look like the expected kind at all (the
caller decides): a message never carries the start of an unrelated file (``/etc/passwd``,
``/proc/self/environ``) to the terminal or a log.

``decimal`` is the one number syntax of a data file: ``-1.5``, ``2e-3``, ``.5``; what
``float()`` accepts beyond it (``1_0``, `` 1``, ``nan``, ``infinity``, ``0x1p3``) is refused.
``csv_text`` is the one form of a table sloshval writes: a header, then every number in full
precision (17 significant digits, so it reads back to the same double).
"""

from __future__ import annotations

import csv
import io
import os
import re
import stat

from sloshval.core.errors import InputError

__all__ = ["read_text", "read_bytes", "excerpt", "shorten", "decimal", "NON_FINITE_WORDS", "MiB", "BOM",
           "EXCERPT_CHARS", "csv_text"]

MiB = 1 << 20
BOM = b"\xef\xbb\xbf"
#: the most of a file's content a message quotes: enough to recognise a cell or a column name,
#: too little to carry a line of an unrelated file
EXCERPT_CHARS = 24

_DECIMAL = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
#: spellings of a non-finite value (lower case): refused as "not finite" rather than "not a number"
NON_FINITE_WORDS = ("nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "+infinity", "-infinity")


def shorten(text: str, limit: int = EXCERPT_CHARS) -> str:
    """``text`` for a message, unquoted: a BOM shown as <BOM>, only printable ASCII (anything else
    is ``?``), at most ``limit`` characters (then "...")."""
    shown = text.replace("\ufeff", "<BOM>")
    cut = shown[:limit]
    return "".join(c if " " <= c <= "~" else "?" for c in cut) + ("..." if len(shown) > limit else "")


def excerpt(text: str, limit: int = EXCERPT_CHARS) -> str:
    """``text`` quoted for a message (``shorten`` inside single quotes)."""
    return f"'{shorten(text, limit)}'"


def decimal(cell: str) -> float:
    """A data file's number: exactly ``[+-]digits[.digits][e[+-]digits]``, nothing around it.

    Raises ``ValueError`` with what is wrong (no echo: the caller names file, line and column):
    "is not finite" for nan/inf spellings, "has spaces around it", "is not a decimal number"."""
    if _DECIMAL.fullmatch(cell):
        return float(cell)
    if cell.strip().lower() in NON_FINITE_WORDS:
        raise InputError("is not finite")
    if cell != cell.strip() and _DECIMAL.fullmatch(cell.strip()):
        raise InputError("has spaces around it")
    raise InputError("is not a number")


def _size(n: int) -> str:
    return f"{n / MiB:.3g} MiB" if n >= MiB else f"{n} bytes"


def read_bytes(path, what: str, limit: int) -> bytes:
    """The content of ``path`` (a ``what``: "data file") as bytes, with the checks of ``read_text`` before the
    text's (missing, folder, device or FIFO, over ``limit`` bytes)."""
    path = os.fspath(path)
    try:
        # O_NONBLOCK: opening a FIFO without a writer must not wait; it is refused just below
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InputError(f"{path}: no such {what}") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, not a {what}") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read the {what}: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise InputError(f"{path}: is a folder, not a {what}")
        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"{path}: is not a regular file (a device, FIFO or socket); a {what} must be one")
        if st.st_size > limit:
            raise InputError(f"{path}: the {what} is {_size(st.st_size)}, more than the {_size(limit)} allowed")
        os.set_blocking(fd, True)
        chunks, total = [], 0
        while True:  # a file that grows while read is still bounded
            chunk = os.read(fd, min(limit + 1 - total, MiB))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise InputError(f"{path}: the {what} is more than the {_size(limit)} allowed")
    except OSError as exc:
        raise InputError(f"{path}: cannot read the {what}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    return b"".join(chunks)


def read_text(path, what: str, limit: int) -> str:
    """The content of ``path`` (a ``what``: "scenario file", "table") as text; see the module docstring."""
    path = os.fspath(path)
    data = read_bytes(path, what, limit)
    if data.startswith(BOM):
        raise InputError(f"{path}: the {what} starts with a UTF-8 byte-order mark (BOM, bytes EF BB BF); "
                         f"save it as UTF-8 without a BOM")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        bad = data[exc.start:exc.end][:8].hex(" ").upper()
        raise InputError(f"{path}:{line}:{col}: the {what} is not UTF-8 text (bytes {bad}); save it as UTF-8") from None


def csv_text(header, rows) -> str:
    """CSV text: the ``header`` row, then each row of numbers at 17 significant digits."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow([f"{v:.17g}" for v in row])
    return buf.getvalue()
