"""``brdfdiff warmup``: build the tables and compile the kernels ahead of time."""

from __future__ import annotations

import os

from brdfdiff.errors import InvalidInput

from .types import resolution

__all__ = ["register"]


def _cmd_warmup(args) -> int:
    from brdfdiff.table_store import TableStore  # deferred: start-up time of the command line
    from brdfdiff.warmup import warm, warm_kernels  # deferred: start-up time of the command line

    if args.kernels_only:
        if args.tables_only:
            raise InvalidInput("--kernels-only and --tables-only exclude each other")
        n = warm_kernels(log=lambda line: print(line, flush=True))
        print(f"warm: {n} kernel comparisons (numba cache: "
              f"{os.environ.get('NUMBA_CACHE_DIR')})")
        return 0

    store = TableStore(args.tables, log=lambda line: print(line, flush=True))
    report = warm(store, surfaces=args.surface, resolution=args.resolution,
                  log=lambda line: print(line, flush=True), kernels=not args.tables_only)
    print(f"warm: {len(report['tables'])} tables in {report['tables_s']:.1f} s, "
          f"{report['comparisons']} kernel comparisons in {report['kernels_s']:.1f} s "
          f"(numba cache: {os.environ.get('NUMBA_CACHE_DIR')}; tables: {store.directory})")
    return 0


def register(sub) -> None:
    """Add ``warmup`` to the top-level subparsers ``sub``."""
    w = sub.add_parser(
        "warmup", help="build the tables and compile the kernels ahead of time",
        description="Build every shipped table and stack (or those named) and compile every "
        "kernel of the comparison path into numba's cache, so that the first compare, check "
        "or serve of this installation is fast. For container and CI images: run it once "
        "at image build time (with the same BRDFDIFF_CACHE_DIR / NUMBA_CACHE_DIR as at "
        "run time).",
    )
    w.add_argument("--surface", action="append", metavar="NAME",
                   help="table or stack to build (repeatable; default: all)")
    w.add_argument("--resolution", type=resolution, metavar="WxH",
                   help="table size (default: each recipe's)")
    w.add_argument("--tables", metavar="DIR",
                   help="table directory (default: BRDFDIFF_TABLES or the user cache)")
    w.add_argument("--tables-only", action="store_true", help="build tables, compile nothing")
    w.add_argument("--kernels-only", action="store_true",
                   help="compile the kernels only (on a synthetic table), build no table")
    w.set_defaults(func=_cmd_warmup)
