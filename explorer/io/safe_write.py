"""Writes that replace nothing but a regular file, and commit all of a command's files at once.

:func:`atomic_write` writes beside its destination into a temporary file named
``.<name>.explorer-<pid>-<random>.tmp`` and renames it over the destination; it refuses a
destination that exists and is not a regular file (a symlink, a directory, a FIFO, a device).

Inside :func:`staged`, the renames wait until the block ends without an exception: then they
are done together with SIGINT and SIGTERM held back, so an interrupt or a failure anywhere
in the block leaves every destination as it was (the temporaries are removed, folders the
block created are removed again if empty). A temporary left by a killed process (its pid no
longer runs) is removed by the next commit into that folder.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
import shutil
import signal
import stat
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

from explorer.exceptions import InvalidInputError

_TMP = re.compile(r"^\..+\.explorer-(\d+)-[0-9a-f]+\.tmp$")


class _Stage:
    def __init__(self) -> None:
        self.pending: list[tuple[Path, Path]] = []  # (temporary, destination)
        self.made_dirs: list[Path] = []


_local = threading.local()
#: Every destination a :func:`staged` block of this process has committed, in order (the
#: command line tells an interrupt that came after its files were written from one before).
COMMITTED: list[Path] = []


def _stage() -> _Stage | None:
    return getattr(_local, "stage", None)


def check_destination(path: str | Path) -> Path:
    """``path`` if a file may be written there: absent, or a regular file (not a symlink).

    Raises:
        InvalidInputError: it is a symlink, a folder, a FIFO, a device or a socket.
    """
    p = Path(path)
    try:
        st = os.lstat(p)
    except FileNotFoundError:
        return p
    except OSError as exc:
        raise InvalidInputError(f"cannot write {p}: {exc.strerror}") from exc
    if stat.S_ISREG(st.st_mode):
        return p
    kind = _kind(st.st_mode)
    raise InvalidInputError(f"refusing to replace {p}: it is {kind}, not a regular file")


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISDIR, "a folder"),
                       (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def check_folder(path: str | Path, files: tuple[str, ...] = ()) -> Path:
    """``path`` if it is (or can be made) a folder we can write ``files`` into.

    Checks, without changing anything: an existing ``path`` is a folder (a symlink to
    one is allowed); otherwise the nearest existing ancestor is a folder; we may create
    files there (``access(2)``, which also answers for root: an immutable folder or a
    read-only file system); each of ``files`` that exists is a regular file.

    Raises:
        InvalidInputError: any of these fails.
    """
    p = Path(path)
    probe = p
    while not os.path.lexists(probe):
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        what = "is not a folder" if probe == p else f"cannot be made: {probe} is not a folder"
        raise InvalidInputError(f"output folder {p} {what}")
    if not os.access(probe, os.W_OK | os.X_OK):  # the kernel's answer: root, immutable,
        raise InvalidInputError(  # read-only mounts included, and nothing is changed
            f"output folder {p} cannot be written: {probe} is read-only for us"
        )
    if probe == p:
        for name in files:
            check_destination(p / name)
    return p


def temp_name(folder: Path, name: str) -> Path:
    """A temporary's name for ``name`` in ``folder`` (removed by the next run if left)."""
    return folder / f".{name}.explorer-{os.getpid()}-{secrets.token_hex(4)}.tmp"


def _mkdirs(folder: Path, stage: _Stage | None) -> None:
    missing = []
    p = folder
    while not os.path.lexists(p) and p.parent != p:
        missing.append(p)
        p = p.parent
    for d in reversed(missing):
        if stage is not None:  # known before it exists: an interrupt cannot come between
            stage.made_dirs.append(d)
        try:
            d.mkdir()
        except FileExistsError:  # someone else's: never ours to remove
            if stage is not None:
                stage.made_dirs.remove(d)


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], Any]) -> None:
    """Call ``write(file)`` on a temporary file beside ``path``, then rename it over ``path``.

    Inside :func:`staged` the rename waits for the end of the block.

    Raises:
        InvalidInputError: ``path`` exists and is not a regular file.
    """
    path = Path(path)
    check_destination(path)
    stage = _stage()
    tmp: Path | None = None
    try:
        _mkdirs(path.parent, stage)
        for _ in range(100):
            tmp = temp_name(path.parent, path.name)  # named before it exists (see except)
            try:
                fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
                break
            except FileExistsError:
                continue
        else:
            raise FileExistsError(errno.EEXIST, "no unique temporary name", str(path.parent))
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual permissions
        if stage is not None:
            for old, dest in stage.pending:
                if dest == path:  # written twice in one block: the last one counts
                    old.unlink(missing_ok=True)
            stage.pending = [(t, d) for t, d in stage.pending if d != path]
            stage.pending.append((tmp, path))
            tmp = None  # the stage has it now
            return
        check_destination(path)
        os.replace(tmp, path)
        tmp = None
        remove_stale_temporaries(path.parent)
    except BaseException:  # an interrupt may come anywhere, even before the file exists
        if tmp is not None:
            tmp.unlink(missing_ok=True)
        raise


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temporaries(folder: str | Path) -> list[Path]:
    """Remove our temporaries in ``folder`` whose writing process no longer runs."""
    removed: list[Path] = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    for name in names:
        m = _TMP.match(name)
        if m and not _alive(int(m.group(1))):
            p = Path(folder) / name
            with contextlib.suppress(OSError):
                mode = os.lstat(p).st_mode
                if stat.S_ISREG(mode):
                    p.unlink()
                    removed.append(p)
                elif stat.S_ISDIR(mode):
                    shutil.rmtree(p)
                    removed.append(p)
    return removed


@contextlib.contextmanager
def staged_folder(out: str | Path) -> Iterator[Path]:
    """A hidden temporary folder beside ``out`` whose files move into ``out`` at the end.

    For writers that do not go through :func:`atomic_write`: the files they leave in the
    yielded folder are moved into ``out`` together (SIGINT and SIGTERM held back) when the
    block ends well; on an exception the folder is removed and ``out`` is as it was.
    """
    out = Path(out)
    stage = _Stage()
    for d in [out, *out.parents]:
        if os.path.lexists(d):
            break
        stage.made_dirs.append(d)
    _mkdirs(out, None)
    tmp = out / f".stage.explorer-{os.getpid()}-{secrets.token_hex(4)}.tmp"
    try:
        tmp.mkdir()
        yield tmp
        with _signals_held():
            names = sorted(os.listdir(tmp))
            for name in names:
                check_destination(out / name)
            for name in names:
                os.replace(tmp / name, out / name)
                COMMITTED.append(out / name)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _discard(stage)
        raise
    shutil.rmtree(tmp, ignore_errors=True)
    remove_stale_temporaries(out)


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    sigs = {signal.SIGINT, signal.SIGTERM}
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


@contextlib.contextmanager
def staged(*folders: str | Path) -> Iterator[list[Path]]:
    """Hold back the renames of :func:`atomic_write` until the block ends well.

    Yields the list that receives the committed paths. On an exception (an interrupt
    included) nothing is renamed, the temporaries are removed and so are the folders
    the block made (through :func:`atomic_write`, or ``folders`` and their parents made by
    anyone), if empty.
    """
    if _stage() is not None:  # nested: the outer block commits
        yield []
        return
    stage = _Stage()
    for folder in folders:
        missing = []
        p = Path(folder)
        while not os.path.lexists(p) and p.parent != p:
            missing.append(p)
            p = p.parent
        stage.made_dirs.extend(reversed(missing))
    _local.stage = stage
    committed: list[Path] = []
    try:
        yield committed
    except BaseException:
        _local.stage = None
        _discard(stage)
        raise
    _local.stage = None
    try:
        with _signals_held():
            for _tmp, dest in stage.pending:
                check_destination(dest)
            for tmp, dest in stage.pending:
                os.replace(tmp, dest)
                committed.append(dest)
                COMMITTED.append(dest)
    except BaseException:
        _discard(stage)
        raise
    for folder in {d.parent for _, d in stage.pending}:
        remove_stale_temporaries(folder)


def _discard(stage: _Stage) -> None:
    for tmp, _ in stage.pending:
        with contextlib.suppress(OSError):
            tmp.unlink()
    for d in sorted(set(stage.made_dirs), key=lambda q: len(q.parts), reverse=True):
        with contextlib.suppress(OSError):
            d.rmdir()  # only if empty
