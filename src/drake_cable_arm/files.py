"""Writing files safely: as a unit (temporaries beside the targets, then renames), only into
folders proven writable first, and with every temporary removed on every way out.

Temporaries are named ``.tmp-<pid>-<random>-<target name>``: one that a killed process left
(SIGKILL, power loss) is recognised by its dead pid and removed by the next write into the
same folder (``remove_stale_temporaries``).

A study holds its folder with ``FolderLock`` for the whole run: a second run into the same
folder refuses in one line while the first holds it; the lock is the kernel's (``flock``), so
a run that was killed holds nothing and its ``.lock`` file is simply taken over. A run writes
only inside the folder it was given and never through a symbolic link planted in it
(``refuse_links``); a file that is a link is replaced by the rename, not followed.
"""

import contextlib
import fcntl
import os
import signal
import stat
import tempfile
import threading
import time

from .errors import ConfigError, OutputError

LOCK_NAME = ".lock"
# What a checked read takes at most unless its caller says (a study's Parquet part, a log).
MAX_READ_BYTES = 2_000_000_000

TMP_PREFIX = ".tmp-"


def write_together(items):
    """Writes several files as a unit: all of them or none.

    Args:
        items: ``(path, write, binary)`` triples; ``write(file)`` writes one file's content.

    Every file is first written to a temporary beside its target; only when all are written
    are they renamed into place, in the given order (put last the file whose presence means
    "complete"), with SIGINT and SIGTERM held back during the renames. On any failure or
    signal every temporary is removed and the targets are as they were. A failed write
    (disk full, permissions) raises OutputError with one line naming the file.
    """
    items = [(os.fspath(path), write, binary) for path, write, binary in items]
    temporaries = []
    try:
        for path, write, binary in items:
            folder = os.path.dirname(os.path.abspath(path))
            remove_stale_temporaries(folder)
            try:
                fd, tmp = tempfile.mkstemp(
                    dir=folder,
                    prefix=f"{TMP_PREFIX}{os.getpid()}-",
                    suffix=f"-{os.path.basename(path)}",
                )
                temporaries.append(tmp)
                with os.fdopen(fd, "wb" if binary else "w") as f:
                    write(f)
                os.chmod(tmp, 0o666 & ~_umask())
            except OSError as err:
                raise OutputError(
                    f"cannot write {path}: {err.strerror or err}; nothing was replaced"
                ) from None
        with signals_held():
            for tmp, (path, _, _) in zip(list(temporaries), items):
                try:
                    os.replace(tmp, path)
                except OSError as err:
                    raise OutputError(f"cannot write {path}: {err.strerror or err}") from None
                temporaries.remove(tmp)
    finally:
        for tmp in temporaries:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
    return [path for path, _, _ in items]


def atomic_write(path, write, binary=False):
    """Calls ``write(file)`` on a temporary file beside ``path``, then renames it into place, so
    no partial file survives a crash or a signal (``write_together`` of one file)."""
    write_together([(path, write, binary)])


def remove_stale_temporaries(folder):
    """Removes the temporaries in ``folder`` whose writing process no longer exists."""
    with contextlib.suppress(OSError):
        for name in os.listdir(folder):
            if not name.startswith(TMP_PREFIX):
                continue
            pid = name[len(TMP_PREFIX) :].split("-", 1)[0]
            if pid.isdigit() and not _alive(int(pid)):
                with contextlib.suppress(OSError):
                    os.unlink(os.path.join(folder, name))


def _alive(pid):
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # exists, someone else's
    return True


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


_HOLD = {"depth": 0, "pending": []}  # signals_held in the main thread, and what came meanwhile
_STOP = {"signum": 0, "depth": 0}  # the signal a stop handler took (``note_stop``)


def note_stop(signum):
    """A handler that stops the job (``studies.execution.interrupt_signals``) took ``signum``."""
    _STOP["signum"] = _STOP["signum"] or signum


def stop_requested() -> int:
    """The signal that is stopping this job (0: none): code that catches an error from inside
    Drake (which pybind11 may have made of the signal's exception) re-raises it then, rather
    than treating it as a failure of the run."""
    return _STOP["signum"]


@contextlib.contextmanager
def stop_scope():
    """The block of a job's stop handlers: the outermost one starts with no stop noted."""
    if _STOP["depth"] == 0:
        _STOP["signum"] = 0
    _STOP["depth"] += 1
    try:
        yield
    finally:
        _STOP["depth"] -= 1


@contextlib.contextmanager
def signals_held():
    """Within the block SIGINT and SIGTERM wait; a signal that came meanwhile is delivered on
    exit, after the block's work is whole (elsewhere than the main thread: a no-op).

    Two layers: the main thread's signal mask, and, since the kernel may deliver a signal to
    another thread (a pool's) whose C handler then has the main thread run the Python handler
    at its next bytecode, ``defer_if_held`` for handlers that raise (``studies.execution``)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    _HOLD["depth"] += 1
    try:
        yield
    finally:
        _HOLD["depth"] -= 1
        pending = []
        if _HOLD["depth"] == 0:  # taken before the mask is lifted: nothing stays behind
            pending, _HOLD["pending"] = _HOLD["pending"], []
        signal.pthread_sigmask(signal.SIG_SETMASK, old)  # a blocked signal is handled now
        for signum in dict.fromkeys(pending):
            handler = signal.getsignal(signum)
            if callable(handler):
                handler(signum, None)  # the deferred one, outside the block


def defer_if_held(signum) -> bool:
    """For a signal handler that raises: True within ``signals_held`` (the signal is kept and
    handed to its handler when the block ends), else False (handle it now)."""
    if _HOLD["depth"] and threading.current_thread() is threading.main_thread():
        _HOLD["pending"].append(signum)
        return True
    return False


def writable_dir(path, field="out_dir", label=None):
    """Creates ``path`` if needed and proves it can be written (ValueError naming ``field``
    otherwise, as ``label`` where given: ``"--out: the run's folder"``)."""
    path = os.fspath(path)
    label = label or field
    if os.path.exists(path) and not os.path.isdir(path):
        mode = os.stat(path).st_mode
        what = "a file" if stat.S_ISREG(mode) else file_kind(mode)
        raise ConfigError(
            f"{label} {path!r} is {what}, not a folder: give a folder (it is created if missing)",
            path=field,
        )
    try:
        os.makedirs(path, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=f"{TMP_PREFIX}{os.getpid()}-write-"):
            pass
    except FileExistsError:
        raise ConfigError(
            f"{label} {path!r} cannot be created: a part of it is a file, not a folder", path=field
        ) from None
    except OSError as err:
        raise ConfigError(
            f"{label} {path!r} cannot be written: {err.strerror or err}", path=field
        ) from None
    return path


def check_outputs(folder, names, field="out_dir"):
    """Proves before a run that ``folder`` (created if missing) can hold the files ``names``:
    ValueError naming ``field`` when ``folder`` is a file or read-only, or a target is a
    folder. Returns the target paths."""
    writable_dir(folder, field, f"{field}: the run's folder")
    paths = [os.path.join(folder, name) for name in names]
    for path in paths:
        if os.path.isdir(path):
            raise ConfigError(
                f"{field}: {path!r} is a folder, so the run could not be saved "
                "there: remove it or choose another --out",
                path=field,
            )
    return paths


def builtin_or_file(ref, builtin, builtin_path, what):
    """The file of ``ref``: ``builtin_path(ref)`` for a name in ``builtin``, else ``ref`` itself
    if it is an existing .yaml/.yml file; ValueError naming ``what`` otherwise."""
    if ref in builtin:
        return builtin_path(ref)
    if str(ref).endswith((".yaml", ".yml")):
        return check_regular(str(ref), f"{what} file")
    raise ConfigError(
        f"{what} = {ref!r} is unknown: choose one of {', '.join(builtin)} or give a .yaml file",
        path=what,
    )


def refuse_links(root, field="--out"):
    """ConfigError naming the first symbolic link inside the folder ``root`` (``root`` itself
    may be one: the user named it): a run writes only inside its folder, never through a
    link planted there."""
    for folder, dirs, files in os.walk(root, followlinks=False):
        for name in sorted(dirs + files):
            path = os.path.join(folder, name)
            if os.path.islink(path):
                raise ConfigError(
                    f"{field} {root!r} holds a symbolic link {os.path.relpath(path, root)!r} "
                    f"(to {os.readlink(path)!r}): a run writes only inside its folder and "
                    "never follows a link; remove it or choose another folder",
                    path=field,
                )


def inside(root, *names, field="--out"):
    """``os.path.join(root, *names)`` when it stays inside ``root`` (no ``..``, no absolute
    part, no link on the way); ConfigError naming ``field`` otherwise."""
    path = os.path.join(root, *names)
    real_root = os.path.realpath(root)
    if os.path.commonpath([real_root, os.path.realpath(path)]) != real_root or any(
        os.path.isabs(n) or ".." in os.path.normpath(n).split(os.sep) for n in names
    ):
        shown = os.path.join(*names)
        raise ConfigError(
            f"{field}: {shown[:80]!r} would be written outside {root!r}: a run writes only "
            "inside the folder it is given",
            path=field,
        )
    return path


class FolderLock:
    """An exclusive lock on the folder ``path`` for a whole run (a context manager)::

        with FolderLock(out_dir, "--out"):
            ...  # claim the folder, run, write

    Entering refuses in one line (ConfigError naming ``field``) when another live run holds
    the folder, or when the folder holds a symbolic link; a ``.lock`` left by a killed run is
    taken over (the kernel released it with the process). The file holds the holder's pid and
    start time, which the refusal quotes.
    """

    def __init__(self, path, field="--out"):
        self.path = os.fspath(path)
        self.field = field
        self._fd = None
        self.stale = ""  # what a killed run left, if anything (for a caller's note)

    def __enter__(self):
        writable_dir(self.path, self.field)
        lock = os.path.join(self.path, LOCK_NAME)
        if os.path.islink(lock):
            raise ConfigError(
                f"{self.field} {self.path!r}: {LOCK_NAME} is a symbolic link: remove it",
                path=self.field,
            )
        flags = os.O_RDWR | os.O_CREAT | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0)
        try:
            fd = os.open(lock, flags, 0o644)  # O_NONBLOCK: a FIFO planted there never waits
        except OSError as err:
            raise ConfigError(
                f"{self.field} {self.path!r}: cannot create {LOCK_NAME}: {err.strerror or err}",
                path=self.field,
            ) from None
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            os.close(fd)
            raise ConfigError(
                f"{self.field} {self.path!r}: {LOCK_NAME} is {file_kind(mode)}, not a regular "
                "file: remove it",
                path=self.field,
            )
        os.set_blocking(fd, True)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = _read_small(fd)
            os.close(fd)
            raise ConfigError(
                f"{self.field} {self.path!r} is in use by another run ({holder or 'pid ?'}): "
                "wait for it to finish or choose another folder",
                path=self.field,
            ) from None
        previous = _read_small(fd)
        if previous:
            self.stale = previous
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} since {time.strftime('%H:%M:%S')}".encode(), 0)
        self._fd = fd
        try:
            refuse_links(self.path, self.field)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc):
        fd, self._fd = self._fd, None
        if fd is not None:
            with contextlib.suppress(OSError):
                os.ftruncate(fd, 0)
            os.close(fd)  # releases the lock; the empty file stays (removing it would race)
        return False


def _read_small(fd):
    with contextlib.suppress(OSError):
        return os.pread(fd, 200, 0).decode(errors="replace").strip()
    return ""


# --- reading ------------------------------------------------------------------------------


def file_kind(mode) -> str:
    """What a ``st_mode`` is, in words: "a FIFO (named pipe)", "a character device", ..."""
    for test, words in (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return words
    return "not a regular file"


def open_regular(
    path, what, max_bytes=MAX_READ_BYTES, folder=False, why="", named=True, field=None
):
    """``path`` opened for reading (binary) when it is a regular file of at most ``max_bytes``
    (``folder``: a folder is also accepted, and then its path is returned, not opened).

    The one way the package opens a file it reads: the file is opened without blocking
    (``O_NONBLOCK``, so a FIFO or a device never waits for a writer) and checked on the open
    descriptor (``fstat``), so a link to ``/dev/zero``, a FIFO, a socket or a device is refused
    before one byte is read. ConfigError, one line naming ``what`` and the file: it does not
    exist, is not a regular file (which kind it is), is too large (``why``: the reason of the
    bound, in words), or cannot be read (``named=False``: ``what`` alone names it); its
    ``path`` is ``field``, the field or option that names the file, if any."""
    path = os.fspath(path)
    label = f"{what} {_quoted(path)}" if named else what
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        where = "is a broken symbolic link" if os.path.islink(path) else "does not exist"
        raise ConfigError(f"{label} {where}", file=path, path=field) from None
    except OSError as err:
        with contextlib.suppress(OSError):  # a socket cannot be opened: say what it is
            mode = os.stat(path).st_mode
            if not stat.S_ISREG(mode) and not (folder and stat.S_ISDIR(mode)):
                raise ConfigError(
                    f"{label} is {file_kind(mode)}, not a regular file: give a file",
                    file=path,
                    path=field,
                ) from None
        raise ConfigError(
            f"{label} cannot be read: {err.strerror or err}", file=path, path=field
        ) from None
    try:
        info = os.fstat(fd)
        if folder and stat.S_ISDIR(info.st_mode):
            os.close(fd)
            return path
        if not stat.S_ISREG(info.st_mode):
            raise ConfigError(
                f"{label} is {file_kind(info.st_mode)}, not a regular file: give a file",
                file=path,
                path=field,
            )
        if info.st_size > max_bytes:
            raise ConfigError(
                f"{label} is {_size(info.st_size)}: at most {_size(max_bytes)} is read"
                + (f" ({why})" if why else ""),
                file=path,
                path=field,
            )
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_regular(path, what, max_bytes=MAX_READ_BYTES, named=True, why="", field=None) -> bytes:
    """The bytes of ``path`` as ``open_regular`` checks it (never more than ``max_bytes``:
    a file that grows while it is read is refused as too large)."""
    label = f"{what} {_quoted(path)}" if named else what
    with open_regular(path, what, max_bytes, named=named, why=why, field=field) as f:
        try:
            data = f.read(max_bytes + 1)
        except OSError as err:
            raise ConfigError(
                f"{label} cannot be read: {err.strerror or err}", file=str(path), path=field
            ) from None
    if len(data) > max_bytes:
        raise ConfigError(
            f"{label} is larger than {_size(max_bytes)}: at most that is read",
            file=str(path),
            path=field,
        )
    return data


def check_regular(path, what, folder=False, field=None):
    """``path`` when ``open_regular`` would open it (ConfigError otherwise); nothing is read."""
    found = open_regular(path, what, float("inf"), folder, field=field)
    if not isinstance(found, str):
        found.close()
    return os.fspath(path)


def _quoted(path, limit=200):
    text = repr(str(path))
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _size(n):
    if n >= 1e6:
        return f"{n / 1e6:.3g} MB"
    if n >= 1e3:
        return f"{n / 1e3:.3g} kB"
    return f"{int(n)} bytes"
