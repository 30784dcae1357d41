"""Files in and out, safely: checked targets, atomic writes, all-or-none commits, checked inputs.

Outputs
    ``check_target(path)`` refuses an existing target that is not a regular file (a device such
    as /dev/null, a FIFO, a folder, a socket, or a symbolic link to one of those) and returns
    the file that would really be written: a symbolic link to a regular file is written through
    (its target is replaced, the link stays). ``atomic_write(path, write)`` writes one file via a
    temporary ``.part`` file beside it and a rename. ``Outputs`` is a transaction for the several
    files of one command: each is written whole into its temporary file first, and only when
    every one succeeded are they all renamed into place; on any error (or Ctrl-C) every
    temporary file, and every folder the transaction made, is removed again::

        with Outputs() as out:
            out.check(png, npy)               # fail before the work, not after
            ...
            out.write_bytes(png, data)
            out.write(npy, lambda handle: np.save(handle, depth))
        # both renamed here, or neither

    ``install_signal_handlers()`` (the CLI calls it) removes the temporary files of every write
    in flight on SIGTERM and SIGINT.

Inputs
    ``check_input(path, what, max_bytes)`` / ``read_input`` / ``open_input``: a file to read must
    be a regular file (not /dev/zero, a FIFO or a folder) no larger than ``max_bytes``; the
    error is one line naming the file and what was expected.
"""
from __future__ import annotations

import errno
import os
import signal
import stat
import sys
import threading
from pathlib import Path

from .errors import GlpipeError

# file names longer than this cannot exist on the usual file systems (ext4, xfs, btrfs, tmpfs)
NAME_MAX = 255

# every temporary file that exists (or is about to), so a signal handler can remove them
_temporaries: set[str] = set()
_guard = threading.Lock()  # held while a temporary file is created or renamed into place
_folders: list[Path] = []  # folders made by transactions still open (removed on SIGTERM if empty)
# set by SIGINT: nothing is written or renamed into place afterwards, even when a library the
# command called swallowed the KeyboardInterrupt (some catch BaseException around imports)
_interrupted = False


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "folder"
    if stat.S_ISCHR(mode):
        return "character device"
    if stat.S_ISBLK(mode):
        return "block device"
    if stat.S_ISFIFO(mode):
        return "FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "socket"
    return "special file"


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc) or type(exc).__name__


def check_target(path) -> Path:
    """The regular file that writing ``path`` replaces or creates; GlpipeError when it may not.

    A missing file is fine if its folder exists; an existing regular file is fine; a symbolic
    link is followed to the file it names (written through). Anything else is refused.
    """
    path = Path(path)
    name = os.fsencode(path.name)
    if not name or path.name in (".", ".."):
        raise GlpipeError(f"{path}: cannot write: expected a file name, not a folder")
    if len(name) > NAME_MAX:
        raise GlpipeError(f"{path.name[:40]}...: cannot write: the file name is {len(name)} bytes long, "
                          f"at most {NAME_MAX} are allowed")
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        info = None
    except OSError as exc:
        raise GlpipeError(f"{path}: cannot write: {_reason(exc)}") from None
    real = path
    if info is not None and stat.S_ISLNK(info.st_mode):
        try:
            info = os.stat(path)
        except FileNotFoundError:
            raise GlpipeError(f"{path}: is a symbolic link to a file that does not exist: refusing to write "
                              "through it (remove the link or name another file)") from None
        except OSError as exc:
            raise GlpipeError(f"{path}: cannot write through the symbolic link: {_reason(exc)}") from None
        if not stat.S_ISREG(info.st_mode):
            raise GlpipeError(f"{path}: is a symbolic link to a {_kind(info.st_mode)}, not to a regular file: "
                              "refusing to write over it")
        real = Path(os.path.realpath(path))
    elif info is not None and not stat.S_ISREG(info.st_mode):
        raise GlpipeError(f"{path}: exists and is a {_kind(info.st_mode)}, not a regular file: refusing to write over it")
    folder = real.parent
    if not folder.is_dir():
        raise GlpipeError(f"{path}: cannot write: folder {folder} does not exist")
    return real


def make_folder(folder, made: list | None = None) -> None:
    """Create an output folder and its parents; one line when impossible. Appends the folders
    it created to ``made`` (outermost first), so a failed command can remove them again."""
    folder = Path(folder)
    missing = []
    probe = folder
    while not probe.exists() and probe != probe.parent:
        missing.append(probe)
        probe = probe.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise GlpipeError(f"{folder}: cannot create the output folder: {_reason(exc)}") from None
    if made is not None:
        made.extend(reversed(missing))


def _new_temporary(real: Path) -> tuple[str, int]:
    """Create the temporary file for ``real`` beside it; its name is registered before it exists."""
    # the name is kept short so that a target name near NAME_MAX still gets a temporary file
    tmp = str(real.parent / f".{real.name[:48]}.{os.urandom(4).hex()}.part")
    with _guard:
        _temporaries.add(tmp)
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
        except BaseException:
            _temporaries.discard(tmp)
            raise
    return tmp, fd


def _discard(tmp: str) -> None:
    try:
        os.unlink(tmp)
    except FileNotFoundError:
        pass
    except OSError:
        pass  # nothing better to do: the error being reported matters more
    _temporaries.discard(tmp)


def _stage(path, write) -> tuple[str, Path]:
    """Check ``path``, write its whole contents into a temporary file; (temporary, real target)."""
    if _interrupted:
        raise KeyboardInterrupt
    real = check_target(path)
    try:
        tmp, fd = _new_temporary(real)
    except OSError as exc:
        raise GlpipeError(f"{path}: cannot write: {_reason(exc)}") from None
    try:
        try:
            existing = os.stat(real).st_mode & 0o777
        except OSError:
            existing = None
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            # some writers lose a short write's error (np.save of a strided array): compare the
            # size reached with what was written, so a full disk never passes as a whole file
            reached, wrote = os.fstat(handle.fileno()).st_size, handle.tell()
            if reached < wrote:
                raise OSError(errno.ENOSPC, f"only {reached} of {wrote} bytes reached the file (disk full?)")
            os.fsync(handle.fileno())  # the bytes are on disk before the rename makes them visible
        if existing is not None:
            os.chmod(tmp, existing)  # replacing a file keeps its permissions
    except BaseException as exc:
        _discard(tmp)
        if isinstance(exc, OSError):
            raise GlpipeError(f"{path}: cannot write: {_reason(exc)}") from None
        raise
    return tmp, real


def _commit(tmp: str, real: Path, shown) -> None:
    with _guard:
        if _interrupted:
            raise KeyboardInterrupt
        try:
            info = os.lstat(real)
            if not stat.S_ISREG(info.st_mode):  # became something else while we worked
                raise GlpipeError(f"{shown}: is now a {_kind(info.st_mode)}, not a regular file: refusing to write over it")
        except FileNotFoundError:
            pass
        try:
            os.replace(tmp, real)
        except OSError as exc:
            raise GlpipeError(f"{shown}: cannot write: {_reason(exc)}") from None
        finally:
            _temporaries.discard(tmp)


def atomic_write(path, write) -> None:
    """Write one file whole or not at all: ``write(handle)`` fills a temporary file, then a rename.

    Raises GlpipeError (one line) when the target is not a regular file or cannot be written;
    the old file, if any, is left as it was.
    """
    tmp, real = _stage(path, write)
    try:
        _commit(tmp, real, path)
    except BaseException:
        _discard(tmp)
        raise


def write_bytes(path, data: bytes) -> None:
    """``atomic_write`` of bytes."""
    atomic_write(path, lambda handle: handle.write(data))


class Outputs:
    """The files of one command, written all or none (see the module docstring).

    Thread-safe: workers may ``write`` while the main thread does too. Files are renamed in the
    order they were written, so write an index (a report's index.html) last. Every file is whole
    on disk before the first rename; a rename failing after that (the target turned into a
    folder meanwhile) leaves the files renamed before it.
    """

    def __init__(self):
        self._staged: list[tuple[str, Path, str]] = []   # (temporary, real target, as given)
        self._made: list[Path] = []                       # folders this transaction created
        self._lock = threading.Lock()
        self._closed = False

    def __enter__(self) -> "Outputs":
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self.commit()
        else:
            self.abort()

    def folder(self, path) -> Path:
        """Create an output folder (and parents), removed again if the command fails."""
        start = len(self._made)
        make_folder(path, self._made)
        _folders.extend(self._made[start:])
        return Path(path)

    def check(self, *paths) -> None:
        """Refuse now, before any work, the targets that could not be written (None is skipped)."""
        seen = {}
        for path in paths:
            if path is None:
                continue
            real = check_target(path)
            key = os.path.normcase(os.path.abspath(real))
            if key in seen:
                raise GlpipeError(f"{path}: is the same file as the output {seen[key]}: expected a different file "
                                  "for each output")
            seen[key] = path

    def write(self, path, write) -> None:
        """Write ``path``'s contents into its temporary file now; renamed at ``commit``."""
        if self._closed:
            raise GlpipeError(f"{path}: cannot write: the command's outputs were already committed or abandoned")
        tmp, real = _stage(path, write)
        try:
            key = os.path.normcase(os.path.abspath(real))
            with self._lock:
                if self._closed:
                    raise GlpipeError(f"{path}: cannot write: the command's outputs were abandoned")
                if any(os.path.normcase(os.path.abspath(r)) == key for _, r, _ in self._staged):
                    raise GlpipeError(f"{path}: is written twice by one command: expected a different file for each output")
                self._staged.append((tmp, real, str(path)))
        except BaseException:
            _discard(tmp)
            raise

    def write_bytes(self, path, data: bytes) -> None:
        self.write(path, lambda handle: handle.write(data))

    def written(self) -> list[str]:
        """The paths (as given) written so far and not yet committed."""
        with self._lock:
            return [shown for _, _, shown in self._staged]

    def commit(self) -> None:
        """Rename every written file into place (all were written whole already)."""
        if _interrupted:
            self.abort()
            raise KeyboardInterrupt
        with self._lock:
            staged, self._staged, self._closed = self._staged, [], True
        self._forget_folders()
        for k, (tmp, real, shown) in enumerate(staged):
            try:
                _commit(tmp, real, shown)
            except BaseException:
                for later, _, _ in staged[k:]:
                    _discard(later)
                raise

    def abort(self) -> None:
        """Remove every temporary file, and the folders made for this command if left empty."""
        with self._lock:
            staged, self._staged, self._closed = self._staged, [], True
        for tmp, _, _ in staged:
            _discard(tmp)
        _remove_empty(self._made)
        self._forget_folders()

    def _forget_folders(self) -> None:
        for folder in self._made:
            if folder in _folders:
                _folders.remove(folder)
        self._made = []


def _remove_empty(folders) -> None:
    for folder in reversed(list(folders)):
        try:
            folder.rmdir()  # only when empty: never a file the user put there
        except OSError:
            pass


def remove_temporaries() -> None:
    """Remove every temporary file in flight (the signal handlers' clean-up)."""
    for tmp in list(_temporaries):
        _discard(tmp)


def interrupted() -> bool:
    """Whether SIGINT arrived (the CLI then exits 130, whatever the command went on to do)."""
    return _interrupted


def _on_signal(signum, frame) -> None:
    global _interrupted
    if signum == signal.SIGINT:
        _interrupted = True
        remove_temporaries()
        raise KeyboardInterrupt  # Python's own behaviour: the CLI returns 130, --watch stops cleanly
    abandon()
    sys.stderr.flush()
    os._exit(128 + signum)


def abandon() -> None:
    """Before the process exits at once: remove every temporary file in flight and the (empty)
    folders open transactions made, and keep other threads from writing more."""
    # keep other threads from creating or renaming a temporary file while we clean up; the main
    # thread may itself hold the guard (interrupted inside it), hence the timeout
    _guard.acquire(timeout=1.0)
    remove_temporaries()
    _remove_empty(_folders)


def _after_fork_in_child() -> None:
    # a forked child owns none of its parent's temporary files (its SIGTERM must not remove
    # them), and a guard another thread held at the fork would never be released there
    global _guard, _interrupted
    _guard = threading.Lock()
    _temporaries.clear()
    _folders.clear()
    _interrupted = False


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)


def install_signal_handlers() -> None:
    """On SIGTERM and SIGINT, remove the temporary files of writes in flight, then exit
    (SIGTERM: status 128 + 15 at once; SIGINT: KeyboardInterrupt, as Python does). Main thread only."""
    if threading.current_thread() is not threading.main_thread():
        return
    signal.signal(signal.SIGTERM, _on_signal)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # leave a caller's own handler
        signal.signal(signal.SIGINT, _on_signal)


# ---------------------------------------------------------------------------------------------
# Inputs

MiB = 1 << 20


def check_input(path, what: str, max_bytes: int | None = None, error=GlpipeError) -> os.stat_result:
    """The stat of a file to read; ``error`` (one line) unless it is a regular file within
    ``max_bytes``. ``what`` names the file's role in the message ("scene file", "texture")."""
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise error(f"{path}: {what} not found") from None
    except OSError as exc:
        raise error(f"{path}: cannot read {what}: {_reason(exc)}") from None
    if not stat.S_ISREG(info.st_mode):
        raise error(f"{path}: is a {_kind(info.st_mode)}, expected a {what} (a regular file)")
    if max_bytes is not None and info.st_size > max_bytes:
        raise error(f"{path}: {what} is {_size(info.st_size)}, larger than the limit of {_size(max_bytes)}")
    return info


def _size(n: int) -> str:
    return f"{n / MiB:.4g} MiB" if n >= MiB else f"{n} bytes"


def open_input(path, what: str, max_bytes: int | None = None, error=GlpipeError):
    """A binary file object of a checked input (``check_input``); the caller closes it.

    The file is opened without blocking and checked again by its descriptor, so a file swapped
    for a FIFO after the check cannot hang the read.
    """
    check_input(path, what, max_bytes, error)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise error(f"{path}: {what} not found") from None
    except OSError as exc:
        raise error(f"{path}: cannot read {what}: {_reason(exc)}") from None
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode) or (max_bytes is not None and info.st_size > max_bytes):
        os.close(fd)
        check_input(path, what, max_bytes, error)  # the message of what it is now
        raise error(f"{path}: changed while being opened: expected a {what} (a regular file)")
    if hasattr(os, "set_blocking"):
        os.set_blocking(fd, True)
    return os.fdopen(fd, "rb")


def read_input(path, what: str, max_bytes: int, error=GlpipeError) -> bytes:
    """The bytes of a checked input file, at most ``max_bytes`` of them (even if it grows)."""
    with open_input(path, what, max_bytes, error) as handle:
        try:
            data = handle.read(max_bytes + 1)
        except OSError as exc:
            raise error(f"{path}: cannot read {what}: {_reason(exc)}") from None
    if len(data) > max_bytes:
        raise error(f"{path}: {what} is larger than the limit of {_size(max_bytes)}")
    return data
