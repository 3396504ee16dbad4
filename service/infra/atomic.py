"""The one way brdfdiff writes a file: a temporary name in the same directory, then a rename.

A reader (another process, a crash, a full disk) sees either the old file or the complete new
one, never a half-written file: the data is written to ``.NAME.XXXX.tmp`` beside the
destination, flushed to disk (``fsync``), then moved into place with :func:`os.replace`
(atomic on POSIX and Windows within one file system).  The new file gets the permissions of
an ordinary file under the process umask (``0o666 & ~umask``), not the 0600 of
:func:`tempfile.mkstemp`.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from brdfdiff.errors import InvalidInput

__all__ = ["temp_path", "commit", "atomic_path", "write_bytes_atomic", "write_json_atomic"]


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


#: The process umask, read once at import (reading it means setting it, which is not
#: thread-safe, so it is not read again).
_UMASK = _umask()


def temp_path(final: str | os.PathLike, suffix: str = ".tmp") -> Path:
    """A new, empty temporary file beside ``final`` with ordinary permissions.

    Raises
    ------
    OSError
        When the directory does not exist or is not writable.
    """
    final = Path(final)
    directory = final.parent if str(final.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=suffix, dir=directory)
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)
    finally:
        os.close(fd)
    return Path(tmp)


def commit(tmp: str | os.PathLike, final: str | os.PathLike, durable: bool = True) -> Path:
    """Move ``tmp`` onto ``final``; ``durable``: flush it to disk first (then the directory
    entry), so that the new content survives a power loss, not only a crash of the process.

    ``durable=False`` still never shows a reader a partial file (the rename is atomic); it is
    for caches that can be rebuilt (the service's result records), where the two fsyncs would
    cost about a millisecond per request.
    """
    if not durable:
        os.replace(tmp, final)
        return Path(final)
    fd = os.open(tmp, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, final)
    with contextlib.suppress(OSError):  # not every platform can open a directory
        dfd = os.open(Path(final).parent if str(Path(final).parent) else ".", os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    return Path(final)


@contextlib.contextmanager
def atomic_path(final: str | os.PathLike, suffix: str = ".tmp",
                durable: bool = True) -> Iterator[Path]:
    """Context manager: yields a temporary path; on success it becomes ``final``, on any
    exception it is removed and ``final`` is untouched.

    >>> with atomic_path("out.txt") as tmp:        # doctest: +SKIP
    ...     Path(tmp).write_text("complete")
    """
    tmp = temp_path(final, suffix)
    try:
        yield tmp
        commit(tmp, final, durable)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_bytes_atomic(path: str | os.PathLike, data: bytes, durable: bool = True) -> Path:
    """Write ``data`` to ``path`` atomically (``durable``: see :func:`commit`)."""
    with atomic_path(path, durable=durable) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_json_atomic(path: str | os.PathLike, data: Any, indent: int | None = 2,
                      allow_nan: bool = False) -> Path:
    """Write ``data`` as JSON to ``path`` atomically (strict JSON unless ``allow_nan``).

    Raises
    ------
    ValueError
        When the directory of ``path`` does not exist, or ``data`` holds a non-finite float.
    """
    final = Path(path)
    if not (final.parent if str(final.parent) else Path(".")).is_dir():
        raise InvalidInput(f"{final}: directory {final.parent} does not exist")
    text = json.dumps(data, indent=indent, allow_nan=allow_nan)
    with atomic_path(final) as tmp:
        tmp.write_text(text + ("\n" if indent is not None else ""))
    return final
