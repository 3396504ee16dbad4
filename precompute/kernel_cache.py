"""brdfdiff's compiled kernels cache in brdfdiff's directory, with no process-wide setting.

numba caches a ``cache=True`` function where its locators say: ``NUMBA_CACHE_DIR`` (one
process-wide setting), else ``__pycache__`` beside the source when writable, which for an
installed brdfdiff is the installed package.  Neither is acceptable for a library: the first
changes every numba user of the importing process, the second writes into site-packages.
:func:`use_brdfdiff_cache` gives brdfdiff's own dispatchers, and only those, a cache whose one
locator is :func:`brdfdiff.precompute.userdirs.numba_cache_dir` (the user cache directory, or
``BRDFDIFF_CACHE_DIR``), or ``NUMBA_CACHE_DIR`` when the user set it.  Every module that
defines ``cache=True`` kernels calls it on its namespace after the definitions, before any
kernel compiles.

The hook is numba's documented cache design (``numba.core.caching``: a ``Cache`` picks its
``CacheImpl``, which tries its ``_locator_classes``), specialised by subclassing, so nothing
of numba's is changed.  With a numba whose caching module differs, kernels keep numba's own
cache (a warning is not worth an import-time failure).
"""

from __future__ import annotations

import functools
import os

__all__ = ["use_brdfdiff_cache", "cache_root_for_kernels"]


def cache_root_for_kernels() -> str:
    """Where brdfdiff's kernels are cached: ``NUMBA_CACHE_DIR`` when set (numba's config),
    else :func:`~brdfdiff.precompute.userdirs.numba_cache_dir`."""
    from numba.core import config

    from .userdirs import numba_cache_dir

    return config.CACHE_DIR or str(numba_cache_dir())


@functools.lru_cache(maxsize=1)
def _cache_class():
    try:
        from numba.core import caching
    except ImportError:  # pragma: no cover - numba always has it in the pinned versions
        return None
    base = getattr(caching, "UserProvidedCacheLocator", None)
    if base is None or not hasattr(caching, "FunctionCache"):  # pragma: no cover
        return None

    class BrdfdiffCacheLocator(base):
        """numba's user-provided-directory locator with brdfdiff's directory."""

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self._cache_path = os.path.join(cache_root_for_kernels(),
                                            self.get_suitable_cache_subpath(py_file))

        @classmethod
        def from_function(cls, py_func, py_file):
            # the mixin's rule (a source file that exists), without base's NUMBA_CACHE_DIR test
            return super(base, cls).from_function(py_func, py_file)

    class BrdfdiffCacheImpl(caching.CompileResultCacheImpl):
        _locator_classes = [BrdfdiffCacheLocator]

    class BrdfdiffFunctionCache(caching.FunctionCache):
        _impl_class = BrdfdiffCacheImpl

    return BrdfdiffFunctionCache


def use_brdfdiff_cache(namespace: dict) -> int:
    """Give every caching numba dispatcher in ``namespace`` (a module's ``globals()``)
    brdfdiff's cache directory.

    Returns
    -------
    int
        How many dispatchers now use it (0 with an unsupported numba: numba's default stays).
    """
    from numba.core.caching import NullCache
    from numba.core.dispatcher import Dispatcher

    cache_class = _cache_class()
    if cache_class is None:  # pragma: no cover
        return 0
    n = 0
    for obj in list(namespace.values()):
        if isinstance(obj, Dispatcher) and not isinstance(obj._cache, (NullCache, cache_class)):
            obj._cache = cache_class(obj.py_func)
            n += 1
    return n
