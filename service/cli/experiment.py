"""``brdfdiff experiment sensitivity``: the HFM16 metric-sensitivity experiment (Fig. 15)."""

from __future__ import annotations

import shlex
import sys

from brdfdiff.errors import InvalidInput, NotFound
from brdfdiff.infra.files import output_directory

from .types import comma_list, positive_int, resolution

__all__ = ["register"]


def _cmd_sensitivity(args) -> int:
    # deferred: start-up time of the command line
    from brdfdiff.experiments import sensitivity as sx
    from brdfdiff.table_store import TableStore  # deferred: start-up time of the command line

    out = output_directory(args.out)
    surfaces = None
    if args.surfaces:
        surfaces = [s for item in args.surfaces for s in comma_list(item)]
    metrics = [m for item in args.metrics for m in comma_list(item)] if args.metrics else None
    materials = list(comma_list(args.materials)) if args.materials else None
    filters = list(comma_list(args.filters)) if args.filters else None
    store = TableStore(log=lambda line: print(line, flush=True))
    try:
        result = sx.run_experiment(
            surfaces=surfaces, metrics=metrics, materials=materials, filters=filters,
            n_levels=args.levels, resolution=args.resolution, workers=args.workers,
            store=store, region=args.region, log=lambda line: print(line, flush=True))
    except NotFound as exc:
        raise InvalidInput(str(exc)) from None
    command = "brdfdiff " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    csv_path = sx.write_csv(out / "sensitivity.csv", result["rows"])
    summary = sx.sensitivity_ratios(result["rows"], result["metrics"], result["surfaces"])
    png = sx.write_plot(
        out / "sensitivity.png", result["rows"], result["metrics"], result["filters"],
        result["surfaces"],
        title=f"metric vs filter level, mean over materials "
              f"({result['resolution'][0]}x{result['resolution'][1]}, region "
              f"{result['region']})")
    jpath, mpath = sx.write_summary(out, result, summary, command)
    if sx.BASELINE_SURFACE in result["surfaces"]:
        print(sx.summary_markdown(summary, result["surfaces"]))
    print(f"{result['tasks']} tasks in {result['seconds']:.1f} s -> {csv_path}, {png}, "
          f"{jpath}, {mpath}")
    return 0


def register(sub) -> None:
    """Add ``experiment sensitivity`` to the top-level subparsers ``sub``."""
    # deferred: start-up time of the command line
    from brdfdiff.experiments.sensitivity import FILTER_LEVELS, MATERIALS

    exp = sub.add_parser("experiment", help="reproduce experiments of HFM16")
    # same parser class as the top level, so usage errors exit 2 with one line
    esub = exp.add_subparsers(dest="experiment_command", required=True,
                              parser_class=sub._parser_class)
    s = esub.add_parser(
        "sensitivity",
        help="metric response to BRDF degradations per surface (HFM16 Fig. 15)",
        description="Tabulate six analytic materials (3 isotropic, 3 anisotropic) in the UTIA "
        "layout, degrade them with the Section 5.1 filters (smoothing 4..20 samples, "
        "flattening 0.2..1 on anisotropic materials, resampling 15..75 deg), compare "
        "reference vs degraded on each surface with every available metric and write "
        "sensitivity.csv, sensitivity.png, summary.json and summary.md into DIR.",
    )
    s.add_argument("--out", required=True, metavar="DIR", help="output directory")
    s.add_argument("--resolution", type=resolution, metavar="WxH",
                   help="table size (default: the recipes', 640x480)")
    s.add_argument("--surfaces", nargs="+", metavar="NAME",
                   help="surfaces (names or a comma list; default: all five shipped)")
    s.add_argument("--metrics", nargs="+", metavar="NAME",
                   help="metrics (names or a comma list; default: every available one)")
    s.add_argument("--materials", metavar="LIST",
                   help=f"comma list from {', '.join(MATERIALS)} (default all)")
    s.add_argument("--filters", metavar="LIST",
                   help=f"comma list from {', '.join(FILTER_LEVELS)} (default all)")
    s.add_argument("--levels", type=positive_int, metavar="N",
                   help="use level 0 and the first N paper levels of each filter (default 5)")
    s.add_argument("--workers", type=positive_int, default=1, metavar="K",
                   help="worker processes over (material, filter, level) (default 1)")
    s.add_argument("--region", choices=("image", "lit"), default="image",
                   help="metrics over the whole image (default, as the paper) or lit pixels")
    s.set_defaults(func=_cmd_sensitivity)
