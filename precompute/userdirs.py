"""Where brdfdiff keeps what it builds at run time: never inside the installed package.

Everything built at run time (direction tables, numba's compiled kernels) goes under one
per-user cache directory, the platform's convention (``platformdirs.user_cache_path``):
``~/.cache/brdfdiff`` on Linux (``$XDG_CACHE_HOME/brdfdiff`` when set),
``~/Library/Caches/brdfdiff`` on macOS, ``%LOCALAPPDATA%\\brdfdiff\\Cache`` on Windows.

Environment overrides, in order of precedence:

``BRDFDIFF_TABLES``
    the directory of built tables (``--tables`` on the command line overrides it in turn);
``NUMBA_CACHE_DIR``
    numba's own setting, left alone when the user set it;
``BRDFDIFF_CACHE_DIR``
    the root of both (``tables/`` and ``numba/`` below it), e.g. a volume in a container.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["cache_root", "tables_dir", "numba_cache_dir", "configure_numba_cache"]


def cache_root() -> Path:
    """The per-user cache directory of brdfdiff (``$BRDFDIFF_CACHE_DIR`` when set)."""
    env = os.environ.get("BRDFDIFF_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    import platformdirs

    return Path(platformdirs.user_cache_path("brdfdiff", appauthor=False))


def tables_dir() -> Path:
    """Directory of built direction tables: ``$BRDFDIFF_TABLES`` or ``cache_root()/tables``."""
    env = os.environ.get("BRDFDIFF_TABLES")
    if env:
        return Path(env).expanduser()
    return cache_root() / "tables"


def numba_cache_dir() -> Path:
    """Where the ``brdfdiff`` command has numba write compiled kernels: ``$NUMBA_CACHE_DIR``
    or ``cache_root()/numba`` (:func:`configure_numba_cache`; a library caller's numba keeps
    its own choice)."""
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    return cache_root() / "numba"


def configure_numba_cache() -> None:
    """Point numba's kernel cache at :func:`numba_cache_dir` unless the user chose one.

    Process-wide (numba reads ``NUMBA_CACHE_DIR`` and ``numba.config.CACHE_DIR``; it has no
    per-function cache directory), so only brdfdiff's own processes call it: the ``brdfdiff``
    command (every subcommand, ``serve`` included) before any kernel is defined, and through
    the environment the worker and helper processes it starts.  ``import brdfdiff`` does not:
    a program that imports the library keeps numba's own choice (``NUMBA_CACHE_DIR`` if set,
    else ``__pycache__`` beside the sources when writable, else numba's user-wide cache).

    An ``NUMBA_CACHE_DIR`` already in the environment, even empty (numba's default), is the
    user's or the parent process's choice and is kept.  Works whether or not numba was already
    imported (the cache locator reads ``numba.config.CACHE_DIR`` when each ``cache=True``
    function is defined).
    """
    if "NUMBA_CACHE_DIR" in os.environ:
        return
    path = str(numba_cache_dir())
    os.environ["NUMBA_CACHE_DIR"] = path
    config = sys.modules.get("numba.core.config")
    if config is not None:
        config.CACHE_DIR = path
