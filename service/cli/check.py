"""``brdfdiff check``: the regression gate (thin layer: parse, run, report, exit code).

The gate itself is :mod:`brdfdiff.gate`.

Exit codes: 0 every case passed (warnings allowed) or ``--no-fail``; 1 a threshold, pixel rule or
baseline failed; 2 bad input or usage (one line on stderr).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from brdfdiff.errors import InvalidInput

from .types import comma_list, nonneg_float, percent, positive_int, resolution

__all__ = ["register"]

_DESCRIPTION = """\
Regression gate for BRDF compression. Shade each REF/TEST pair on the direction tables, compute
metrics, and fail when a threshold, a per-pixel rule or the baseline is violated. Pairs come from
--config brdfdiff.toml ([[pair]] tables; see docs/ci.md) or from REF TEST on the command line
(the BRDF arguments of 'brdfdiff compare'). Threshold options apply to every pair."""

_EPILOG = """\
exit codes: 0 all pass (warnings allowed), 1 a threshold or baseline failed, 2 bad input or usage.
example: brdfdiff check ref.bin test.bin --fail-above delta_e2000=1.0 --fail-below ssim=0.98 \
--pixel-fail 2.0 --pixel-fail-percent 1.0 --pixel-hardfail 10 --junit gate.xml"""


def register(sub) -> None:
    """Add the ``check`` subcommand to the top-level subparsers ``sub``."""
    c = sub.add_parser("check", help="regression gate: thresholds, baselines, CI reports",
                       description=_DESCRIPTION, epilog=_EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    c.add_argument("reference", metavar="REF", nargs="?",
                   help="reference BRDF (as for 'brdfdiff compare'); omit with --config")
    c.add_argument("test", metavar="TEST", nargs="?", help="compressed/approximated BRDF")
    g = c.add_argument_group("pairs")
    g.add_argument("--config", metavar="FILE", help="TOML gate configuration ([[pair]] tables)")
    g.add_argument("--name", help="name of the command-line pair (default 'REF vs TEST')")
    g.add_argument("--surface", action="append", metavar="NAME",
                   help="table name (repeatable; default: the one that sees most of the "
                        "pair, waves-iso for an isotropic pair, waves otherwise; overrides "
                        "the config)")
    g.add_argument("--metrics", metavar="LIST",
                   help="comma-separated metrics to compute besides those the rules use "
                        "(default rmse,psnr,delta_e2000,ssim,c_ssim)")
    g.add_argument("--resolution", type=resolution, metavar="WxH",
                   help="table size (default: the recipe's, 640x480)")
    g.add_argument("--region", metavar="{image,lit}", default=None,
                   help="metrics over the whole image (default) or lit pixels")
    g.add_argument("--implementation", metavar="{fast,reference}", default=None,
                   help="metric implementations: ours (fast, default) or the libraries' "
                   "(reference: scikit-image, colour-science, flip-evaluator, numpy)")
    g.add_argument("--blind-spot-domain", metavar="{auto,4d,isotropic}", default=None,
                   help="cells of the blind-spot report that visible_fraction and seen_error "
                   "count: auto (default: the isotropic domain when both BRDFs are isotropic), "
                   "4d or isotropic (docs/blindspot.md)")
    t = c.add_argument_group("thresholds (METRIC=VALUE, repeatable or comma-separated)")
    for opt in ("fail-above", "fail-below", "warn-above", "warn-below"):
        t.add_argument(f"--{opt}", action="append", metavar="METRIC=VALUE",
                       help=f"{opt.replace('-', ' ')} this value (e.g. delta_e2000_p95=3; "
                       "also the blind-spot values visible_fraction, domain_error, "
                       "seen_error)")
    t.add_argument("--pixel-fail", type=nonneg_float, metavar="DE",
                   help="per-pixel ΔE2000 limit of the percentage rule (idiff -fail)")
    t.add_argument("--pixel-fail-percent", type=percent, metavar="P",
                   help="fail when more than P %% of lit pixels exceed --pixel-fail (default 0)")
    t.add_argument("--pixel-hardfail", type=nonneg_float, metavar="DE",
                   help="fail when any lit pixel's ΔE2000 exceeds DE (idiff -hardfail)")
    t.add_argument("--no-fail", action="store_true", help="report failures but exit 0")
    b = c.add_argument_group("baseline")
    b.add_argument("--baseline", metavar="FILE", help="baseline JSON to compare with")
    b.add_argument("--baseline-tolerance", type=nonneg_float, metavar="REL",
                   help="relative tolerance before a worse value fails (default 0.02)")
    b.add_argument("--baseline-epsilon", type=nonneg_float, metavar="ABS",
                   help="absolute slack added to the tolerance (default 1e-6)")
    b.add_argument("--baseline-metrics", metavar="LIST",
                   help="comma-separated values to compare (default: every stored value)")
    b.add_argument("--update-baseline", action="store_true",
                   help="write the current values to --baseline instead of comparing")
    r = c.add_argument_group("reports (written atomically)")
    r.add_argument("--junit", metavar="FILE", help="JUnit XML, one testcase per pair and surface")
    r.add_argument("--json", metavar="FILE", help="JSON with every compare result")
    r.add_argument("--summary", metavar="FILE", help="Markdown summary (e.g. $GITHUB_STEP_SUMMARY)")
    r.add_argument("--html", metavar="DIR", help="HTML report with images of failing cases")
    r.add_argument("--maps", metavar="DIR", help="difference maps of failing cases (EXR + PNG)")
    x = c.add_argument_group("execution")
    x.add_argument("--workers", type=positive_int, metavar="K",
                   help="worker processes (default: all cores)")
    x.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the pairs on a Dask cluster (tcp://HOST:PORT; needs "
                        "brdfdiff[dask]; see docs/scale.md); --workers is then ignored")
    x.add_argument("--quiet", action="store_true", help="no progress bar")
    c.set_defaults(func=_cmd_check)


def _build_config(args):
    from dataclasses import replace

    # deferred (the three): start-up time of the command line
    from brdfdiff.gate.config import GateConfig, load_config
    from brdfdiff.gate.pairing import single_pair  # deferred: start-up time
    from brdfdiff.gate.thresholds import Rules, parse_thresholds  # deferred: start-up time

    rules = Rules(
        fail_above=parse_thresholds(args.fail_above, "--fail-above"),
        fail_below=parse_thresholds(args.fail_below, "--fail-below"),
        warn_above=parse_thresholds(args.warn_above, "--warn-above"),
        warn_below=parse_thresholds(args.warn_below, "--warn-below"),
        pixel_fail=args.pixel_fail, pixel_fail_percent=args.pixel_fail_percent,
        pixel_hardfail=args.pixel_hardfail,
    )
    if args.pixel_fail_percent is not None and args.pixel_fail is None and not args.config:
        raise InvalidInput("--pixel-fail-percent needs --pixel-fail")
    overrides = {"surfaces": tuple(args.surface or ()), "resolution": args.resolution,
                 "region": args.region, "metrics": comma_list(args.metrics), "rules": rules,
                 "implementation": args.implementation,
                 "blind_spot_domain": args.blind_spot_domain}
    if args.config:
        if args.reference or args.test or args.name:
            raise InvalidInput("give either --config FILE or REF TEST [--name], not both")
        config = load_config(args.config, overrides)
    else:
        if not (args.reference and args.test):
            raise InvalidInput("need REF and TEST, or --config FILE (see brdfdiff check -h)")
        config = GateConfig(pairs=(single_pair(args.reference, args.test, args.name,
                                               overrides),))
    bs = config.baseline
    kw = {}
    if args.baseline:
        kw["file"] = Path(args.baseline)
    for key, value in (("tolerance", args.baseline_tolerance),
                       ("epsilon", args.baseline_epsilon)):
        if value is not None:
            kw[key] = value
    if args.baseline_metrics:
        from brdfdiff.metrics.directions import (  # deferred: start-up time of the command line
            base_metric,
        )

        kw["metrics"] = comma_list(args.baseline_metrics)
        for m in kw["metrics"]:
            try:
                base_metric(m)
            except InvalidInput as exc:
                raise InvalidInput(f"--baseline-metrics: {exc}") from None
    if args.update_baseline:
        kw["update"] = True
    bs = replace(bs, **kw)
    if bs.update and bs.file is None:
        raise InvalidInput("--update-baseline needs --baseline FILE (or [baseline] file = ...)")
    return replace(config, baseline=bs)


def _check_outputs(args) -> None:
    for opt in ("junit", "json", "summary"):
        value = getattr(args, opt)
        if value and not Path(value).parent.is_dir():
            raise InvalidInput(f"{value}: directory {Path(value).parent} does not exist "
                             f"(--{opt})")
    for opt in ("html", "maps"):
        value = getattr(args, opt)
        if value and Path(value).exists() and not Path(value).is_dir():
            raise InvalidInput(f"{value}: not a directory (--{opt})")


def _logger(quiet: bool, bar):
    """Progress lines to stderr (through the bar when there is one, so they do not garble it)."""
    if quiet:
        return None
    if bar is not None:
        return lambda line: bar.write(line, file=sys.stderr)
    return lambda line: print(line, file=sys.stderr, flush=True)


def _cmd_check(args) -> int:
    from brdfdiff.gate.executor import make_executor  # deferred: start-up time of the command line

    # deferred: start-up time of the command line
    from brdfdiff.gate.reports import (
        format_text,
        write_failing_maps,
        write_html,
        write_json,
        write_junit,
        write_summary,
    )
    from brdfdiff.gate.runner import run_gate  # deferred: start-up time of the command line

    config = _build_config(args)
    _check_outputs(args)
    executor = make_executor(args.workers, len(config.pairs), scheduler=args.scheduler)
    bar = None
    if not args.quiet and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(config.pairs), desc="brdfdiff check", unit="pair", file=sys.stderr)
    try:
        report = run_gate(config, executor, no_fail=args.no_fail,
                          want_images=bool(args.html or args.maps), want_all_maps=bool(args.maps),
                          on_done=bar.update if bar else None, log=_logger(args.quiet, bar))
    finally:
        if bar:
            bar.close()
        executor.close()
    print(format_text(report))
    written = []
    if args.junit:
        written.append(("junit", write_junit(args.junit, report)))
    if args.json:
        written.append(("json", write_json(args.json, report)))
    if args.summary:
        written.append(("summary", write_summary(args.summary, report)))
    if args.html:
        written.append(("html", write_html(args.html, report)))
    if args.maps:
        write_failing_maps(args.maps, report)
        written.append(("maps", Path(args.maps)))
    for kind, path in written:
        print(f"{kind} -> {path}")
    return report.exit_code
