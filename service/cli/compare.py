"""``brdfdiff render``, ``compare`` and ``degrade``: the comparison engine on the command line.

Each command parses its arguments, calls the engine and reports; no numerics here.
"""

from __future__ import annotations

from pathlib import Path

from brdfdiff.errors import InvalidInput
from brdfdiff.infra.atomic import write_json_atomic

from .types import positive_int, resolution

__all__ = ["register", "format_table"]


def load_brdf(text: str, label: str):
    """A BRDF from a CLI argument (a measured file, inline JSON, ``@spec.json``); errors are
    ``ValueError`` starting with ``label``."""
    from brdfdiff.brdf import load_brdf as load  # deferred: start-up time of the command line

    return load(text, label)


def _store():
    from brdfdiff.table_store import TableStore  # deferred: start-up time of the command line

    return TableStore(log=lambda line: print(line, flush=True))


# ------------------------------------------------------------------------------------- render
def _cmd_render(args) -> int:
    import numpy as np

    # deferred: start-up time of the command line
    from brdfdiff.display import DisplaySettings, to_display
    from brdfdiff.engine import render  # deferred: start-up time of the command line
    from brdfdiff.imageio import write_exr, write_png  # deferred: start-up time of the command line

    out = Path(args.out)
    suffix = out.suffix.lower()
    if suffix not in (".exr", ".png"):
        raise InvalidInput(f"{out}: output must end in .exr (linear) or .png (display preview)")
    if not out.parent.is_dir():
        raise InvalidInput(f"{out}: directory {out.parent} does not exist")
    brdf = load_brdf(args.brdf, "BRDF")
    size = (args.width, args.height) if args.width else None
    if (args.width is None) != (args.height is None):
        raise InvalidInput("--width and --height must be given together")
    image, st = render(brdf, args.surface, size, store=_store())
    if suffix == ".exr":
        write_exr(out, image)
    else:
        disp, _, info = to_display(image, image, st.lit_mask, DisplaySettings())
        write_png(out, disp)
    lit = st.lit_mask
    peak = float(np.max(image[lit])) if lit.any() else 0.0
    print(f"{args.surface} {image.shape[1]}x{image.shape[0]}: {int(lit.sum())} lit pixels, "
          f"peak radiance {peak:.4g} -> {out}")
    return 0


# ------------------------------------------------------------------------------------ compare
def format_table(result) -> str:
    """A readable text table: one row per metric, one column per surface."""
    names = list(result.surfaces)
    keys: list[str] = []
    for s in result.surfaces.values():
        for k in s.metrics:
            if k not in keys:
                keys.append(k)
    width = max([len(k) for k in keys] + [6])
    head = f"{'metric':<{width}s} " + " ".join(f"{n:>12s}" for n in names)
    lines = [head, "-" * len(head)]
    choice = getattr(result, "reproducibility", {}).get("surface_choice") or {}
    if choice.get("chosen") == "default":  # say which surface was chosen, and why
        lines.insert(0, f"surface {', '.join(choice['surfaces'])} (the default: "
                        f"{choice['reason']}; --surface NAME for another)")
    for k in keys:
        cells = []
        for n in names:
            v = result.surfaces[n].metrics.get(k)
            cells.append(f"{v:12.5g}" if v is not None else f"{'-':>12s}")
        lines.append(f"{k:<{width}s} " + " ".join(cells))
    lines += [line for n in names if (line := format_missing(result, n))]
    return "\n".join(lines)


def format_missing(result, name: str) -> str:
    """The line that says how many pixels of surface ``name`` were left out because a BRDF has
    no measurement there ("" when none were: brdfdiff.engine.MISSING_DATA_RULE)."""
    s = result.surfaces[name]
    n = int(getattr(s, "missing_pixels", 0) or 0)
    if not n:
        return ""
    rec = (getattr(result, "reproducibility", {}).get("metrics", {}).get(name, {})
           .get("missing_data", {}))
    return (f"{name}: {n} pixel{'s' if n != 1 else ''} left out of every metric and map: no "
            f"measurement there (REF {rec.get('reference_pixels', '?')}, TEST "
            f"{rec.get('test_pixels', '?')} pixels hit missing bins); the values above, the "
            "maxima included, come from measured pixels only")


def format_blind_spots(result) -> str:
    """One paragraph per surface: what share of the BRDF difference the surface sees."""
    lines = []
    for name, s in result.surfaces.items():
        b = s.blind_spot
        if b is None:
            continue
        if b.visible_fraction is None:
            lines.append(f"{name}: blind spot: {b.reason}")
            continue
        lines.append(f"{name}: sees {100 * b.visible_fraction:.1f} % of the BRDF difference "
                     f"on the {_DOMAIN_WORDS[b.domain]} (domain_error {b.domain_error:.4g}, "
                     f"{b.measure})")
        if b.visible_fraction < WARN_VISIBLE_FRACTION:
            lines.append("  warning: most of this difference lies where the surface does not "
                         "look")
        for r in b.unseen_regions:
            lines.append(f"  unseen: {r['description']}")
    return "\n".join(lines)


#: Below this visible_fraction the CLI, the viewer and the gate warn.
WARN_VISIBLE_FRACTION = 0.5

#: How the text output names each blind-spot domain.
_DOMAIN_WORDS = {"4d": "4D domain (13^4 onion cells)",
                 "isotropic": "isotropic domain (1,183 cells; both BRDFs are isotropic)"}


def _print_ranking(rows) -> None:
    domain = rows[0]["domain"] if rows else "4d"
    cov = "coverage_4d" if domain == "4d" else "coverage_iso"
    print(f"blind spots on the {_DOMAIN_WORDS[domain]}")
    print(f"{'surface':18s} {'views':>5s} {cov:>12s} {'visible':>8s}  "
          "largest unseen region")
    for r in rows:
        vis = ("-" if r["visible_fraction"] is None
               else f"{100 * r['visible_fraction']:.1f} %")
        region = r["unseen_regions"][0]["description"] if r["unseen_regions"] else ""
        print(f"{r['surface']:18s} {r['views']:5d} {100 * r['coverage']:10.2f} % "
              f"{vis:>8s}  {region}")
    if rows and rows[0]["visible_fraction"] is None:
        print(rows[0]["reason"])


def _write_result_maps(directory: Path, result) -> None:
    # deferred: start-up time of the command line
    from brdfdiff.blindspot import write_blindspot_figure
    from brdfdiff.maps import write_maps  # deferred: start-up time of the command line

    directory.mkdir(parents=True, exist_ok=True)
    for name, s in result.surfaces.items():
        write_maps(directory, s.reference_linear, s.test_linear, s.reference_display,
                   s.test_display, s.maps, prefix=f"{name}_", no_data=s.missing_mask)
        if s.blind_spot is not None and s.blind_spot.visible_fraction is not None:
            write_blindspot_figure(s.blind_spot, directory / f"{name}_blindspot.png",
                                   title=name)


def _cmd_compare(args) -> int:
    # deferred: start-up time of the command line
    from brdfdiff.engine import compare_many, rank_surfaces
    from brdfdiff.maps import MAP_NAMES  # deferred: start-up time of the command line

    tests = list(args.test)
    ref = load_brdf(args.reference, "REF")
    several = len(tests) > 1
    loaded = [load_brdf(t, f"TEST {k + 1}" if several else "TEST") for k, t in enumerate(tests)]
    if args.json and not Path(args.json).parent.is_dir():
        raise InvalidInput(f"{args.json}: directory {Path(args.json).parent} does not exist")
    if args.rank_surfaces:
        store = _store()
        rankings = []
        for k, test in enumerate(loaded):
            if several:
                print(f"== TEST {k + 1}: {tests[k]}")
            rows = rank_surfaces(ref, test, surfaces=args.surface, resolution=args.resolution,
                                 store=store, measure=args.blind_spot_measure,
                                 samples_per_axis=args.blind_spot_samples,
                                 domain=args.blind_spot_domain)
            _print_ranking(rows)
            rankings.append(rows)
        if args.json:
            domain = rankings[0][0]["domain"] if rankings and rankings[0] else "4d"
            doc = {"measure": args.blind_spot_measure, "domain": domain,
                   "samples_per_cell": args.blind_spot_samples ** (4 if domain == "4d" else 3)}
            if several:
                doc["rankings"] = rankings
            else:
                doc = {"ranking": rankings[0], **doc}
            write_json_atomic(args.json, doc)
            print(f"json -> {args.json}")
        return 0
    metrics = [m.strip() for m in args.metrics.split(",") if m.strip()] if args.metrics else None
    maps = list(MAP_NAMES) if args.maps else None
    if args.maps:
        Path(args.maps).mkdir(parents=True, exist_ok=True)
    # one reference, every test: its render and display side are prepared once (on a
    # machine without prebuilt kernels, the first use compiles them, with progress on stderr:
    # brdfdiff.infra.kernels.ensure_kernels)
    results = compare_many(ref, loaded, surfaces=args.surface, metrics=metrics, maps=maps,
                           resolution=args.resolution, region=args.region, store=_store(),
                           blind_spot=not args.no_blind_spot,
                           blind_spot_measure=args.blind_spot_measure,
                           blind_spot_samples=args.blind_spot_samples,
                           blind_spot_domain=args.blind_spot_domain,
                           implementation=args.implementation)
    for k, result in enumerate(results):
        if several:
            print(f"== TEST {k + 1}: {tests[k]}")
        print(format_table(result))
        spots = format_blind_spots(result)
        if spots:
            print(spots)
        if args.maps:
            _write_result_maps(Path(args.maps) / f"test{k + 1}" if several else Path(args.maps),
                               result)
    summary = None
    if several:  # the batch as one table: a row per TEST and surface (brdfdiff.batch)
        from brdfdiff.batch import BatchResult  # deferred: start-up time of the command line

        summary = BatchResult(results)
        print(f"== summary: {len(results)} TESTs against REF")
        print(summary.to_text(first=1))
    if args.maps:
        print(f"maps -> {args.maps}" + (" (one folder test<k> per TEST)" if several else ""))
    if args.json:
        from brdfdiff.json_safe import json_safe  # deferred: start-up time of the command line

        doc = (results[0].to_json() if not several else
               {"reference": results[0].to_json()["reference"],
                "results": [r.to_json() for r in results],
                "summary": json_safe(summary.to_records())})
        write_json_atomic(args.json, doc)
        print(f"json -> {args.json}")
    return 0


# ------------------------------------------------------------------------------------ degrade
def _cmd_degrade(args) -> int:
    from brdfdiff.brdf import BRDFError, degrade_file  # deferred: start-up time of the command line

    try:
        degrade_file(args.input, args.output, args.filter, args.level)
    except BRDFError as exc:
        raise InvalidInput(str(exc)) from None
    print(f"{args.filter} level {args.level:g}: {args.input} -> {args.output}")
    return 0


def register(sub) -> None:
    """Add ``render``, ``compare`` and ``degrade`` to the top-level subparsers ``sub``."""
    brdf_help = ("a measured file (MERL .binary, UTIA .bin, RGL .bsdf, brdfdiff .h5), an "
                 "analytic JSON spec inline ('{\"model\": \"ggx\", \"params\": {...}}'), or "
                 "@spec.json")

    r = sub.add_parser(
        "render", help="shade one BRDF on one surface (EXR or PNG)",
        description="Shade a BRDF from a direction table: L = f_r cos(theta_i) I / d^2 at lit "
        "pixels (I = 1 W/sr), 0 elsewhere. .exr writes linear float RGB, .png a tone-mapped "
        "preview (99th-percentile exposure, sRGB).",
    )
    r.add_argument("brdf", metavar="BRDF", help=brdf_help)
    r.add_argument("--surface", default="surface2", help="table name (default surface2)")
    r.add_argument("--width", type=positive_int, help="table width (default: the recipe's)")
    r.add_argument("--height", type=positive_int, help="table height (default: the recipe's)")
    r.add_argument("--out", required=True, metavar="FILE.exr|FILE.png")
    r.set_defaults(func=_cmd_render)

    c = sub.add_parser(
        "compare", help="compare two BRDFs: metrics per surface, optional maps and JSON",
        description="Shade REF and each TEST on each surface and compute image-difference "
        "metrics. Prints a table per TEST; --json writes {reference, test, surfaces: {NAME: "
        "{metrics}}, reproducibility}, or with several TESTs {reference, results: [one such "
        "document per TEST, in order], summary: [one record per TEST and surface]}. With "
        "several TESTs the reference is shaded and prepared once (as POST /v1/compare/batch) "
        "and a summary table ends the output: one row per TEST (# as in == TEST k) and "
        "surface, its metrics and visible_fraction (the records of brdfdiff.compare_batch; "
        "in the JSON, index counts from 0).",
    )
    c.add_argument("reference", metavar="REF", help=brdf_help)
    c.add_argument("test", metavar="TEST", nargs="+",
                   help="the approximation(s), same forms as REF; several compare each with REF")
    c.add_argument("--surface", action="append", metavar="NAME",
                   help="table name (repeatable; default: the one that sees most of the pair, "
                   "waves-iso for an isotropic pair, waves otherwise; the paper's is surface2)")
    c.add_argument("--metrics", metavar="LIST",
                   help="comma-separated metric names (default rmse,psnr,delta_e2000,ssim,c_ssim)")
    c.add_argument("--maps", metavar="DIR",
                   help="write difference maps (EXR + PNG) and both renders into DIR "
                   "(several TESTs: DIR/test1, DIR/test2, ...)")
    c.add_argument("--json", metavar="FILE", help="write the result as JSON")
    c.add_argument("--resolution", type=resolution, metavar="WxH",
                   help="table size (default: the recipe's, 640x480)")
    c.add_argument("--region", metavar="{image,lit}", default="image",
                   help="metrics over the whole image (default, as the paper) or lit pixels")
    c.add_argument("--implementation", metavar="{fast,reference}", default="fast",
                   help="metric implementations: ours (fast, default) or the libraries' "
                   "(reference: scikit-image, colour-science, flip-evaluator, numpy); the "
                   "JSON record says which ran")
    bs = c.add_argument_group(
        "blind spots", "what share of the BRDF difference over the whole domain of direction "
        "pairs each surface sees (docs/blindspot.md); in --json as surfaces.NAME.blind_spot")
    bs.add_argument("--rank-surfaces", action="store_true",
                    help="rank every shipped table and stack (or those of --surface) by the "
                    "visible fraction of this pair's difference, instead of comparing images")
    bs.add_argument("--blind-spot-measure", metavar="{log_luminance,luminance}",
                    default="log_luminance",
                    help="cosine-weighted squared difference of log luminance (default) or of "
                    "luminance")
    bs.add_argument("--blind-spot-samples", type=positive_int, default=1, metavar="N",
                    help="samples per axis and cell, N^4 per onion cell and N^3 per "
                    "isotropic box (default 1: each cell's centre; 2 for very specular pairs)")
    bs.add_argument("--blind-spot-domain", metavar="{auto,4d,isotropic}", default="auto",
                    help="which cells count: auto (default) takes the 1,183 cells of the "
                    "isotropic domain when both BRDFs are isotropic and the 13^4 onion cells "
                    "of the 4D domain otherwise; in --json as blind_spot.domain")
    bs.add_argument("--no-blind-spot", action="store_true", help="skip the blind-spot report")
    c.set_defaults(func=_cmd_compare)

    d = sub.add_parser(
        "degrade", help="apply a degradation filter (HFM16 Section 5.1) to a UTIA .bin file",
        description="smoothing: azimuthal box filter, LEVEL = width in samples; flattening: "
        "blend toward the isotropic version, LEVEL in [0, 1]; resampling: azimuthal "
        "down-sampling, LEVEL = step in degrees.",
    )
    d.add_argument("input", metavar="IN")
    d.add_argument("output", metavar="OUT")
    d.add_argument("--filter", required=True, choices=("smoothing", "flattening", "resampling"))
    d.add_argument("--level", required=True, type=float)
    d.set_defaults(func=_cmd_degrade)
