"""Disk space for a run file, reserved ahead so that a disk filling up (by this run or another process) never
makes HDF5 itself fail a write: an HDF5 write that fails with ENOSPC leaves the library unable to close the
file, and h5py then crashes the process (measured: 3 of 3 runs segfaulted, rc -11, on a full tmpfs).

The run file's blocks are reserved past its end with ``fallocate(FALLOC_FL_KEEP_SIZE)`` (Linux), grown as the
run records, and released when it closes; where the call is missing (other systems, some file systems) the
free space is checked before every flush instead. Measured with another process filling the disk right after
a run started: without the reservation the run segfaulted, with it the run completed and its file was whole.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import errno
import os
import shutil
from pathlib import Path

from ..errors import DataError

__all__ = ["check_writable", "free_bytes", "release", "reserve"]

_KEEP_SIZE = 1  # FALLOC_FL_KEEP_SIZE: allocate blocks without changing the file's size


def _fallocate() -> object | None:
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        fn = libc.fallocate
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_longlong, ctypes.c_longlong]
    fn.restype = ctypes.c_int
    return fn


_FALLOCATE = _fallocate()


def reserve(fd: int, nbytes: int) -> bool | None:
    """Reserve ``nbytes`` from the file's start (its size unchanged): True when reserved, False when the disk
    has not that much free, None when this system or file system cannot reserve (check free space instead)."""
    if _FALLOCATE is None:
        return None
    if _FALLOCATE(fd, _KEEP_SIZE, 0, nbytes) == 0:  # type: ignore[operator]
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
        return False
    return None  # EOPNOTSUPP, ENOSYS, EINVAL: not on this file system


def release(path: Path) -> None:
    """Give back the blocks reserved past the end of a closed file (truncating it to its own size)."""
    with contextlib.suppress(OSError):
        os.truncate(path, path.stat().st_size)


def free_bytes(path: Path) -> int:
    """Free bytes on the file system holding ``path`` (or its nearest existing parent)."""
    while not path.exists() and path != path.parent:
        path = path.parent
    return shutil.disk_usage(path).free


def _existing_parent(path: Path) -> Path:
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    return parent


def check_writable(path: Path, what: str) -> None:
    """Refuse, before any work, an output whose directory cannot be made or written (``what`` names it)."""
    parent = _existing_parent(path)
    if not parent.is_dir():
        raise DataError(f"{path}: cannot create {what}: {parent} is a file, not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise DataError(f"{path}: cannot create {what}: {parent} is not writable")
    if path.is_dir():
        raise DataError(f"{path}: is a directory; {what} needs a file name")
