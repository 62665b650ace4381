"""Atomic output: every file sloshval writes appears whole, with the normal mode, or not at all.

One helper for every writer (trajectory CSVs, the validation report and its figures,
rerun recordings, and any new command's files)::

    from sloshval.core import atomic

    atomic.check_file("--rrd", path, suffix=".rrd")       # before computing: refuse a bad target
    atomic.check_folder("--out", folder, ["a.csv", "b.csv"])

    atomic.write_text(path, text)                          # one file
    with atomic.temp_path(path) as tmp:                    # a writer that wants a file name
        fig.savefig(tmp)                                   # (matplotlib)

    with atomic.OutputFolder(folder, option="--out") as out:   # a command's set of files
        out.write_text("a.csv", text)
        fig.savefig(out.path("figures/f.png"))             # sub-folders are made on demand
    # on a clean exit the whole set is committed to ``folder``; on an error nothing of it is

How:
- Every file is written under a temporary name beside its target (``.NAME.sloshval-PID-XXXX.tmp``
  in the target's folder, so the final rename never crosses a file system), flushed to disk
  (``fsync``), given the mode ``0o666 & ~umask`` (what ``open`` gives a new file; ``mkstemp``'s
  0600 is not used), then renamed onto the target (``os.replace``: readers see the old file or
  the new one, never a part) and the folder is synced.
- A set of files (``OutputFolder``) is written into a temporary folder beside the target
  folder. Committing takes an exclusive ``flock`` on the target's parent folder, so two
  commands writing one folder commit one after the other, never interleaved. A target that
  does not exist yet receives the temporary folder by one rename; an existing one gets each
  file moved in (into sub-folders file by file: a sub-folder is never swapped or emptied).
  Nothing else of the folder is touched: a command removes no file, whatever its name.
- Replacing: a file of a name the command writes that is already there (the user's, or an
  earlier run's) is replaced only with ``force=True`` (the command line's ``--force``), and then
  said in one ``ReplacedWarning``. Without it ``check_file``/``check_folder`` refuse the target
  before anything is computed, and the commit itself places each file by ``link`` (which never
  replaces), so that a file made meanwhile by another process is refused too, never overwritten.
- A write that fails (a full disk, a read-only folder) is an ``OutputError`` naming the option
  and the path, with the temporary files removed: the target is as it was.
- Temporary files and folders are removed on every exit path: exceptions, and SIGTERM, SIGHUP
  and SIGINT (turned into ``Interrupted`` while writing; deferred during the renames of a commit,
  so a commit is never cut half-way). SIGKILL cannot be caught: what it leaves is a hidden
  ``.*.sloshval-*.tmp`` entry, never a partial target.
- ``check_file`` and ``check_folder`` refuse, before any computation, a target that is a folder
  where a file is meant (or the reverse), a device or FIFO, a missing or unwritable parent
  folder (probed by creating and removing a temporary file there), an empty name, and an
  existing file without ``force``: ``OutputError`` (a ``ValueError``) with one line naming the
  option and the path.

Paths given on the command line are relative to the current directory.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import secrets
import shutil
import signal
import stat
import threading
import warnings

from sloshval.core.errors import InputError, OutputError

__all__ = ["Interrupted", "ReplacedWarning", "check_file", "check_folder", "write_text", "write_bytes", "temp_path",
           "OutputFolder", "file_mode", "is_temporary"]

_TAG = ".sloshval-"
_SIGNALS = tuple(s for s in (getattr(signal, n, None) for n in ("SIGTERM", "SIGHUP", "SIGINT")) if s is not None)


class Interrupted(KeyboardInterrupt):
    """A signal arrived while files were being written; the temporary files are gone."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum

    def __str__(self) -> str:
        return signal.Signals(self.signum).name


class ReplacedWarning(UserWarning):
    """Files that were there were replaced (``force=True``): the message names them."""


def _stage(name: str, path: str) -> None:
    """Called at each stage of writing (``"temp"``, ``"written"``, ``"commit"``, ``"moved"``, ``"done"``):
    a no-op that a fault-injection test replaces to interleave commands or send signals."""


def _umask() -> int:
    try:  # Linux >= 4.7: read without changing it (os.umask is process-wide, not thread-safe)
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    old = os.umask(0o022)
    os.umask(old)
    return old


def file_mode() -> int:
    """The mode a new file gets from ``open`` under the current umask (0o644 under umask 022)."""
    return 0o666 & ~_umask()


def is_temporary(name: str) -> bool:
    """True for the name of a temporary entry this module makes (for tests and clean-ups)."""
    return name.startswith(".") and _TAG in name and name.endswith(".tmp")


def _temp_name(target: str) -> str:
    folder, base = os.path.split(os.path.abspath(target))
    return os.path.join(folder, f".{base}{_TAG}{os.getpid()}-{secrets.token_hex(4)}.tmp")


def _fsync_path(path: str, directory: bool = False) -> None:
    try:
        fd = os.open(path, os.O_RDONLY | (os.O_DIRECTORY if directory else 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:  # some file systems refuse fsync on folders
        pass
    finally:
        os.close(fd)


def _remove(path: str) -> None:
    try:
        if os.path.isdir(path) and not os.path.islink(path):
            shutil.rmtree(path, ignore_errors=True)
        else:
            os.unlink(path)
    except FileNotFoundError:
        pass


@contextlib.contextmanager
def _signals_raise():
    """While writing: SIGTERM/SIGHUP/SIGINT raise ``Interrupted`` so that clean-up runs (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise Interrupted(signum)

    previous = {}
    try:
        for sig in _SIGNALS:
            previous[sig] = signal.signal(sig, handler)
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


@contextlib.contextmanager
def _signals_blocked():
    """During the renames of a commit: a signal waits until the set is in place, then raises ``Interrupted``.

    Python runs signal handlers in the main thread whichever thread the signal reached (a process
    has helper threads: BLAS, rerun), so blocking with ``pthread_sigmask`` in one thread is not
    enough; the handlers themselves defer the signal instead."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending = []
    previous = {}
    try:
        for sig in _SIGNALS:
            previous[sig] = signal.signal(sig, lambda signum, frame: pending.append(signum))
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
    if pending:
        raise Interrupted(pending[0])


@contextlib.contextmanager
def _locked(folder: str):
    """An exclusive flock on ``folder`` (a target's parent): commits into it happen one at a time."""
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing releases the lock


def _why(exc: OSError) -> str:
    return exc.strerror or str(exc)


def _named(option: str | None, shown: str) -> str:
    return f"{option} {shown!r}" if option else repr(shown)


def _write_failed(option: str | None, shown: str, exc: OSError) -> OutputError:
    """The one line of a write that failed (ENOSPC, EROFS, EACCES...): the option, the path, why."""
    return OutputError(f"{_named(option, shown)}: cannot write: {_why(exc)} (nothing was written there)",
                       field=option, value=shown)


def _exists_line(option: str | None, shown: str, entries: list[str]) -> OutputError:
    more = f" and {len(entries) - 1} more" if len(entries) > 1 else ""
    return OutputError(f"{_named(option, shown)}: {entries[0]!r}{more} already there; sloshval replaces no file "
                       f"unasked: give --force to replace {'them' if len(entries) > 1 else 'it'}, or another "
                       f"{'name' if option is None else option}", field=option, value=shown)


def _say_replaced(option: str | None, shown: str, names: list[str]) -> None:
    if names:
        listed = ", ".join(names[:6]) + (f" and {len(names) - 6} more" if len(names) > 6 else "")
        warnings.warn(f"{_named(option, shown)}: replaced {len(names)} file{'s' if len(names) > 1 else ''} that "
                      f"{'were' if len(names) > 1 else 'was'} there (--force): {listed}", ReplacedWarning,
                      stacklevel=3)


def _probe(option: str, folder: str, shown: str) -> None:
    probe = os.path.join(folder, f".probe{_TAG}{os.getpid()}-{secrets.token_hex(4)}.tmp")
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except OSError as exc:
        raise OutputError(f"{option} {shown!r}: cannot write into the folder {folder!r}: {_why(exc)}") from None
    os.close(fd)
    os.unlink(probe)


def _existing_ancestor(path: str) -> str:
    folder = os.path.dirname(os.path.abspath(path))
    while not os.path.exists(folder):
        parent = os.path.dirname(folder)
        if parent == folder:
            break
        folder = parent
    return folder


def check_file(option: str, path, suffix: str | None = None, force: bool = False) -> str:
    """Refuse, before computing, a file target that cannot be written; returns the path as given.

    ``option`` names the input in the message (``--rrd``); ``suffix`` (``".rrd"``) is required of
    the name when given, after at least one character (``.rrd`` alone is no name). A missing parent
    folder is refused (it is not created for one file); an existing file is refused unless ``force``.
    """
    path = os.fspath(path)
    if not path or path.endswith(os.sep):
        raise OutputError(f"{option} {path!r}: expected a file name" + (f" ending in {suffix}" if suffix else ""),
                          field=option, value=path)
    if suffix and not path.endswith(suffix):
        raise OutputError(f"{option} {path!r}: the file name must end in {suffix}", field=option, value=path)
    if suffix and os.path.basename(path) == suffix:
        raise OutputError(f"{option} {path!r}: give a name before {suffix} (as in run{suffix})", field=option,
                          value=path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise OutputError(f"{option} {path!r}: {_why(exc)}") from None
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise OutputError(f"{option} {path!r} is a folder; give a file name" + (f" ending in {suffix}" if suffix
                                                                                      else ""))
        if not stat.S_ISREG(st.st_mode):
            raise OutputError(f"{option} {path!r} is not a regular file (a device, FIFO or socket)")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        what = "is not a folder" if os.path.exists(folder) else "does not exist"
        raise OutputError(f"{option} {path!r}: the folder {folder!r} {what}")
    if st is not None and not force:
        raise OutputError(f"{option} {path!r} is already there; sloshval replaces no file unasked: give --force to "
                          f"replace it, or another name", field=option, value=path)
    _probe(option, folder, path)
    return path


def check_folder(option: str, folder, names=(), force: bool = False) -> str:
    """Refuse, before computing, a folder target that cannot receive ``names`` (relative paths, sub-folders
    by ``/``; a name ending in ``/`` is a sub-folder). Missing folders are fine where the nearest existing one
    is writable; a file of one of ``names`` that is already there is refused unless ``force``."""
    folder = os.fspath(folder)
    if not folder:
        raise OutputError(f"{option} {folder!r}: expected a folder name", field=option, value=folder)
    if os.path.exists(folder) or os.path.islink(folder):
        if not os.path.isdir(folder):
            raise OutputError(f"{option} {folder!r} is not a folder")
        there = []
        for name in names:
            want_dir = name.endswith("/")
            parts = [p for p in os.path.normpath(name).split(os.sep) if p not in ("", ".")]
            for k in range(1, len(parts) + 1):
                entry = os.path.join(folder, *parts[:k])
                if not os.path.lexists(entry):
                    break
                is_dir = os.path.isdir(entry) and not os.path.islink(entry)
                dir_here = want_dir or k < len(parts)
                if is_dir != dir_here or not (is_dir or os.path.isfile(entry)):
                    kind = "a folder" if is_dir else ("a file" if os.path.isfile(entry) else "not a regular file")
                    raise OutputError(f"{option} {folder!r}: {entry!r} is {kind}, where sloshval writes "
                                      f"{'a folder' if dir_here else 'a file'}")
                if k == len(parts) and not is_dir:
                    there.append(entry)
        if there and not force:
            raise _exists_line(option, folder, there)
        _probe(option, folder, folder)
        parent = os.path.dirname(os.path.abspath(folder))
    else:
        parent = _existing_ancestor(folder)
        if not os.path.isdir(parent):
            raise OutputError(f"{option} {folder!r}: {parent!r} is not a folder")
    _probe(option, parent, folder)
    return folder


def _place(src: str, dst: str, force: bool) -> bool:
    """Move the finished file ``src`` onto ``dst``; returns whether a file was replaced. Without ``force``
    the move never replaces (a hard link made and the temporary name dropped: EEXIST if ``dst`` is there)."""
    if force:
        existed = os.path.lexists(dst)
        os.replace(src, dst)
        return existed
    try:
        os.link(src, dst)
    except FileExistsError:
        raise
    except OSError as exc:  # a file system without hard links: the check, then the rename
        if exc.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.EXDEV, errno.EMLINK):
            raise
        if os.path.lexists(dst):
            raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), dst) from None
        os.rename(src, dst)
        return False
    os.unlink(src)
    return False


def _finish_file(tmp: str, target: str, force: bool) -> bool:
    os.chmod(tmp, file_mode())
    _fsync_path(tmp)
    _stage("written", target)
    with _signals_blocked():
        replaced = _place(tmp, target, force)
    _fsync_path(os.path.dirname(os.path.abspath(target)), directory=True)
    _stage("done", target)
    return replaced


@contextlib.contextmanager
def temp_path(target, option: str | None = None, force: bool = True, announce: bool = True):
    """A temporary path beside ``target`` for a writer that wants a file name; renamed onto ``target``
    (with the normal mode, synced) when the block ends cleanly, removed on any error or signal.

    ``option`` names the target in errors (``--rrd``): a failed write is one ``OutputError`` line.
    ``force=False``: an existing ``target`` is refused, never replaced; with ``option`` given (and
    ``announce``), a replaced file is said in a ``ReplacedWarning``."""
    target = os.fspath(target)
    tmp = _temp_name(target)
    try:
        with _signals_raise():
            _stage("temp", target)
            try:
                yield tmp
                if not os.path.isfile(tmp):
                    raise OutputError(f"{_named(option, target)}: the writer produced no file")
                replaced = _finish_file(tmp, target, force)
            except FileExistsError:
                raise _exists_line(option, target, [target]) from None
            except OutputError:
                raise
            except OSError as exc:
                if option is None:
                    raise
                raise _write_failed(option, target, exc) from None
            if replaced and option is not None and announce:
                warnings.warn(f"{option} {target!r}: replaced the file that was there (--force)", ReplacedWarning,
                              stacklevel=3)
    finally:
        _remove(tmp)


def write_bytes(path, data: bytes, option: str | None = None, force: bool = True, announce: bool = True) -> None:
    """Write ``data`` to ``path`` atomically (``option``, ``force``, ``announce``: as for ``temp_path``)."""
    with temp_path(path, option=option, force=force, announce=announce) as tmp:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)


def write_text(path, text: str, encoding: str = "utf-8", option: str | None = None, force: bool = True) -> None:
    """Write ``text`` to ``path`` atomically."""
    write_bytes(path, text.encode(encoding), option=option, force=force)


class OutputFolder:
    """A command's set of files, written into a temporary folder beside ``target`` and committed as a
    whole on a clean exit of the ``with`` block (see the module docstring).

    ``option`` names the folder in errors (``--out``); ``force``: a file of the set that is already in
    ``target`` is replaced (and said in a ``ReplacedWarning``); without it, refused. Files of ``target``
    that are not in the set are never touched. After the commit ``replaced`` lists the replaced files.
    """

    def __init__(self, target, option: str | None = None, force: bool = False):
        self.target = os.path.abspath(os.fspath(target))
        self.shown = os.fspath(target)
        self.option = option
        self.force = force
        self.replaced: list[str] = []
        self.temp: str | None = None
        self._signals = None

    # -------------------------------------------------------------- writing
    def __enter__(self) -> OutputFolder:
        self._signals = _signals_raise()
        self._signals.__enter__()
        try:
            parent = os.path.dirname(self.target)
            os.makedirs(parent, exist_ok=True)
            self.temp = _temp_name(self.target)
            os.mkdir(self.temp, 0o777)  # the umask applies, as for any new folder
            _stage("temp", self.target)
        except OSError as exc:
            self._cleanup()
            raise _write_failed(self.option, self.shown, exc) from None
        except BaseException:
            self._cleanup()
            raise
        return self

    def path(self, name: str) -> str:
        """Where to write entry ``name`` (a relative path) of the set; its folders are made."""
        if self.temp is None:
            raise RuntimeError("OutputFolder.path() outside its `with` block")
        norm = os.path.normpath(name)
        if os.path.isabs(norm) or norm.startswith(".."):
            raise InputError(f"an output name must be relative and inside the folder, got {name!r}")
        full = os.path.join(self.temp, norm)
        try:
            os.makedirs(os.path.dirname(full), mode=0o777, exist_ok=True)
        except OSError as exc:
            raise _write_failed(self.option, self.shown, exc) from None
        return full

    def write_bytes(self, name: str, data: bytes) -> str:
        full = self.path(name)
        try:
            fd = os.open(full, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
        except OSError as exc:
            raise _write_failed(self.option, self.shown, exc) from None
        return os.path.join(self.target, os.path.normpath(name))

    def write_text(self, name: str, text: str, encoding: str = "utf-8") -> str:
        """Write one file of the set; returns the path it will have once committed."""
        return self.write_bytes(name, text.encode(encoding))

    def __exit__(self, exc_type, exc, tb):
        try:
            if exc_type is None:
                try:
                    self._commit()
                except OutputError:
                    raise
                except OSError as err:  # a writer's file (a figure) that did not fit, or a failed move
                    raise _write_failed(self.option, self.shown, err) from None
        finally:
            self._cleanup()
        if exc_type is None:
            if self.option is not None:
                _say_replaced(self.option, self.shown, self.replaced)
        elif issubclass(exc_type, OSError) and not isinstance(exc, OutputError) and self.option is not None:
            raise _write_failed(self.option, self.shown, exc) from None
        return False

    # -------------------------------------------------------------- commit
    def _sync_tree(self) -> None:
        mode = file_mode()
        for root, _dirs, files in os.walk(self.temp):
            for f in files:
                p = os.path.join(root, f)
                os.chmod(p, mode)
                _fsync_path(p)
            _fsync_path(root, directory=True)

    def _commit(self) -> None:
        self._sync_tree()
        _stage("written", self.target)
        parent = os.path.dirname(self.target)
        with _locked(parent):
            _stage("commit", self.target)
            with _signals_blocked():
                if not os.path.lexists(self.target):
                    try:
                        os.rename(self.temp, self.target)
                        self.temp = None
                        _stage("moved", self.target)
                    except OSError as exc:  # made by someone else meanwhile: merge into it below
                        if exc.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                            raise
                if self.temp is not None:
                    self._merge()
            _fsync_path(parent, directory=True)
        _stage("done", self.target)

    def _files(self) -> list[str]:
        out = []
        for root, dirs, files in os.walk(self.temp):
            dirs.sort()
            rel = os.path.relpath(root, self.temp)
            out += [os.path.normpath(os.path.join(rel, f)) for f in sorted(files)]
        return out

    def _merge(self) -> None:
        if not os.path.isdir(self.target):
            raise OutputError(f"{_named(self.option, self.shown)} is not a folder")
        files = self._files()
        there = []
        for rel in files:  # every move is checked before the first is made
            parts = rel.split(os.sep)
            for k in range(1, len(parts) + 1):
                dst = os.path.join(self.target, *parts[:k])
                if not os.path.lexists(dst):
                    break
                want_dir = k < len(parts)
                is_dir = os.path.isdir(dst) and not os.path.islink(dst)
                if want_dir != is_dir or not (is_dir or os.path.isfile(dst)):
                    raise OutputError(f"{_named(self.option, self.shown)}: {dst!r} is "
                                      f"{'a folder' if is_dir else 'not a folder'}, where sloshval writes "
                                      f"{'a folder' if want_dir else 'a file'}")
                if k == len(parts):
                    there.append(rel)
        if there and not self.force:
            raise _exists_line(self.option, self.shown, [os.path.join(self.shown, r) for r in there])
        for rel in files:
            src, dst = os.path.join(self.temp, rel), os.path.join(self.target, rel)
            os.makedirs(os.path.dirname(dst), mode=0o777, exist_ok=True)
            try:
                if _place(src, dst, self.force):
                    self.replaced.append(rel)
            except FileExistsError:  # made by another process since the check above
                raise _exists_line(self.option, self.shown, [os.path.join(self.shown, rel)]) from None
            _stage("moved", dst)
        _fsync_path(self.target, directory=True)

    def _cleanup(self) -> None:
        try:
            if self.temp is not None:
                _remove(self.temp)
                self.temp = None
        finally:
            if self._signals is not None:
                signals, self._signals = self._signals, None
                signals.__exit__(None, None, None)
