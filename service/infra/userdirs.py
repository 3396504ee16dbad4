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
from pathlib import Path

__all__ = ["cache_root", "tables_dir", "numba_cache_dir"]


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
    """Where brdfdiff's compiled kernels go: ``$NUMBA_CACHE_DIR`` or ``cache_root()/numba``
    (:mod:`brdfdiff.infra.kernel_cache`, for brdfdiff's own kernels only)."""
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    return cache_root() / "numba"
