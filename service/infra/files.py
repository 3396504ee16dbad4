"""Files a user names: read with errors that name the path, output folders made ready.

Every front end reads user files (material specs, baselines, ``brdfdiff.toml``) and writes into
user folders (tables, search outputs, experiment reports); a mistake there is the user's, so it
becomes :class:`~brdfdiff.errors.InvalidInput` naming the path and what is wrong, never a
traceback.
"""

from __future__ import annotations

import os
from pathlib import Path

from brdfdiff.errors import InvalidInput

__all__ = ["read_text", "output_directory"]


def read_text(path: str | os.PathLike, what: str, not_found: str | None = None) -> str:
    """The UTF-8 text of the file ``path``.

    Parameters
    ----------
    path : path-like
    what : str
        What the file is, for the messages (``"baseline"``, ``"config"``).
    not_found : str, optional
        The message after ``"{path}: "`` for a missing file (default: the read error's).

    Raises
    ------
    InvalidInput
        ``"{path}: cannot read {what} ({reason})"``, ``"{path}: {what} is not UTF-8 text"``,
        or ``"{path}: {not_found}"``.
    """
    path = Path(path)
    try:
        return path.read_bytes().decode("utf-8")
    except FileNotFoundError as exc:
        if not_found is not None:
            raise InvalidInput(f"{path}: {not_found}") from None
        raise InvalidInput(f"{path}: cannot read {what} ({exc.strerror})") from None
    except OSError as exc:
        raise InvalidInput(f"{path}: cannot read {what} ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise InvalidInput(f"{path}: {what} is not UTF-8 text") from None


def output_directory(path: str | os.PathLike) -> Path:
    """The folder ``path``, created (with its parents) if missing, checked writable.

    Raises
    ------
    InvalidInput
        ``"{path}: cannot create output directory ({reason})"`` or
        ``"{path}: output directory is not writable"``.
    """
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InvalidInput(f"{path}: cannot create output directory ({exc.strerror})") from None
    if not os.access(path, os.W_OK):
        raise InvalidInput(f"{path}: output directory is not writable")
    return path
