"""Where brdfdiff's compiled kernels come from: prebuilt in the package, else a user cache.

brdfdiff's kernels are numba functions (``cache=True``).  Compiled on first use they cost
about 100 s of one core on a fresh machine, so an installation built from source (``pip
install .``, ``pip wheel .``) compiles them while the wheel is built
(:mod:`brdfdiff.precompute.prebuild`, run by ``setup.py``) and ships them in
``brdfdiff/_kernels/``: the first comparison then loads them (a few hundred milliseconds).

Each of brdfdiff's dispatchers (made by the :func:`kernel` decorator) gets a two-level cache:

1. **prebuilt** (read only): ``brdfdiff/_kernels/<package>/``, filled when the wheel was
   built.  numba's own index rules decide whether an entry serves this process: the same
   numba version, the same source file contents and bytecode, and the same *target* (LLVM
   triple, CPU name and CPU features).  A wheel built on another kind of CPU, or installed
   beside another numba, therefore finds no entry, and the kernels compile on first use as
   before (:func:`prebuilt_status` says why, and :mod:`brdfdiff.warmup` reports the
   compiling).
2. **user cache** (read and written): :func:`brdfdiff.infra.userdirs.numba_cache_dir`
   (the user cache directory, or ``BRDFDIFF_CACHE_DIR``), or ``NUMBA_CACHE_DIR`` when the
   user set it.  Kernels compiled here are saved here.

No process-wide setting is changed: ``NUMBA_CACHE_DIR`` would change every numba user of
the importing process, and numba's default (``__pycache__`` beside the source) would write
into site-packages.  The hook is numba's documented cache design (``numba.core.caching``: a
``Cache`` picks its ``CacheImpl``, which tries its ``_locator_classes``), specialised by
subclassing, so nothing of numba's is changed.  With a numba whose caching module differs,
kernels keep numba's own cache (a warning is not worth an import-time failure).
"""

from __future__ import annotations

import functools
import json
import os
from pathlib import Path

from brdfdiff.infra.userdirs import numba_cache_dir

__all__ = ["kernel", "cache_root_for_kernels", "prebuilt_root", "prebuilt_status",
           "build_into", "target_description", "BUILD_INFO"]

#: File in the prebuilt folder that records what the kernels were built for.
BUILD_INFO = "BUILD.json"

_build_target: Path | None = None  # set by build_into(): the prebuild writes there


def prebuilt_root() -> Path:
    """The folder of prebuilt kernels: ``_kernels/`` in the installed ``brdfdiff`` package
    (absent in a source checkout, and in an installation whose build skipped them)."""
    return Path(__file__).resolve().parent.parent / "_kernels"


def cache_root_for_kernels() -> str:
    """Where brdfdiff's kernels compiled on this machine are cached: ``NUMBA_CACHE_DIR``
    when set (numba's config), else :func:`~brdfdiff.infra.userdirs.numba_cache_dir`."""
    from numba.core import config

    return config.CACHE_DIR or str(numba_cache_dir())


def build_into(folder: str | os.PathLike) -> None:
    """Make every dispatcher set up from now on save its kernels into ``folder`` (the
    prebuilt layout) instead of the user cache.  For :mod:`brdfdiff.precompute.prebuild`
    only, in a process of its own, before any kernel module is imported."""
    global _build_target
    _build_target = Path(folder)
    _cache_class.cache_clear()


def target_description() -> dict:
    """What numba compiles for in this process: ``{"numba", "python", "triple", "cpu",
    "features"}`` (the parts of numba's cache key that a prebuilt kernel must match)."""
    import sys

    import numba
    from numba.core.registry import cpu_target

    triple, cpu, features = cpu_target.target_context.codegen().magic_tuple()
    return {"numba": numba.__version__, "python": "{}.{}".format(*sys.version_info[:2]),
            "triple": triple, "cpu": cpu, "features": features}


@functools.lru_cache(maxsize=1)
def prebuilt_status() -> tuple[bool, str]:
    """Whether this installation's prebuilt kernels serve this process.

    Returns
    -------
    (bool, str)
        ``(True, "...")`` when the prebuilt folder was built for this numba, Python and CPU;
        else ``(False, reason)``, the reason in words (no prebuilt kernels in this
        installation, or built for another numba, Python or CPU): the kernels then compile
        on first use.
    """
    info_path = prebuilt_root() / BUILD_INFO
    try:
        info = json.loads(info_path.read_text())
    except FileNotFoundError:
        return False, "this installation has no prebuilt kernels (a source checkout, or a " \
                      "build with BRDFDIFF_PREBUILD_KERNELS=0)"
    except (OSError, ValueError) as exc:
        return False, f"cannot read {info_path}: {exc}"
    now = target_description()
    for key, what in (("numba", "numba"), ("python", "Python"), ("triple", "platform"),
                      ("cpu", "CPU"), ("features", "CPU features")):
        if info.get(key) != now[key]:
            return False, (f"the prebuilt kernels were built for {what} "
                           f"{str(info.get(key))[:40]!r}, this process has {str(now[key])[:40]!r}")
    return True, f"prebuilt kernels for numba {now['numba']} on {now['cpu']}"


@functools.lru_cache(maxsize=1)
def _cache_class():
    try:
        from numba.core import caching
    except ImportError:  # pragma: no cover - numba always has it in the pinned versions
        return None
    base = getattr(caching, "UserProvidedCacheLocator", None)
    if (base is None or not hasattr(caching, "FunctionCache")
            or not hasattr(caching, "_SourceFileBackedLocatorMixin")):  # pragma: no cover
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

    class PrebuiltCacheLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
        """The prebuilt folder, one sub-folder per package (``brdfdiff.metrics``), so that
        the same entries serve wherever the package is installed (numba's own locators
        name folders after the absolute path).  The source stamp stays numba's: a hash of
        the source file's contents."""

        root: Path | None = None  # the class of each cache sets it
        writable = False

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self._cache_path = str(self.root / py_func.__module__.rpartition(".")[0])

        def get_cache_path(self):
            return self._cache_path

        def ensure_cache_path(self):
            if self.writable:
                super().ensure_cache_path()

        @classmethod
        def from_function(cls, py_func, py_file):
            if not os.path.exists(py_file):
                return None
            return cls(py_func, py_file)

    def cache_for(locator):
        impl = type("Impl", (caching.CompileResultCacheImpl,), {"_locator_classes": [locator]})
        return type("FunctionCache", (caching.FunctionCache,), {"_impl_class": impl})

    user_cache = cache_for(BrdfdiffCacheLocator)
    if _build_target is not None:  # prebuild: compile into the prebuilt layout, alone
        locator = type("Building", (PrebuiltCacheLocator,),
                       {"root": _build_target, "writable": True})
        return cache_for(locator)
    prebuilt_locator = type("Prebuilt", (PrebuiltCacheLocator,), {"root": prebuilt_root()})
    prebuilt_cache = cache_for(prebuilt_locator)

    class BrdfdiffFunctionCache(user_cache):
        """The user cache, consulted after the prebuilt kernels (which are never written)."""

        def __init__(self, py_func):
            super().__init__(py_func)
            self._prebuilt = prebuilt_cache(py_func) if prebuilt_status()[0] else None

        def load_overload(self, sig, target_context):
            if self._prebuilt is not None and self._enabled:
                data = self._prebuilt.load_overload(sig, target_context)
                if data is not None:
                    return data
            return super().load_overload(sig, target_context)

    return BrdfdiffFunctionCache


def kernel(function=None, /, **options):
    """Compile ``function`` with numba, cached in brdfdiff's two-level cache.

    ``@kernel`` or ``@kernel(parallel=True, fastmath=True, ...)``: :func:`numba.njit` with
    ``cache=True`` and the given options, whose dispatcher loads the prebuilt kernels of this
    installation first, then the user cache (and saves what it compiles there).

    Parameters
    ----------
    function : callable, optional
        The Python function (when used as ``@kernel`` without arguments).
    **options
        numba's ``njit`` options (``parallel``, ``fastmath``, ``inline``, ``error_model``,
        ``nogil``); ``cache`` is always ``True``.

    Returns
    -------
    numba dispatcher, or a decorator making one
    """
    import numba

    def compile_with_cache(py_func):
        dispatcher = numba.njit(cache=True, **options)(py_func)
        cache_class = _cache_class()
        if cache_class is not None:  # an unsupported numba keeps numba's own cache
            dispatcher._cache = cache_class(dispatcher.py_func)
        return dispatcher

    return compile_with_cache if function is None else compile_with_cache(function)
