"""Atomic output: a file, or a whole folder of results, appears complete or not at all.

`atomic_path` writes one file to a temporary name beside the target and renames it into
place. `result_folder` does the same for a run's folder: every file is written into a staging
folder beside ``--out``, which then replaces ``--out`` in one step (Linux ``renameat2``
exchange; elsewhere two renames), so a reader never sees a new ``placement.yaml`` beside an
old ``map.png``. `output_lock` refuses a second run into the same folder while one is
writing. `check_output_folder` / `check_output_file` prove a path is usable before any work.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from camplan.errors import InputError


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path to write; on success it replaces ``path``, on error it is removed.

    The temporary name keeps the final suffix, so writers that pick a format from it
    (matplotlib, numpy) behave as for ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_orphans(path)
    handle, name = tempfile.mkstemp(dir=path.parent, prefix=f"{_temporary_prefix(path)}"
                                    f"{os.getpid()}-", suffix=path.suffix)
    os.close(handle)
    temporary = Path(name)
    try:
        yield temporary
        os.chmod(temporary, 0o666 & ~_umask())  # mkstemp makes 0600; results are for sharing
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def _temporary_prefix(path: Path) -> str:
    return f".{path.stem}.camplan-"


def _remove_orphans(path: Path) -> None:
    """Remove temporary files of ``path`` left by processes that died (SIGKILL) mid-write."""
    prefix = _temporary_prefix(path)
    for orphan in path.parent.glob(f"{prefix}*{path.suffix}"):
        pid = orphan.name[len(prefix):].split("-", 1)[0]
        if pid.isdigit() and not _alive(int(pid)):
            with contextlib.suppress(OSError):
                orphan.unlink()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def _umask() -> int:
    current = os.umask(0)
    os.umask(current)
    return current


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as temporary:
        temporary.write_text(text)
    return Path(path)


# ------------------------------------------------------------------ checks before any work
def _existing_ancestor(path: Path) -> Path:
    path = Path(os.path.abspath(path))
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _writable_folder(folder: Path, option: str, target: Path) -> None:
    """Raise `InputError` unless files can be created in ``folder`` (or where it will be)."""
    ancestor = _existing_ancestor(folder)
    if not ancestor.is_dir():
        raise InputError(f"{ancestor} is a file; no folder can be created under it",
                         field=str(target), path=option)
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise InputError(f"{ancestor} is not writable", field=str(target), path=option)
    try:  # access() does not know every reason (ACLs, immutable folders): try it
        tempfile.TemporaryDirectory(dir=ancestor, prefix=".camplan-probe-").cleanup()
    except OSError as error:
        raise InputError(f"cannot write in {ancestor} ({error.strerror or error})",
                         field=str(target), path=option) from None


def check_output_folder(out: str | Path, option: str = "--out",
                        replaceable: frozenset[str] = frozenset()) -> Path:
    """Prove ``out`` can receive a result folder: not a file, not under a file, writable, and
    — since a run replaces the whole folder — new, empty or holding only ``replaceable``
    files (a previous run's results), and not the current folder or one above it."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("is a file, not a folder", field=str(out), path=option)
    if out.exists():
        resolved, here = out.resolve(), Path.cwd().resolve()
        if resolved == here or resolved in here.parents:
            raise InputError("is the current folder or one above it; a run replaces its "
                             f"{option} folder as a whole, so name a new folder", field=str(out),
                             path=option)
        foreign = sorted(p.name for p in out.iterdir()
                         if p.name not in replaceable or not p.is_file())
        if foreign:
            raise InputError(f"holds {foreign[0]!r}"
                             f"{f' and {len(foreign) - 1} more' if len(foreign) > 1 else ''}"
                             f", which is not a result of this command; a run replaces its "
                             f"{option} folder as a whole, so name a new or empty folder",
                             field=str(out), path=option)
    _writable_folder(out.parent, option, out)
    return out


def check_output_file(path: str | Path, option: str, suffix: str | None = None) -> Path:
    """Prove ``path`` can be written: the right suffix, not a folder, its folder writable."""
    path = Path(path)
    if suffix is not None and path.suffix.lower() != suffix:
        raise InputError(f"expected a {suffix} file", field=str(path), path=option)
    if path.is_dir():
        raise InputError("is a folder, not a file", field=str(path), path=option)
    _writable_folder(path.parent, option, path)
    return path


# ------------------------------------------------------------------ a folder as a unit
def _lock_path(out: Path) -> Path:
    return out.parent / f".{out.name}.lock"


def _staging_prefix(out: Path) -> str:
    return f".{out.name}.partial-"


@contextmanager
def output_lock(out: str | Path, option: str = "--out") -> Iterator[None]:
    """Hold the lock of result folder ``out``; `InputError` when another run holds it.

    The lock is an advisory ``flock`` on ``.<name>.lock`` beside ``out`` (released by the
    kernel if the process dies); leftovers of killed runs are removed once it is held.
    """
    out = Path(out)
    created = _missing_folders(out.parent)
    out.parent.mkdir(parents=True, exist_ok=True)
    lock = _lock_path(out)
    while True:
        handle = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as error:
            owner = os.pread(handle, 32, 0).decode("ascii", "replace").strip() or "?"
            os.close(handle)
            if error.errno in (errno.EWOULDBLOCK, errno.EACCES):
                raise InputError(f"another camplan run (pid {owner}) is writing this folder; "
                                 f"wait for it or choose another --out", field=str(out),
                                 path=option) from None
            raise
        # the file may have been removed by the previous holder between open and lock
        if os.path.exists(lock) and os.stat(lock).st_ino == os.fstat(handle).st_ino:
            break
        os.close(handle)
    try:
        os.ftruncate(handle, 0)
        os.pwrite(handle, f"{os.getpid()}\n".encode(), 0)
        for stale in out.parent.glob(f"{_staging_prefix(out)}*"):
            shutil.rmtree(stale, ignore_errors=True)
        yield
    finally:
        with contextlib.suppress(OSError):
            os.unlink(lock)
        os.close(handle)
        for folder in created:  # a failed run leaves no folder behind it either
            with contextlib.suppress(OSError):
                folder.rmdir()


def _missing_folders(folder: Path) -> list[Path]:
    """The folders ``mkdir(parents=True)`` would create, deepest first."""
    missing = []
    folder = Path(os.path.abspath(folder))
    while not folder.exists() and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    return missing


@contextmanager
def result_folder(out: str | Path) -> Iterator[Path]:
    """Yield an empty staging folder beside ``out``; when the block succeeds the staging
    folder replaces ``out`` as a whole, otherwise it is removed. Hold `output_lock` around it.
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=out.parent, prefix=_staging_prefix(out)))
    try:
        yield staging
        os.chmod(staging, 0o777 & ~_umask())
        _swap_into_place(staging, out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)  # the new files, or the previous run's


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(first: Path, second: Path) -> bool:
    """Swap two paths atomically (Linux renameat2); False when the system cannot."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                          ctypes.c_uint]
    if renameat2(_AT_FDCWD, os.fsencode(first), _AT_FDCWD, os.fsencode(second),
                 _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(code, os.strerror(code), str(second))


def _swap_into_place(staging: Path, out: Path) -> None:
    """Make ``staging`` be ``out``; the previous ``out`` ends up at ``staging``."""
    if not out.exists():
        os.rename(staging, out)
        return
    if _exchange(staging, out):
        return
    aside = out.parent / f"{_staging_prefix(out)}old-{os.getpid()}"
    os.rename(out, aside)
    os.rename(staging, out)
    os.rename(aside, staging)
