"""``brdfdiff tables``: build, inspect and optimize direction tables and view stacks.

The offline stage's commands: each parses its arguments, calls :mod:`brdfdiff.precompute` and
prints what it did.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import replace
from pathlib import Path

from brdfdiff.errors import InvalidInput
from brdfdiff.infra.files import output_directory
from brdfdiff.infra.userdirs import tables_dir
from brdfdiff.tables.naming import (
    file_recipe_digest,
    mismatch,
    parse_table_file_name,
    table_file_name,
)

from . import UsageError
from .types import fraction, positive_int

__all__ = ["register"]

#: Surface families, in the order of ``brdfdiff.precompute.surfaces.SURFACES`` (written out so
#: that parsing arguments does not import numba; a test keeps the two equal).
FAMILIES = ("sphere", "blob", "surface1", "surface2", "surface3", "waves")
#: Objectives of ``tables optimize``, in the order of
#: ``brdfdiff.precompute.optimize.objectives.OBJECTIVES`` (written out so that parsing arguments
#: does not import numba; a test keeps the two equal).
OBJECTIVE_NAMES = ("coverage", "4d", "iso", "variance", "total-variation", "hellinger")


def _cmd_build(args) -> int:
    # deferred: numba and h5py load only when a table is built (command-line start-up time)
    from brdfdiff.precompute.build_file import build_to_file
    from brdfdiff.precompute.recipes import (  # deferred: start-up time
        SHIPPED,
        load_recipe,
        shipped_recipes,
        shipped_stacks,
    )
    from brdfdiff.tables.schema import TableError  # deferred: start-up time

    recipes = shipped_recipes()
    for path in args.recipe or []:
        r = load_recipe(path)
        recipes[r.name] = r
    stacks = shipped_stacks()
    if args.surface:
        names = args.surface
    elif args.recipe:
        names = [load_recipe(p).name for p in args.recipe]
    elif args.all:
        names = list(recipes) + list(stacks)
    else:
        names = [n for n in SHIPPED if n in recipes]
    known = list(recipes) + list(stacks)
    unknown = [n for n in names if n not in known]
    if unknown:
        raise UsageError(f"unknown surface {', '.join(unknown)}; choose from {', '.join(known)}")
    if (args.width is None) != (args.height is None):
        raise UsageError("--width and --height must be given together")
    chosen = []
    for n in names:
        r = recipes[n] if n in recipes else stacks[n]
        if args.width is not None:
            r = r.with_size(args.width, args.height)
        r.validate()
        chosen.append(r)
    out = output_directory(Path(args.out) if args.out else tables_dir())
    for r in chosen:
        t0 = time.perf_counter()
        path = out / table_file_name(r.name, r.width, r.height)
        if path.is_file():  # never replaced without a word
            print(f"replacing {path}: {_why_replaced(path, r)}", file=sys.stderr, flush=True)
        try:
            done = build_to_file(r, path)
        except TableError as exc:
            raise UsageError(str(exc)) from None
        kind = f" ({done['views']} views, union)" if done["views"] > 1 else ""
        print(f"{r.name:12s} {r.width}x{r.height} coverage_4d {100 * done['coverage_4d']:6.2f} "
              f"%{kind} dark {done['dark_fraction']:.3f}  {time.perf_counter() - t0:5.2f} s  "
              f"-> {done['path']}", flush=True)
    return 0


def _why_replaced(path: Path, recipe) -> str:
    """In words: what the file at ``path`` holds compared with ``recipe`` (being rebuilt)."""
    # deferred: numba and h5py load only when a table file is replaced (command-line start-up)
    from brdfdiff.precompute.render import RENDERER_VERSION
    from brdfdiff.tables.schema import TableError  # deferred: start-up time
    from brdfdiff.tables.stackfile import read_any_table  # deferred: start-up time

    try:
        table = read_any_table(path, load_geometry=False)
    except (TableError, KeyError, OSError) as exc:
        return f"it cannot be read ({exc})"
    reasons = mismatch(table, recipe, RENDERER_VERSION)
    return "; ".join(reasons) if reasons else "it matches this recipe; built anew"


def _cmd_list(args) -> int:
    # deferred: the engine, numba and h5py load only when tables are listed (start-up time)
    from brdfdiff.table_store import TableStore
    from brdfdiff.tables.schema import TableError  # deferred: start-up time
    from brdfdiff.tables.stackfile import read_any_table  # deferred: start-up time

    store = TableStore(args.tables, build_missing=True)
    directory = store.directory
    if not directory.is_dir():
        raise UsageError(f"{directory}: no such table directory")
    rows = []
    for path in sorted(directory.glob("*.h5")):
        row = {"file": path.name, "name": None, "width": None, "height": None, "views": None,
               "recipe_digest": None, "renderer_version": None, "used": False, "why": ""}
        try:
            table = read_any_table(path, load_geometry=False)
        except (TableError, KeyError, OSError) as exc:
            row["why"] = f"it cannot be read ({exc})"
            rows.append(row)
            continue
        views = getattr(table, "views", [table])
        row.update(name=table.attrs.get("stack_name") or table.attrs.get("name"),
                   width=table.width, height=table.height, views=len(views),
                   renderer_version=max(int(v.attrs.get("renderer_version", 1))
                                        for v in views))
        try:
            row["recipe_digest"] = file_recipe_digest(table)
        except (KeyError, TypeError):
            pass
        parsed = parse_table_file_name(path.name)
        if parsed is None:
            row["why"] = "its name carries no size (the store reads NAME@WxH.h5)"
        elif parsed[0] not in store.names():
            row["why"] = f"no recipe {parsed[0]!r} (tables build --recipe FILE builds it)"
        else:
            _, reasons = store.check_file(parsed[0], parsed[1:])
            row["used"] = not reasons
            row["why"] = "; ".join(reasons)
        rows.append(row)
    if args.json:
        print(json.dumps({"directory": str(directory), "files": rows}, indent=2))
        return 0
    print(f"{directory}: {len(rows)} table file(s)")
    for r in rows:
        size = f"{r['width']}x{r['height']}" if r["width"] else "?"
        views = f"{r['views']} views" if (r["views"] or 1) > 1 else "1 view"
        digest = (r["recipe_digest"] or "-")[:12]
        status = "used" if r["used"] else f"not used: {r['why']}"
        print(f"  {r['file']:28s} {str(r['name']):16s} {size:>9s} {views:>8s} "
              f"recipe {digest}  {status}")
    return 0


def _cmd_info(args) -> int:
    # deferred: h5py and numba load only when a file is read (command-line start-up time)
    from brdfdiff.tables.schema import table_info
    from brdfdiff.tables.stackfile import is_stack_file, stack_info  # deferred: start-up time

    info = stack_info(args.file) if is_stack_file(args.file) else table_info(args.file)
    print(json.dumps(info, indent=2))
    return 0


def _cmd_export(args) -> int:
    # deferred: h5py and numba load only when a file is read (command-line start-up time)
    from brdfdiff.tables.stackfile import read_any_table, write_direction_csv

    out = Path(args.csv)
    if not out.parent.is_dir():
        raise UsageError(f"{out}: directory {out.parent} does not exist")
    n = write_direction_csv(read_any_table(args.file, load_geometry=False), out)
    print(f"{n} pixels -> {out}")
    return 0


def _cmd_plot(args) -> int:
    # deferred: matplotlib, h5py and numba load only when a figure is drawn (start-up time)
    from brdfdiff.precompute.plot import plot_table
    from brdfdiff.tables.stackfile import read_any_table  # deferred: start-up time

    out = Path(args.out)
    if not out.parent.is_dir():
        raise UsageError(f"{out}: directory {out.parent} does not exist")
    plot_table(read_any_table(args.file, load_geometry=False), out)
    print(f"-> {out}")
    return 0


def _cmd_optimize(args) -> int:
    if args.stack:
        return _cmd_stack(args)
    # deferred: numba and h5py load only when a search runs (command-line start-up time)
    from brdfdiff.precompute.optimize.single_view import OptimizeConfig, search_and_save

    name = args.name or f"{args.family}-opt"
    cfg = OptimizeConfig(family=args.family, evaluations=args.evaluations, seed=args.seed,
                         width=args.width, height=args.height, objective=args.objective,
                         max_dark=args.max_dark, chains=args.chains,
                         keep_top=max(0, args.rerank), start=args.start,
                         tangent_field=args.tangent_field,
                         fov_deg=50.0 if args.fov is None else args.fov)
    done = search_and_save(
        cfg, name, args.out, workers=args.workers, scheduler=args.scheduler,
        checkpoint=args.checkpoint, checkpoint_every=args.checkpoint_every,
        progress=not args.no_progress, rerank_top=args.rerank,
        rerank_size=(args.rerank_width or args.recipe_width,
                     args.rerank_height or args.recipe_height),
        recipe_size=(args.recipe_width, args.recipe_height))
    result, recipe, table = done["result"], done["recipe"], done["table"]
    b = result.best
    print(
        f"{name}: {result.evaluations} evaluations in {result.wall_s:.1f} s "
        f"({result.evals_per_s:.2f} eval/s); best at {args.width}x{args.height}: coverage_4d "
        f"{100 * b['coverage']:.2f} %, coverage_iso {100 * b['coverage_iso']:.2f} %, dark "
        f"{b['dark']:.3f}; at {recipe.width}x{recipe.height}: coverage_4d "
        f"{100 * table.coverage_4d:.2f} %, coverage_iso {100 * table.coverage_iso:.2f} %, "
        f"dark {table.dark_fraction:.3f} ({done['build_s']:.1f} s)",
        flush=True,
    )
    print(f"  recipe -> {done['recipe_path']}\n  table  -> {done['table_path']}\n"
          f"  log    -> {done['log_path']}", flush=True)
    return 0


def _cmd_stack(args) -> int:
    # deferred: numba and h5py load only when a search runs (command-line start-up time)
    from brdfdiff.precompute.optimize.stack import StackConfig, stack_search_and_save
    from brdfdiff.precompute.recipes import (  # deferred: start-up time
        load_recipe,
        load_stack_recipe,
        recipes_dir,
        shipped_stacks,
    )

    name = args.name or f"{args.family}-stack{args.stack}"
    if args.surface_recipe:
        base = load_recipe(args.surface_recipe)
        if base.surface != args.family:
            raise InvalidInput(f"{args.surface_recipe}: surface {base.surface} is not "
                             f"--family {args.family}")
    else:
        opt = recipes_dir() / f"{args.family}-opt.json"
        base = load_recipe(opt if opt.is_file() else recipes_dir() / f"{args.family}.json")
    start = None
    if args.start_stack:
        known = shipped_stacks()
        stack = (known[args.start_stack] if args.start_stack in known
                 else load_stack_recipe(args.start_stack))
        start = [{"scene": v.scene.to_json(), "surface_params": dict(v.surface_params)}
                 for v in stack.views]
        if not args.surface_recipe:
            base = stack.views[0]
    if args.fov is not None:
        base = replace(base, fov_deg=args.fov)
    extra = {k: getattr(args, k) for k in ("t0", "sigma0") if getattr(args, k) is not None}
    cfg = StackConfig(base=base, views=args.stack, evaluations=args.evaluations,
                      seed=args.seed, width=args.width, height=args.height,
                      max_dark=args.max_dark, chains=args.chains,
                      per_view_surface=args.per_view_surface,
                      theta_d_span=tuple(args.theta_d_span) if args.theta_d_span else None,
                      start=start, objective=args.objective, **extra)
    done = stack_search_and_save(cfg, name, args.out, workers=args.workers,
                                 scheduler=args.scheduler, progress=not args.no_progress,
                                 recipe_size=(args.recipe_width, args.recipe_height),
                                 checkpoint=args.checkpoint,
                                 checkpoint_every=args.checkpoint_every)
    result, tables = done["result"], done["tables"]
    searched = "coverage_iso" if cfg.iso else "coverage_4d"
    print(
        f"{name}: {result.evaluations} evaluations in {result.wall_s:.1f} s "
        f"({result.evals_per_s:.2f} eval/s); union {searched} at {args.width}x{args.height} "
        f"{100 * result.coverage_union:.2f} %; at {args.recipe_width}x{args.recipe_height} "
        f"union coverage_4d {100 * done['union']:.2f} %, coverage_iso "
        f"{100 * done['union_iso']:.2f} % (views: "
        + ", ".join(f"{100 * t.coverage_4d:.2f} %/{100 * t.coverage_iso:.2f} %/dark "
                    f"{t.dark_fraction:.3f}" for t in tables)
        + ")",
        flush=True,
    )
    print(f"  recipe -> {done['recipe_path']}\n  stack  -> {done['stack_path']}\n"
          f"  log    -> {done['log_path']}", flush=True)
    print(json.dumps(result.scenes), flush=True)
    return 0


def register(sub) -> None:
    """Add ``tables build|list|info|export|plot|optimize`` to the top-level subparsers."""
    tables = sub.add_parser("tables", help="build and inspect direction tables")
    tsub = tables.add_subparsers(dest="tables_command", required=True,
                                 parser_class=sub._parser_class)

    b = tsub.add_parser(
        "build",
        help="build the shipped tables and stacks from their recipes",
        description="Render the shipped recipes (tables/recipes, installed as package data) "
        "into HDF5 direction tables and view stacks (format: tables/FORMAT.md). Default: the "
        "five shipped tables at their recipe size.",
    )
    b.add_argument("--surface", action="append", metavar="NAME",
                   help="recipe or stack name (repeatable; default: the five shipped tables)")
    b.add_argument("--all", action="store_true", help="build every recipe and stack")
    b.add_argument("--recipe", action="append", metavar="FILE",
                   help="build a recipe JSON file (format: tables/FORMAT.md; repeatable)")
    b.add_argument("--width", type=positive_int, help="override the recipe width (pixels)")
    b.add_argument("--height", type=positive_int, help="override the recipe height (pixels)")
    b.add_argument("--out", metavar="DIR",
                   help="output directory (default: BRDFDIFF_TABLES or the user cache, "
                   "e.g. ~/.cache/brdfdiff/tables); each file is NAME@WxH.h5, the name "
                   "compare, check and serve look for; a file already there is replaced, "
                   "with a line on stderr saying what it held")
    b.set_defaults(func=_cmd_build)

    ls = tsub.add_parser(
        "list", help="the table files of a directory and whether the store uses them",
        description="List every .h5 file of the table directory with its name, size, views, "
        "recipe digest and whether compare/check/serve would use it: a file serves only "
        "under its own name NAME@WxH.h5 (tables/FORMAT.md), at that size, written by this "
        "renderer version and from the same recipe; otherwise the reason is shown.")
    ls.add_argument("--tables", metavar="DIR",
                    help="table directory (default: BRDFDIFF_TABLES or the user cache)")
    ls.add_argument("--json", action="store_true", help="print JSON instead of a table")
    ls.set_defaults(func=_cmd_list)

    i = tsub.add_parser("info", help="JSON summary of a table or stack",
                        description="Print surface, size, coverage_4d, dark_fraction and the "
                        "conventions of a direction table as JSON; for a view stack, the "
                        "union coverage and one record per view.")
    i.add_argument("file")
    i.set_defaults(func=_cmd_info)

    e = tsub.add_parser("export", help="per-pixel direction list as CSV",
                        description="Write x, y, mask and the four angles (degrees) of every "
                        "surface pixel as CSV; a stack gets a leading view column.")
    e.add_argument("file")
    e.add_argument("--csv", required=True, metavar="OUT")
    e.set_defaults(func=_cmd_export)

    pl = tsub.add_parser("plot", help="coverage, theta_h/theta_d and mask figures as PNG",
                         description="Onion-slice coverage unfolded to 2D (HFM16 Fig. 10), the "
                         "theta_h/theta_d histogram (Fig. 14) and a mask preview; for a "
                         "stack, the union over its views.")
    pl.add_argument("file")
    pl.add_argument("--out", required=True, metavar="PNG")
    pl.set_defaults(func=_cmd_plot)
    _register_optimize(tsub)


def _register_optimize(tsub) -> None:
    o = tsub.add_parser(
        "optimize",
        help="simulated annealing of surface + scene parameters for coverage (HFM16 Sec. 4)",
        description="Anneal the 10 parameters of HFM16 Section 4 (6 scene parameters for "
        "sphere and blob) for 4D direction coverage with dark <= --max-dark, at a small search "
        "size; write the best as a recipe JSON, its table (HDF5, recipe size) and a JSON log. "
        "With --stack K, anneal K scenes of one fixed surface for the union coverage and "
        "write a stacked table.",
    )
    o.add_argument("--family", required=True, choices=FAMILIES)
    o.add_argument("--evaluations", type=positive_int, default=600, metavar="N")
    o.add_argument("--seed", type=int, default=0, metavar="S")
    o.add_argument("--width", type=positive_int, default=160, help="search image width (160)")
    o.add_argument("--height", type=positive_int, default=120, help="search image height (120)")
    o.add_argument("--objective", choices=list(OBJECTIVE_NAMES), default="coverage",
                   help="what the search maximises: coverage (alias 4d, default) the share of "
                   "the 13^4 onion cells of the 4D domain; iso the share of the 1,183 cells "
                   "of the isotropic domain (coverage_iso, what counts for isotropic "
                   "materials); variance, total-variation, hellinger the uniformity of the "
                   "4D histogram.  --stack takes coverage/4d or iso (union coverage)")
    o.add_argument("--fov", type=float, default=None, metavar="DEG",
                   help="vertical field of view of the searched tables, 1-120 degrees "
                   "(default 50 as HFM16; a stack: its --surface-recipe's).  A wider view "
                   "widens the band of light-to-camera angles one image holds, which bounds "
                   "coverage_iso")
    o.add_argument("--max-dark", type=fraction, default=0.10, metavar="F")
    o.add_argument("--checkpoint", metavar="FILE",
                   help="resume from FILE when it exists; rewritten atomically every "
                   "--checkpoint-every evaluations")
    o.add_argument("--checkpoint-every", type=positive_int, default=50, metavar="M")
    o.add_argument("--workers", type=positive_int, default=None, metavar="K",
                   help="worker processes (default: all cores); never changes the result")
    o.add_argument("--scheduler", metavar="ADDRESS",
                   help="evaluate on a Dask cluster (tcp://HOST:PORT; needs brdfdiff[dask]; "
                   "see docs/scale.md); never changes the result; --workers is then ignored")
    o.add_argument("--tangent-field", choices=("radial", "azimuthal", "fixed", "swirl"),
                   default="radial",
                   help="tangent field of the searched tables (default radial; a stack "
                   "takes its --surface-recipe's)")
    o.add_argument("--start", choices=("baseline", "random"), default="baseline",
                   help="where chain 0 starts: the family's shipped recipe (default) or a "
                   "random point like the other chains")
    o.add_argument("--chains", type=positive_int, default=4, metavar="C",
                   help="annealing chains (part of the result, default 4)")
    o.add_argument("--out", metavar="DIR",
                   help="output directory for the recipe, the table and the log (default: the "
                   "table directory, BRDFDIFF_TABLES or the user cache, with the recipe in its "
                   "recipes/ and the log in its optimize-logs/; recipes there are listed "
                   "with the shipped ones)")
    o.add_argument("--name", help="recipe name (default FAMILY-opt, FAMILY-stackK)")
    o.add_argument("--recipe-width", type=positive_int, default=640)
    o.add_argument("--recipe-height", type=positive_int, default=480)
    o.add_argument("--rerank", type=int, default=8, metavar="N",
                   help="keep the N best distinct feasible candidates and pick the best of them "
                   "re-evaluated at the rerank size (0: off; default 8)")
    o.add_argument("--rerank-width", type=positive_int, default=None,
                   help="re-evaluation width (default --recipe-width)")
    o.add_argument("--rerank-height", type=positive_int, default=None,
                   help="re-evaluation height (default --recipe-height)")
    o.add_argument("--stack", type=positive_int, default=None, metavar="K",
                   help="optimise K views of one surface for the union coverage")
    o.add_argument("--surface-recipe", metavar="FILE",
                   help="--stack: recipe whose surface is used (default FAMILY-opt if shipped, "
                   "else FAMILY)")
    o.add_argument("--per-view-surface", action="store_true",
                   help="--stack: every view also searches the family's surface parameters "
                   "(default: all views show the --surface-recipe's surface)")
    o.add_argument("--theta-d-span", nargs=2, type=float, metavar=("LO", "HI"),
                   help="--stack: feasible only if the views' lit pixels reach theta_d < LO "
                   "and >= HI degrees (e.g. 2 80)")
    o.add_argument("--start-stack", metavar="NAME|FILE",
                   help="--stack: every chain starts from this stack's views (a shipped stack "
                   "or a stack recipe file), e.g. to refine it at the recipe size")
    o.add_argument("--t0", type=float, default=None, metavar="T",
                   help="--stack: first temperature (relative score change; default 0.05)")
    o.add_argument("--sigma0", type=float, default=None, metavar="S",
                   help="--stack: first proposal step in unit coordinates (default 0.2)")
    o.add_argument("--no-progress", action="store_true")
    o.set_defaults(func=_cmd_optimize)


