"""brdfdiff: compare BRDFs from a single optimized image (Havran, Filip, Myszkowski 2016).

The public Python API (numpydoc docstrings on each; all are imported on first use, so
``import brdfdiff`` itself is cheap)::

    import brdfdiff

    result = brdfdiff.compare(
        {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}},
        {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}},
        surfaces=["surface2"], resolution=(160, 120))
    result.surfaces["surface2"].metrics["delta_e2000"]
    result.to_json()          # the document `brdfdiff compare --json` writes

See :mod:`brdfdiff.api` for ``compare``, ``compare_batch`` (many tests against one reference,
as one table), ``render``, ``check``, ``rank_surfaces``, ``load_brdf``, ``parse_brdf``,
``list_tables``, ``load_table`` and ``build_table``.

Layout: the repository's ``service/`` folder is this package, ``precompute/`` is
:mod:`brdfdiff.precompute` (the offline stage) and ``tables/`` is :mod:`brdfdiff.tables`
(the shipped recipes, as package data).
"""

from __future__ import annotations

# Importing brdfdiff changes nothing in the importing process: no environment variable, no
# setting of numba, matplotlib or the C heap.  The brdfdiff command sets its own numba cache
# directory and heap thresholds (brdfdiff.cli.main); a library caller may opt in to the heap
# tuning with brdfdiff.infra.allocator.tune_allocator().

_API = ("compare", "render", "check", "load_brdf", "parse_brdf", "list_tables", "load_table",
        "build_table", "CompareResult", "BRDFError", "warmup", "rank_surfaces",
        "compare_batch", "BatchResult", "user_brdf")

__all__ = ["__version__", *_API]


def __getattr__(name: str):
    if name == "__version__":
        from .engine import version  # deferred: names load on first use

        return version()
    if name in _API:
        from . import api  # deferred: names load on first use

        return getattr(api, name)
    raise AttributeError(f"module 'brdfdiff' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
