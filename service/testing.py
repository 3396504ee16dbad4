"""Assertions for tests of BRDF code: :func:`assert_brdf_close`, the gate of ``brdfdiff check``
on one pair as an ``assert``.

A test of a compression codec, a fit or a renderer's BRDF states how close two BRDFs must look
on the optimized test surfaces (HFM16), and gets, when they are not, an :class:`AssertionError`
whose message is a table of every rule: surface, metric, value, limit, and the share of the
BRDF difference the surface sees (the blind-spot report, :mod:`brdfdiff.blindspot`)::

    from brdfdiff.brdf.models import GGX
    from brdfdiff.testing import assert_brdf_close

    def test_fit_is_close(brdfdiff_tables):           # the pytest plugin's session store
        reference = GGX(alpha_x=0.2, alpha_y=0.2)    # a BRDF, a file path or a spec dict
        fitted = {"model": "ggx", "params": {"alpha_x": 0.21, "alpha_y": 0.21}}
        assert_brdf_close(reference, fitted, fail_above={"delta_e2000": 1.0},
                          fail_below="ssim=0.98", resolution=(160, 120),
                          store=brdfdiff_tables)

Here surface2 sees a little under half of this pair's BRDF difference, so the assertion passes
with a :class:`BrdfCloseWarning` (the gate's blind-spot warning: ``brdfdiff check`` would
report ``WARN``); ``warn_below={"visible_fraction": 0}`` turns it off.

The rules are the gate's own (:mod:`brdfdiff.gate.checks`, evaluated by
:func:`brdfdiff.gate.runner.run_pair`), so a limit means here what it means in a
``brdfdiff.toml``; the difference maps of a failing case are the files ``brdfdiff check --maps``
writes (:func:`brdfdiff.gate.reports.write_failing_maps`).

pytest plugin
-------------
Installing brdfdiff registers :mod:`brdfdiff.pytest_plugin` (entry point ``pytest11``):

* ``--brdfdiff-maps DIR`` keeps the maps of every failing :func:`assert_brdf_close` (called
  without ``maps_dir``) under ``DIR/<test>/<surface>-<map>.png`` (:func:`maps_folder_name`
  says how ``<test>`` is made from the test id);
* ``--brdfdiff-tables DIR`` is where the ``brdfdiff_tables`` fixture keeps its tables
  (default ``$BRDFDIFF_TABLES``, else the user cache);
* the session-scoped fixture ``brdfdiff_tables`` is one :class:`~brdfdiff.table_store.TableStore`
  for the whole run: pass it as ``store=`` and every table is read or built once per run.

Importing this module is cheap: brdfdiff's engine is imported on the first assertion.
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import threading
import warnings
from pathlib import Path

from brdfdiff.errors import InvalidInput, NotFound

__all__ = ["assert_brdf_close", "BrdfCloseWarning", "DEFAULT_FAIL_ABOVE", "MAX_MAP_PATH",
           "maps_folder_name"]

#: The rule applied when none of ``fail_above``, ``fail_below`` and the pixel rules is given:
#: mean CIEDE2000 of the display images at most 1 (about one just-noticeable difference; the
#: first limit of the gate's example in ``docs/ci.md``).  The gate itself has no default
#: failing rule, but an assertion that cannot fail would be no test.
DEFAULT_FAIL_ABOVE: dict[str, float] = {"delta_e2000": 1.0}


class BrdfCloseWarning(UserWarning):
    """A passing :func:`assert_brdf_close` with a warning of the gate: a ``warn_above`` /
    ``warn_below`` limit was crossed, or the surface sees less than half of the BRDF
    difference (the blind-spot warning, ``visible_fraction < 0.5``)."""


#: The longest path of a map file under ``--brdfdiff-maps DIR``, relative to ``DIR``.
MAX_MAP_PATH = 60


class _PluginState:
    """What :mod:`brdfdiff.pytest_plugin` sets for the run (and restores at its end)."""

    def __init__(self):
        self.maps_root: Path | None = None  # --brdfdiff-maps DIR
        self.test_id: str | None = None     # node id of the running test
        self.counts: dict = {}              # maps directory -> failing calls that wrote there
        self.calls: dict = {}               # test id -> its failing calls that wrote maps
        self.folders: dict = {}             # folder name under maps_root -> (test id, call)

    def save(self) -> tuple:
        """Everything this state holds, for :meth:`load`."""
        return (self.maps_root, self.test_id, self.counts, self.calls, self.folders)

    def load(self, saved: tuple) -> None:
        """Set what :meth:`save` returned."""
        self.maps_root, self.test_id, self.counts, self.calls, self.folders = saved

    def start(self, maps_root: Path | None) -> None:
        """A new run: its maps root, no test yet, nothing written."""
        self.load((maps_root, None, {}, {}, {}))


_PLUGIN = _PluginState()
_LOCK = threading.Lock()
_DIR_STORES: dict = {}


# ------------------------------------------------------------------------------- arguments
def _limits(value, field: str) -> dict[str, float]:
    """``{"metric": limit}`` or ``"metric=limit,..."`` -> dict, checked as the gate checks."""
    # deferred: the engine loads on the first assertion
    from brdfdiff.gate.thresholds import limits_from

    return limits_from(value, field)


def _pixel_limit(value, field: str, top: float | None = None) -> float | None:

    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TypeError(f"{field}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 0 or (top is not None and v > top):
        rng = f"0..{top:g}" if top is not None else ">= 0"
        raise InvalidInput(f"{field}: expected a finite number {rng}, got {value!r}", field)
    return v


def _rules(fail_above, fail_below, warn_above, warn_below, pixel_fail, pixel_fail_percent,
           pixel_hardfail):
    from brdfdiff.gate.thresholds import Rules  # deferred: the engine loads on the first assertion

    if pixel_fail_percent is not None and pixel_fail is None:
        raise InvalidInput("pixel_fail_percent: needs pixel_fail", "pixel_fail_percent")
    rules = Rules(fail_above=_limits(fail_above, "fail_above"),
                  fail_below=_limits(fail_below, "fail_below"),
                  warn_above=_limits(warn_above, "warn_above"),
                  warn_below=_limits(warn_below, "warn_below"),
                  pixel_fail=_pixel_limit(pixel_fail, "pixel_fail"),
                  pixel_fail_percent=_pixel_limit(pixel_fail_percent, "pixel_fail_percent",
                                                  100.0),
                  pixel_hardfail=_pixel_limit(pixel_hardfail, "pixel_hardfail"))
    if not (rules.fail_above or rules.fail_below or rules.has_pixel_rules):
        rules = Rules(fail_above=dict(DEFAULT_FAIL_ABOVE)).merged(rules)
    return rules


def _label(source, brdf) -> str:
    """How a side is named in the message: its path, else the BRDF's one-line label with
    every parameter (:func:`brdfdiff.notebook.html.brdf_label`, the one label of a BRDF)."""
    if isinstance(source, os.PathLike) or (isinstance(source, str)
                                           and not source.lstrip().startswith("{")):
        return os.fspath(source)
    # deferred: the engine loads on the first assertion
    from brdfdiff.notebook.html import brdf_label

    return brdf_label(brdf.describe())


def _store(store):
    # deferred: the engine loads on the first assertion
    from brdfdiff.table_store import TableStore, default_store

    if store is None:
        return default_store()  # the process-wide store (brdfdiff.compare's default)
    if isinstance(store, TableStore):
        return store
    if isinstance(store, str | os.PathLike):
        key = str(Path(store).resolve())
        with _LOCK:
            if key not in _DIR_STORES:
                _DIR_STORES[key] = TableStore(store)
            return _DIR_STORES[key]
    raise TypeError(f"store: expected a TableStore or a directory, got {type(store).__name__}")


def _hash(key: str, n: int = 6) -> str:
    return hashlib.sha256(key.encode()).hexdigest()[:n]


def _fit(text: str, limit: int, key: str, force: bool = False) -> str:
    """``text`` if it has at most ``limit`` characters (and not ``force``), else its start
    and ``-`` and a short hash of ``key``, ``limit`` characters in all."""
    if len(text) <= limit and not force:
        return text
    tag = _hash(key)
    return (text[: max(limit - len(tag) - 1, 1)].rstrip("._-") or "x") + "-" + tag


def maps_folder_name(test_id: str | None, limit: int = 40) -> str:
    """The readable part of the folder of a test's maps under ``--brdfdiff-maps DIR``.

    The test id without the test file's directory and ``.py``, its ``::`` parts joined by
    ``.`` and a parametrization ``[id]`` as ``-id``, every run of characters other than
    ``A-Za-z0-9._-`` replaced by ``_``.  Longer than ``limit``: without the module part; still
    longer: the start of the test's name, ``-``, the first 6 hex digits of the SHA-256 of the
    whole id, and the start of the parametrization.

    Parameters
    ----------
    test_id : str or None
        A pytest node id, ``tests/test_codec.py::TestFit::test_close[ggx-0.2]``; None (not in
        a test) gives ``outside-tests``.
    limit : int
        Most characters (at least 16).

    Returns
    -------
    str
        ``test_codec.TestFit.test_close-ggx-0.2``.

    Notes
    -----
    The folder of a run's first failing call of a test is this name; the k-th failing call of
    the same test (k >= 2) gets ``-k`` appended; a name that another test of the run already
    has (two ids sanitised alike) gets the hash as a too long one does.  Inside the folder
    the files are ``<surface>-<map>.png`` (and ``.exr``): ``surface2-ref.png``,
    ``surface2-test.png``, ``surface2-delta_e2000.png``, ... and ``surface2-blindspot.png``
    (the blind-spot picture, :mod:`brdfdiff.blindspot.figure`); folder and file together are
    at most :data:`MAX_MAP_PATH` characters.
    """
    return _folder_name(test_id, limit, test_id or "", force=False)


def _folder_name(test_id: str | None, limit: int, key: str, force: bool) -> str:
    from brdfdiff.gate.reports import safe_name  # deferred: the engine loads on the first assertion

    if not test_id:
        return _fit("outside-tests", limit, key, force)
    limit = max(limit, 16)
    path, _, rest = test_id.partition("::")
    stem = path.replace("\\", "/").rsplit("/", 1)[-1]
    stem = safe_name(stem[:-3] if stem.endswith(".py") else stem, limit=10**6, empty="test")
    test, param = rest, ""
    m = re.fullmatch(r"(.*?)\[(.*)\]", rest, flags=re.S)
    if m:
        test, param = m.group(1), m.group(2)
    test = safe_name(".".join(test.split("::")), limit=10**6, empty="test") if rest else stem
    param = safe_name(param, limit=10**6, empty="") if param else ""
    tail = f"-{param}" if param else ""
    if not force:
        for name in (f"{stem}.{test}{tail}" if rest else stem, f"{test}{tail}"):
            if len(name) <= limit:
                return name
    tag = "-" + _hash(key)
    tail = tail[: max(limit // 3, 0)].rstrip("._-") if len(test) + len(tag) + len(tail) > limit \
        else tail
    head = test[: max(limit - len(tag) - len(tail), 1)].rstrip("._-") or "t"
    return head + tag + tail


def _maps_dir(maps_dir) -> Path | None:
    """``maps_dir``, or the maps root of ``--brdfdiff-maps`` (None: keep nothing)."""
    if maps_dir is not None:
        return Path(maps_dir)
    return _PLUGIN.maps_root


def _plugin_folder(test_id: str | None, longest_file: int) -> str:
    """A new folder name under the maps root for the next failing call of ``test_id``, unique
    in the run and short enough that folder and the longest file are at most
    :data:`MAX_MAP_PATH` characters.  Call with :data:`_LOCK` held."""
    call = _PLUGIN.calls.get(test_id, 0) + 1
    _PLUGIN.calls[test_id] = call
    suffix = "" if call == 1 else f"-{call}"
    limit = max(MAX_MAP_PATH - 1 - longest_file, 12) - len(suffix)
    key = f"{test_id}#{call}"
    name = maps_folder_name(test_id, limit) + suffix
    while _PLUGIN.folders.get(name, key) != key:  # another test's: sanitised alike
        key += "'"
        name = _folder_name(test_id, limit, key, force=True) + suffix
    _PLUGIN.folders[name] = key
    return name


def _map_files(surface: str, images: dict) -> list[str]:
    """The stems (``surface2-ref``) of what a failing surface writes under the maps root."""
    maps = ["ref", "test", *images.get("maps", {})]
    b = images.get("blind_spot")
    if b is not None and b.visible_fraction is not None:
        maps.append("blindspot")
    return [f"{surface}-{m}" for m in maps]


def _surface_part(surface: str) -> str:
    from brdfdiff.gate.reports import safe_name  # deferred: the engine loads on the first assertion

    return _fit(safe_name(surface, limit=10**6, empty="surface"), 16, surface)


def _write_blind_spot(out: Path, name: str, surface: str, images: dict) -> list[Path]:
    b = images.get("blind_spot")
    if b is None or b.visible_fraction is None:
        return []
    # deferred: the engine loads on the first assertion
    from brdfdiff.blindspot import write_blindspot_figure

    return [write_blindspot_figure(b, out / name, title=f"{surface}: blind spot")]


def _write_maps(where: Path, report, plugin: bool) -> tuple[list[Path], Path]:
    """Write the maps, both renders and the blind-spot picture of every failing surface.

    ``plugin``: ``where`` is the maps root of ``--brdfdiff-maps``; a new folder of this call
    holds ``<surface>-<map>.{png,exr}``.  Else ``where`` is the caller's ``maps_dir`` and the
    files are ``NNN-PAIR-SURFACE_<map>.{png,exr}``.  Returns the files and their folder.
    """
    # deferred: the engine loads on the first assertion
    from brdfdiff.gate.reports import slug, write_failing_maps
    from brdfdiff.maps import write_maps  # deferred: the engine loads on the first assertion

    failing = [(p, s) for p, s in report.cases() if s.status == "fail" and s.images]
    if not plugin:
        written = write_failing_maps(where, report)
        for p, s in failing:
            written += _write_blind_spot(
                where, slug(p.index, p.pair.name, s.surface) + "_blindspot.png", s.surface,
                s.images)
        return written, where
    stems = [stem for _, s in failing for stem in _map_files(_surface_part(s.surface), s.images)]
    longest = max((len(stem) + 4 for stem in stems), default=0)  # + ".png" / ".exr"
    with _LOCK:
        folder = where / _plugin_folder(_PLUGIN.test_id, longest)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for _, s in failing:
        part, im = _surface_part(s.surface), s.images
        written += write_maps(folder, im["reference_linear"], im["test_linear"],
                              im["reference_display"], im["test_display"], im["maps"],
                              prefix=f"{part}-")
        written += _write_blind_spot(folder, f"{part}-blindspot.png", s.surface, im)
    return written, folder


# --------------------------------------------------------------------------------- message
def _fmt(v) -> str:
    v = float(v)
    return f"{v:.4g}" if math.isfinite(v) else str(v)


def _rows(outcome) -> list[tuple[str, ...]]:
    rows = []
    for s in outcome.surfaces:
        for c in s.checks:
            kind = c.rule
            if kind.endswith("above"):
                limit = f"<= {_fmt(c.threshold)}"
            elif kind.endswith("below"):
                limit = f">= {_fmt(c.threshold)}"
            elif kind == "pixel_fail":
                limit = f"<= {_fmt(c.threshold)} %"
            else:
                limit = f"<= {_fmt(c.threshold)}"
            metric = c.metric
            value = _fmt(c.value)
            if kind == "pixel_fail":
                metric = f"% lit px ΔE2000 > {_fmt(s.pixel.get('pixel_fail', float('nan')))}"
                value += " %"
            elif kind == "pixel_hardfail":
                metric = "max lit px ΔE2000"
            verdict = "ok" if c.passed else ("FAIL" if c.severity == "fail" else "warn")
            rows.append((s.surface, metric, value, limit, kind, verdict))
    return rows


def _table(rows) -> list[str]:
    head = ("surface", "metric", "value", "limit", "rule", "result")
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    return ["  " + "  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)).rstrip()
            for r in [head, *rows]]


def _blind_spot_lines(outcome) -> list[str]:
    lines = []
    for s in outcome.surfaces:
        vf = s.metrics.get("visible_fraction")
        if vf is None:
            continue
        line = f"  blind spot: {s.surface} sees {100 * float(vf):.3g} % of the BRDF difference"
        if "domain_error" in s.metrics:
            line += f" (domain_error {_fmt(s.metrics['domain_error'])})"
        lines.append(line)
    return lines


def _message(outcome, status: str, maps: list | None, where: Path | None) -> str:
    pair = outcome.pair
    bad = [s for s in outcome.surfaces if s.status == status]
    head = (f"{pair.name}: {len(bad)} of {len(outcome.surfaces)} surface(s) "
            f"{'failed' if status == 'fail' else 'warned'}")
    lines = [head, *_table(_rows(outcome)), *_blind_spot_lines(outcome)]
    for s in outcome.surfaces:
        lines += [f"  warning: {s.surface}: {c.message}" for c in s.warnings]
        if any(c.metric == "visible_fraction" for c in s.warnings):
            lines.append(f"        ({s.surface} cannot show most of this difference: a pass "
                         "there proves little; see docs/blindspot.md)")
    if maps:
        lines.append(f"  maps: {len(maps)} file(s) in {where}")
    return "\n".join(lines)


# ------------------------------------------------------------------------------- assertion
def assert_brdf_close(reference, test, *, surfaces=None, fail_above=None, fail_below=None,
                      warn_above=None, warn_below=None, pixel_fail=None,
                      pixel_fail_percent=None, pixel_hardfail=None, resolution=None,
                      region: str = "image", maps_dir=None, store=None, name=None,
                      tables=None):
    """Assert that two BRDFs look alike on the test surfaces, by the gate's rules.

    Shades both BRDFs on each surface, computes the metrics and applies the thresholds exactly
    as ``brdfdiff check REF TEST`` does (:func:`brdfdiff.gate.runner.run_pair`), and raises
    when any ``fail_*`` or pixel rule fails.

    Parameters
    ----------
    reference, test
        Each one of: a :class:`~brdfdiff.brdf.BRDF` (``brdfdiff.brdf.models.GGX(...)``, a
        loaded measured BRDF); a path (str or :class:`os.PathLike`) to a measured file (MERL
        ``.binary``, UTIA ``.bin``, RGL ``.bsdf``, brdfdiff ``.h5``) or a ``.json`` spec; an
        analytic spec dict or its JSON text; a user BRDF: a function
        ``f(theta_i, phi_i, theta_o, phi_o) -> (N, 3)`` (radians in, linear RGB in 1/sr out)
        or an object with such an ``evaluate`` -- whatever :func:`brdfdiff.compare` takes.
    surfaces : str or list of str, optional
        Table or stack names (default: the one that sees most of the pair, waves-iso for
        an isotropic pair, waves otherwise: :mod:`brdfdiff.surface_choice`).
    fail_above, fail_below : dict of str -> float, or str, optional
        Metric value name -> limit (``{"delta_e2000": 1.0}``, or the CLI's
        ``"delta_e2000=1,ssim=0.98"``): fail when the value is above / below the limit (NaN
        always fails).  Names: the metrics of :data:`brdfdiff.metrics.METRICS`
        (``delta_e2000``, ``ssim``, ``flip``, ...; ΔE in CIEDE2000 units, FLIP in [0, 1]),
        their statistics (``delta_e2000_p95``, ``delta_e2000_max``) and the blind-spot values
        ``visible_fraction`` (a share in [0, 1]), ``domain_error``, ``seen_error``.
        When neither these nor a pixel rule is given: :data:`DEFAULT_FAIL_ABOVE`
        (``delta_e2000 <= 1``).
    warn_above, warn_below : dict or str, optional
        As ``fail_*``, but only warn (:class:`BrdfCloseWarning` on a pass, listed in the
        message on a failure).  Unless a rule names ``visible_fraction``, the gate warns when
        a surface sees less than half of the BRDF difference.
    pixel_fail : float, optional
        Per-pixel ΔE2000 limit (idiff ``-fail``): fail when more than ``pixel_fail_percent``
        percent (default 0) of lit pixels exceed it.
    pixel_fail_percent : float, optional
        Percentage in [0, 100]; needs ``pixel_fail``.
    pixel_hardfail : float, optional
        Fail when any lit pixel's ΔE2000 exceeds this (idiff ``-hardfail``).
    resolution : (int, int) or "WxH", optional
        Table size (W, H) in pixels (default each recipe's, 640x480); small sizes such as
        ``(160, 120)`` keep tests fast.
    region : {"image", "lit"}
        Metrics over the whole image or over lit pixels only.
    maps_dir : path, optional
        When the assertion fails, write the difference maps and both renders there (EXR +
        PNG, the files of ``brdfdiff check --maps``: ``NNN-PAIR-SURFACE_{ref,test,
        delta_e2000,ssim,flip,abs_diff}.{exr,png}``; ``NNN`` counts the failing calls that
        wrote to that directory) and the blind-spot picture
        (``NNN-PAIR-SURFACE_blindspot.png``, when the report has one).  Default: when pytest
        runs with ``--brdfdiff-maps DIR``, ``DIR/<test>/<surface>-<map>.{png,exr}`` and
        ``DIR/<test>/<surface>-blindspot.png``, ``<test>`` made from the test id
        (:func:`maps_folder_name`; ``-2``, ``-3``, ... for a test's later failing calls), at
        most 60 characters; else nothing is written.
    store : TableStore or path, optional
        Where tables are read and built: the ``brdfdiff_tables`` fixture, a
        :class:`~brdfdiff.table_store.TableStore` or a directory (default: the process-wide store,
        ``$BRDFDIFF_TABLES`` or the user cache).
    tables : TableStore or path, optional
        The same, under the name :func:`brdfdiff.compare` gives it (give one of the two).
    name : str, optional
        The pair's name in the message (default ``"REF vs TEST"``).

    Returns
    -------
    GateReport
        The gate's report of this one pair (:class:`brdfdiff.gate.runner.GateReport`):
        ``report.pairs[0].surfaces[i].metrics`` holds every value, ``report.status`` is
        ``"pass"`` or ``"warn"``.

    Raises
    ------
    AssertionError
        A rule failed.  The message has one row per rule (surface, metric, value, limit,
        rule, result), the share of the BRDF difference each surface sees with the gate's
        blind-spot warning, the gate's messages and where the maps went.
    brdfdiff.errors.InvalidInput, brdfdiff.errors.NotFound, TypeError
        Bad input (unreadable BRDF, unknown metric or surface, bad limit or resolution):
        an error of the test, not a failed assertion, raised as the comparison raised it
        (its field and cause kept).
    OSError, and any other exception
        Whatever else went wrong, unchanged (a full disk is not bad input).

    Warns
    -----
    BrdfCloseWarning
        The assertion passed with a warning of the gate.
    """
    __tracebackhide__ = True  # pytest shows the caller's line and this message, not our code
    from dataclasses import replace

    from brdfdiff import validation as validate  # deferred: the engine loads on the first assertion

    # deferred: the engine loads on the first assertion
    from brdfdiff.api import _as_brdf, _surface_error

    # deferred: the engine loads on the first assertion
    from brdfdiff.gate.config import GateConfig
    from brdfdiff.gate.pairing import single_pair  # deferred: as above

    # deferred: the engine loads on the first assertion
    from brdfdiff.gate.runner import GateReport, GateShared, PairTask, run_pair

    # deferred: the engine loads on the first assertion
    from brdfdiff.metrics import DEFAULT_METRICS

    rules = _rules(fail_above, fail_below, warn_above, warn_below, pixel_fail,
                   pixel_fail_percent, pixel_hardfail)
    names = tuple(validate.names(surfaces, "surfaces") or ())
    res = None if resolution is None else validate.parse_resolution(resolution, "resolution")
    if name is not None and (not isinstance(name, str) or not name.strip()):
        raise InvalidInput("name: expected a non-empty string", "name")
    if tables is not None and store is not None:
        raise InvalidInput("tables, store: give one of them (they are the same option)", "tables")
    ts = _store(store if store is not None else tables)
    for s in names:
        try:
            ts.recipe(s)
        except NotFound as exc:
            raise _surface_error(exc) from None
    ref, tst = _as_brdf(reference, "reference"), _as_brdf(test, "test")
    overrides = {"surfaces": names, "resolution": res, "region": region, "rules": rules}
    pair = single_pair(_label(reference, ref), _label(test, tst), name, overrides)
    pair = replace(pair, reference="<reference>", test="<test>")  # keys of shared.brdfs
    # the caller's store itself: its tables and shading serve, none is copied
    shared = GateShared("assert_brdf_close", str(ts.directory), {},
                        {"<reference>": ref, "<test>": tst}, store=ts)
    where = _maps_dir(maps_dir)
    metrics = list(DEFAULT_METRICS) + [m for m in rules.metrics_needed()
                                       if m not in DEFAULT_METRICS]
    plugin = maps_dir is None and where is not None
    with _LOCK:
        index = _PLUGIN.counts.get(str(where), 0) if where is not None and not plugin else 0
    task = PairTask(index, pair, tuple(metrics), ("delta_e2000",) if rules.has_pixel_rules else
                    (), None, None, where is not None, where is not None, str(ts.directory))
    # an input error reaches the caller as raised (type, field, cause), not as text
    outcome = run_pair(task, shared, raise_errors=True)
    report = GateReport(GateConfig(pairs=(pair,), source="assert_brdf_close"), [outcome],
                        outcome.seconds)
    status = outcome.status
    if status == "fail":
        written = folder = None
        if where is not None:
            if not plugin:
                with _LOCK:
                    _PLUGIN.counts[str(where)] = index + 1
            written, folder = _write_maps(where, report, plugin)
        raise AssertionError(_message(outcome, "fail", written, folder))
    if status == "warn":
        warnings.warn(_message(outcome, "warn", None, None), BrdfCloseWarning, stacklevel=2)
    return report
