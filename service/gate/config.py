"""Gate configuration: rules, pairs, the ``brdfdiff.toml`` file and CLI threshold syntax.

A gate run is a list of :class:`PairSpec` (one reference, one test, the surfaces to shade them
on and the :class:`Rules` to apply) plus :class:`BaselineSettings`.  Pairs come either from a
TOML file (:func:`load_config`) or from one ``REF TEST`` pair on the command line
(:func:`single_pair`).

Glob pairing rule
-----------------
``reference`` and ``test`` may be glob patterns (``*``, ``?``, ``[...]``, ``**``), resolved
relative to the directory of the config file.  Every wildcard of a pattern is a capture; a file's
*key* is the tuple of the texts its wildcards matched.

* both globs: a reference and a test file form a pair when their keys are equal (e.g.
  ``ref/*.bin`` and ``compressed/*_q8.bin`` pair ``ref/wood.bin`` with
  ``compressed/wood_q8.bin``); a file without partner on the other side is a configuration error,
  so a missing compressed file never passes silently;
* one glob, one plain path/spec: the plain side is paired with every match of the glob;
* pairs are ordered by key (string order of the captured texts), so the order does not depend
  on the file system.

A pair's ``name`` (default ``"REF vs TEST"`` with the paths as written or matched) identifies it in
reports and baselines; a named glob entry yields ``NAME[key]`` with the captures joined by ``/``.
"""

from __future__ import annotations

import glob
import hashlib
import math
import re
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

from brdfdiff.validate import parse_resolution
from brdfdiff.errors import InvalidInput, NotFound
from brdfdiff.request import IMPLEMENTATION_CHOICES, REGIONS

__all__ = [
    "Rules",
    "PairSpec",
    "BaselineSettings",
    "GateConfig",
    "RULE_KINDS",
    "base_metric",
    "metric_keys",
    "parse_threshold",
    "parse_thresholds",
    "load_config",
    "single_pair",
    "DEFAULT_TOLERANCE",
    "DEFAULT_EPSILON",
]

#: Per-metric threshold tables, in report order.
RULE_KINDS = ("fail_above", "fail_below", "warn_above", "warn_below")
#: Default relative baseline tolerance (2 %) and absolute epsilon.
DEFAULT_TOLERANCE = 0.02
DEFAULT_EPSILON = 1e-6
_GLOB_CHARS = re.compile(r"[*?\[]")
_PIXEL_KEYS = ("pixel_fail", "pixel_fail_percent", "pixel_hardfail")
_SETTING_KEYS = (("surfaces", "resolution", "region", "metrics", "implementation",
                  "blind_spot_domain") + RULE_KINDS + _PIXEL_KEYS)
_PAIR_KEYS = ("name", "reference", "test") + _SETTING_KEYS
_BASELINE_KEYS = ("file", "tolerance", "epsilon", "metrics")


# ------------------------------------------------------------------------------------ metrics
#: Values of the blind-spot report a rule may use, and which way is better
#: (:mod:`brdfdiff.blindspot`; a pair whose BRDFs do not differ has visible_fraction 1).
BLIND_SPOT_KEYS = {"visible_fraction": "higher", "domain_error": "lower",
                   "seen_error": "lower"}
#: Every pair warns when the surface sees less than this share of the difference, unless a
#: rule on visible_fraction is given.
DEFAULT_WARN_VISIBLE_FRACTION = 0.5


def metric_keys() -> list[str]:
    """Every metric value name a rule may use: registry names plus their stats.

    Returns
    -------
    list of str
        E.g. ``["rmse", ..., "delta_e2000", "delta_e2000_p95", "delta_e2000_max", ...]``.
    """
    from brdfdiff.metrics import METRICS

    keys = []
    for name, spec in METRICS.items():
        keys.append(name)
        keys.extend(f"{name}_{s}" for s in spec.stats)
    return keys + list(BLIND_SPOT_KEYS)


def base_metric(key: str) -> str:
    """The registry metric a value name belongs to (``delta_e2000_p95`` -> ``delta_e2000``).

    Parameters
    ----------
    key : str
        A name from :func:`metric_keys`.

    Returns
    -------
    str
        Key of :data:`brdfdiff.metrics.METRICS`.

    Raises
    ------
    ValueError
        Unknown metric (the message lists the valid names).
    """
    from brdfdiff.metrics import METRICS

    if key in METRICS or key in BLIND_SPOT_KEYS:
        return key
    for name, spec in METRICS.items():
        for s in spec.stats:
            if key == f"{name}_{s}":
                return name
    raise InvalidInput(f"unknown metric {key!r}; valid: {', '.join(metric_keys())}")


def _number(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidInput(f"{what}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise InvalidInput(f"{what}: expected a finite number, got {value!r}")
    return v


# -------------------------------------------------------------------------------------- rules
@dataclass(frozen=True)
class Rules:
    """Thresholds applied to one pair.

    Attributes
    ----------
    fail_above, fail_below, warn_above, warn_below : dict of str -> float
        Metric value name -> limit.  ``fail_above`` fails when the value is above the limit (or
        NaN); ``fail_below`` when it is below; the ``warn_*`` tables only warn.
    pixel_fail : float, optional
        Per-pixel ΔE2000 limit of the percentage rule (idiff ``-fail``).
    pixel_fail_percent : float, optional
        Fail when more than this percentage of lit pixels exceed ``pixel_fail`` (idiff
        ``-failpercent``; 0 when unset, i.e. any pixel).
    pixel_hardfail : float, optional
        Fail when any lit pixel's ΔE2000 exceeds this (idiff ``-hardfail``).
    """

    fail_above: dict = field(default_factory=dict)
    fail_below: dict = field(default_factory=dict)
    warn_above: dict = field(default_factory=dict)
    warn_below: dict = field(default_factory=dict)
    pixel_fail: float | None = None
    pixel_fail_percent: float | None = None
    pixel_hardfail: float | None = None

    def merged(self, other: Rules) -> Rules:
        """These rules overridden by ``other`` (per metric; pixel limits when set)."""
        kw = {k: {**getattr(self, k), **getattr(other, k)} for k in RULE_KINDS}
        for k in _PIXEL_KEYS:
            v = getattr(other, k)
            kw[k] = v if v is not None else getattr(self, k)
        return Rules(**kw)

    @property
    def has_pixel_rules(self) -> bool:
        """Whether a per-pixel rule is set (then the ΔE2000 map is computed)."""
        return self.pixel_fail is not None or self.pixel_hardfail is not None

    def metrics_needed(self) -> list[str]:
        """Registry metrics the rules read, in first-use order."""
        out: list[str] = []
        for k in RULE_KINDS:
            for key in getattr(self, k):
                b = base_metric(key)
                if b not in out and b not in BLIND_SPOT_KEYS:
                    out.append(b)
        return out

    def with_default_blind_spot_warning(self) -> Rules:
        """These rules plus ``warn_below visible_fraction = 0.5`` unless a rule already names
        visible_fraction (:data:`DEFAULT_WARN_VISIBLE_FRACTION`)."""
        if any("visible_fraction" in getattr(self, k) for k in RULE_KINDS):
            return self
        return replace(self, warn_below={**self.warn_below,
                                         "visible_fraction": DEFAULT_WARN_VISIBLE_FRACTION})

    def is_empty(self) -> bool:
        """True when no threshold of any kind is set."""
        return not any(getattr(self, k) for k in RULE_KINDS) and not self.has_pixel_rules

    def as_dict(self) -> dict:
        """Plain-dict form (for the JSON report)."""
        d = {k: dict(getattr(self, k)) for k in RULE_KINDS if getattr(self, k)}
        for k in _PIXEL_KEYS:
            if getattr(self, k) is not None:
                d[k] = getattr(self, k)
        return d


def _rules_from_table(table: dict, where: str) -> Rules:
    kw = {}
    for kind in RULE_KINDS:
        if kind not in table:
            continue
        t = table[kind]
        if not isinstance(t, dict):
            raise InvalidInput(f"{where}: {kind} must be a table of METRIC = VALUE")
        limits = {}
        for key, value in t.items():
            base_metric(key)
            limits[key] = _number(value, f"{where}: {kind}.{key}")
        kw[kind] = limits
    for k in _PIXEL_KEYS:
        if k in table:
            v = _number(table[k], f"{where}: {k}")
            if v < 0 or (k == "pixel_fail_percent" and v > 100):
                raise InvalidInput(f"{where}: {k} out of range: {v:g}")
            kw[k] = v
    return Rules(**kw)


def parse_threshold(text: str, option: str = "threshold") -> dict[str, float]:
    """Parse ``"METRIC=VALUE[,METRIC=VALUE...]"`` (the CLI threshold syntax).

    Parameters
    ----------
    text : str
        E.g. ``"delta_e2000=1.0"`` or ``"delta_e2000=1,delta_e2000_p95=3"``.
    option : str
        Option name for messages (``--fail-above``).

    Returns
    -------
    dict of str -> float

    Raises
    ------
    ValueError
        Bad syntax, a non-numeric or non-finite value, or an unknown metric.
    """
    out = {}
    for item in text.split(","):
        item = item.strip()
        name, sep, value = item.partition("=")
        name, value = name.strip(), value.strip()
        if not sep or not name or not value:
            raise InvalidInput(f"{option}: expected METRIC=VALUE (e.g. delta_e2000=1.0), "
                             f"got {text!r}")
        try:
            v = float(value)
        except ValueError:
            raise InvalidInput(f"{option}: {name}: expected a number, got {value!r}") from None
        if not math.isfinite(v):
            raise InvalidInput(f"{option}: {name}: expected a finite number, got {value!r}")
        try:
            base_metric(name)
        except InvalidInput as exc:
            raise InvalidInput(f"{option}: {exc}") from None
        out[name] = v
    return out


def parse_thresholds(items, option: str) -> dict[str, float]:
    """Merge repeated CLI threshold options (later ones win)."""
    out: dict[str, float] = {}
    for text in items or []:
        out.update(parse_threshold(text, option))
    return out


# -------------------------------------------------------------------------------------- pairs
@dataclass(frozen=True)
class PairSpec:
    """One reference/test comparison of a gate run.

    Attributes
    ----------
    name : str
        Unique identifier (reports, baseline key).
    reference, test : str
        BRDF sources as accepted by :func:`brdfdiff.commands.load_brdf_arg` (resolved path, inline
        JSON spec or ``@spec.json``).
    reference_label, test_label : str
        The sources as written (relative paths) for reports.
    surfaces : tuple of str
        Table names.
    resolution : (int, int) or None
        Table size (W, H); None = each recipe's size.
    region : {"image", "lit"}
    metrics : tuple of str
        Metrics to compute (beyond those the rules need); empty = the engine defaults.
    rules : Rules
    implementation : {"fast", "reference"}
        Which implementation computes the metrics (:mod:`brdfdiff.metrics`).
    blind_spot_domain : {"auto", "4d", "isotropic"}
        The cells of the blind-spot report (:func:`brdfdiff.blindspot.pair_domain`).
    """

    name: str
    reference: str
    test: str
    reference_label: str
    test_label: str
    surfaces: tuple = ("surface2",)
    resolution: tuple | None = None
    region: str = "image"
    metrics: tuple = ()
    rules: Rules = field(default_factory=Rules)
    implementation: str = "fast"
    blind_spot_domain: str = "auto"


@dataclass(frozen=True)
class BaselineSettings:
    """Baseline comparison settings.

    Attributes
    ----------
    file : pathlib.Path or None
        Baseline JSON file; None = no baseline comparison.
    tolerance : float
        Relative tolerance: a value may be worse than the stored one by ``tolerance * |stored| +
        epsilon``.
    epsilon : float
        Absolute slack.
    metrics : tuple of str
        Value names compared; empty = every stored value.
    update : bool
        Write the current values instead of comparing.
    """

    file: Path | None = None
    tolerance: float = DEFAULT_TOLERANCE
    epsilon: float = DEFAULT_EPSILON
    metrics: tuple = ()
    update: bool = False


@dataclass(frozen=True)
class GateConfig:
    """A whole gate run: pairs (in report order) and baseline settings."""

    pairs: tuple
    baseline: BaselineSettings = field(default_factory=BaselineSettings)
    source: str = "command line"


def _parse_resolution(value, where: str) -> tuple[int, int]:
    if isinstance(value, tuple):
        raise InvalidInput(f"{where}: resolution: expected 'WxH' or [W, H], got {value!r}")
    return parse_resolution(value, f"{where}: resolution")


def _str_list(value, where: str, key: str) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise InvalidInput(f"{where}: {key} must be a non-empty list of strings")
    return tuple(value)


def _check_surfaces(surfaces, where: str) -> None:
    from brdfdiff.precompute.recipes import shipped_recipes, shipped_stacks

    from brdfdiff.request import check_surfaces

    known = [*shipped_recipes(), *shipped_stacks()]  # a view stack gates like a surface
    try:
        check_surfaces(surfaces, known)
    except NotFound as exc:  # the request's wording after where it was written: a mistake in
        raise InvalidInput(f"{where}: {exc}", "surfaces") from None  # the gate's input


def _choice(table: dict, key: str, valid, where: str) -> str:
    """``table[key]`` checked as the request checks it, the message after ``where``."""
    from brdfdiff.request import check_choice

    try:
        return check_choice(key, table[key], valid)
    except InvalidInput as exc:
        raise InvalidInput(f"{where}: {exc}", key) from None


def _check_metrics(metrics, where: str) -> None:
    from brdfdiff.metrics import METRICS
    from brdfdiff.request import check_names

    try:
        check_names("metrics", metrics, list(METRICS), "metric")
    except InvalidInput as exc:  # the request's wording, after where it was written
        raise InvalidInput(f"{where}: {exc}", "metrics") from None


def _settings(table: dict, where: str) -> dict:
    """The shared pair settings of a ``[defaults]`` or ``[[pair]]`` table."""
    out: dict = {}
    if "surfaces" in table:
        out["surfaces"] = _str_list(table["surfaces"], where, "surfaces")
        _check_surfaces(out["surfaces"], where)
    if "resolution" in table:
        out["resolution"] = _parse_resolution(table["resolution"], where)
    if "region" in table:
        out["region"] = _choice(table, "region", REGIONS, where)
    if "metrics" in table:
        out["metrics"] = _str_list(table["metrics"], where, "metrics")
        _check_metrics(out["metrics"], where)
    if "implementation" in table:
        out["implementation"] = _choice(table, "implementation", IMPLEMENTATION_CHOICES, where)
    if "blind_spot_domain" in table:
        from brdfdiff.blindspot import DOMAIN_CHOICES

        out["blind_spot_domain"] = _choice(table, "blind_spot_domain", DOMAIN_CHOICES, where)
    out["rules"] = _rules_from_table(table, where)
    return out


def _is_glob(text: str) -> bool:
    return bool(_GLOB_CHARS.search(text))


def _glob_regex(pattern: str) -> re.Pattern:
    """A regex matching what :func:`glob.glob` matches, one group per wildcard."""
    out = []
    i, n = 0, len(pattern)
    while i < n:
        c = pattern[i]
        if pattern.startswith("**/", i):
            out.append("((?:[^/]*/)*)")  # zero or more directories
            i += 3
        elif pattern.startswith("**", i):
            out.append("(.*)")
            i += 2
        elif c == "*":
            out.append("([^/]*)")
            i += 1
        elif c == "?":
            out.append("([^/])")
            i += 1
        elif c == "[":
            j = pattern.find("]", i + 2)
            if j < 0:
                out.append(re.escape(c))
                i += 1
                continue
            body = pattern[i + 1:j]
            if body.startswith("!"):
                body = "^" + body[1:]
            out.append("([" + body.replace("\\", "\\\\") + "])")
            i = j + 1
        else:
            out.append(re.escape(c))
            i += 1
    return re.compile("".join(out) + r"\Z")


def _expand(text: str, base: Path, where: str, side: str):
    """Resolve one side of a pair -> list of (key, source, label); key None for a plain one."""
    if text.lstrip().startswith("{"):
        digest = hashlib.sha256(text.encode()).hexdigest()[:8]
        return [(None, text, f"spec:{digest}")]
    if text.startswith("@"):
        p = Path(text[1:])
        return [(None, "@" + str(p if p.is_absolute() else base / p), text)]
    p = Path(text)
    if not _is_glob(text):
        return [(None, str(p if p.is_absolute() else base / p), text)]
    absolute = p.is_absolute()
    matches = glob.glob(text, recursive=True) if absolute else glob.glob(
        text, root_dir=base, recursive=True)
    rx = _glob_regex(Path(text).as_posix())
    out = []
    for m in matches:
        rel = Path(m).as_posix()
        full = Path(m) if absolute else base / m
        if not full.is_file():
            continue
        hit = rx.match(rel)
        key = hit.groups() if hit else (rel,)
        out.append((key, str(full), rel))
    if not out:
        raise InvalidInput(f"{where}: {side} glob {text!r} matches no files (relative to {base})")
    keys = [k for k, _, _ in out]
    if len(set(keys)) != len(keys):
        raise InvalidInput(f"{where}: {side} glob {text!r} gives two files the same key")
    return sorted(out, key=lambda t: t[0])


def _pair_up(ref, test, where: str):
    """Pair the expansions of both sides by key (see the module docstring)."""
    if ref[0][0] is None and test[0][0] is None:
        return [(None, ref[0], test[0])]
    if ref[0][0] is None:
        return [(t[0], ref[0], t) for t in test]
    if test[0][0] is None:
        return [(r[0], r, test[0]) for r in ref]
    rmap = {k: (k, s, lab) for k, s, lab in ref}
    tmap = {k: (k, s, lab) for k, s, lab in test}
    missing_t = [rmap[k][2] for k in rmap if k not in tmap]
    missing_r = [tmap[k][2] for k in tmap if k not in rmap]
    if missing_t:
        raise InvalidInput(f"{where}: no test file pairs with reference {missing_t[0]} "
                         f"({len(missing_t)} unpaired)")
    if missing_r:
        raise InvalidInput(f"{where}: no reference file pairs with test {missing_r[0]} "
                         f"({len(missing_r)} unpaired)")
    return [(k, rmap[k], tmap[k]) for k in sorted(rmap)]


def _make_pairs(entry: dict, defaults: dict, base: Path, where: str) -> list[PairSpec]:
    for key in ("reference", "test"):
        if key not in entry:
            raise InvalidInput(f"{where}: missing key {key!r}")
        if not isinstance(entry[key], str) or not entry[key].strip():
            raise InvalidInput(f"{where}: {key} must be a non-empty string")
    name = entry.get("name")
    if name is not None and (not isinstance(name, str) or not name.strip()):
        raise InvalidInput(f"{where}: name must be a non-empty string")
    own = _settings(entry, where)
    rules = defaults.get("rules", Rules()).merged(own.pop("rules"))
    settings = {**{k: v for k, v in defaults.items() if k != "rules"}, **own, "rules": rules}
    ref = _expand(entry["reference"], base, where, "reference")
    test = _expand(entry["test"], base, where, "test")
    out = []
    for key, (_, rsrc, rlab), (_, tsrc, tlab) in _pair_up(ref, test, where):
        if name is None:
            pname = f"{rlab} vs {tlab}"
        elif key is None:
            pname = name
        else:
            pname = f"{name}[{'/'.join(key)}]"
        out.append(PairSpec(name=pname, reference=rsrc, test=tsrc, reference_label=rlab,
                            test_label=tlab, **settings))
    return out


def _baseline_settings(table, base: Path, where: str) -> BaselineSettings:
    if not isinstance(table, dict):
        raise InvalidInput(f"{where}: [baseline] must be a table")
    unknown = sorted(set(table) - set(_BASELINE_KEYS))
    if unknown:
        raise InvalidInput(f"{where}: unknown key {unknown[0]!r} in [baseline]; valid: "
                         f"{', '.join(_BASELINE_KEYS)}")
    kw = {}
    if "file" in table:
        if not isinstance(table["file"], str):
            raise InvalidInput(f"{where}: baseline.file must be a string")
        p = Path(table["file"])
        kw["file"] = p if p.is_absolute() else base / p
    for k in ("tolerance", "epsilon"):
        if k in table:
            kw[k] = _number(table[k], f"{where}: baseline.{k}")
            if kw[k] < 0:
                raise InvalidInput(f"{where}: baseline.{k} must be >= 0")
    if "metrics" in table:
        kw["metrics"] = _str_list(table["metrics"], where, "baseline.metrics")
        for m in kw["metrics"]:
            base_metric(m)
    return BaselineSettings(**kw)


def load_config(path, overrides: dict | None = None) -> GateConfig:
    """Read a ``brdfdiff.toml`` gate configuration.

    Parameters
    ----------
    path : str or Path
        The TOML file (format: ``docs/ci.md``).  Relative paths and globs inside it are
        resolved against its directory.
    overrides : dict, optional
        Command-line settings applied on top of every pair (keys ``surfaces``, ``resolution``,
        ``region``, ``metrics``, ``rules``).

    Returns
    -------
    GateConfig

    Raises
    ------
    ValueError
        Unreadable file, TOML syntax error, unknown key, bad value, unknown metric or surface,
        unmatched glob; the message starts with the file name.
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise InvalidInput(f"{path}: cannot read config ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise InvalidInput(f"{path}: config is not UTF-8 text") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InvalidInput(f"{path}: invalid TOML: {exc}") from None
    try:
        return _build_config(doc, path, overrides or {})
    except InvalidInput as exc:
        raise InvalidInput(f"{path}: {exc}") from None


def _build_config(doc: dict, path: Path, overrides: dict) -> GateConfig:
    unknown = sorted(set(doc) - {"pair", "defaults", "baseline"})
    if unknown:
        raise InvalidInput(f"unknown top-level key {unknown[0]!r}; expected [[pair]], [defaults], "
                         "[baseline]")
    base = path.resolve().parent
    defaults_table = doc.get("defaults", {})
    if not isinstance(defaults_table, dict):
        raise InvalidInput("[defaults] must be a table")
    bad = sorted(set(defaults_table) - set(_SETTING_KEYS))
    if bad:
        raise InvalidInput(f"unknown key {bad[0]!r} in [defaults]; valid: "
                           f"{', '.join(_SETTING_KEYS)}")
    defaults = _settings(defaults_table, "[defaults]")
    pairs_doc = doc.get("pair")
    if not isinstance(pairs_doc, list) or not pairs_doc:
        raise InvalidInput("no [[pair]] tables (each needs reference = ... and test = ...)")
    pairs: list[PairSpec] = []
    for i, entry in enumerate(pairs_doc, 1):
        where = f"pair {i}"
        if not isinstance(entry, dict):
            raise InvalidInput(f"{where}: must be a table")
        bad = sorted(set(entry) - set(_PAIR_KEYS))
        if bad:
            raise InvalidInput(f"{where}: unknown key {bad[0]!r}; valid: {', '.join(_PAIR_KEYS)}")
        pairs.extend(_make_pairs(entry, defaults, base, where))
    pairs = [_apply_overrides(p, overrides) for p in pairs]
    _check_unique(pairs)
    baseline = _baseline_settings(doc.get("baseline", {}), base, "[baseline]")
    return GateConfig(pairs=tuple(pairs), baseline=baseline, source=str(path))


def _apply_overrides(pair: PairSpec, overrides: dict) -> PairSpec:
    kw = {k: v for k, v in overrides.items() if k != "rules" and v}
    rules = overrides.get("rules")
    if rules is not None:
        kw["rules"] = pair.rules.merged(rules)
    return replace(pair, **kw)


def _check_unique(pairs) -> None:
    seen = set()
    for p in pairs:
        if p.name in seen:
            raise InvalidInput(f"duplicate pair name {p.name!r} (set name = ... to tell them "
                               "apart)")
        seen.add(p.name)


def single_pair(reference: str, test: str, name: str | None = None,
                overrides: dict | None = None) -> PairSpec:
    """The pair of ``brdfdiff check REF TEST``.

    Parameters
    ----------
    reference, test : str
        BRDF arguments as for ``brdfdiff compare`` (path, inline JSON, ``@spec.json``); paths
        relative to the working directory.
    name : str, optional
        Pair name (default ``"REF vs TEST"``).
    overrides : dict, optional
        ``surfaces``, ``resolution``, ``region``, ``metrics``, ``rules`` from the command line.

    Returns
    -------
    PairSpec
    """
    ref = _expand_plain(reference)
    tst = _expand_plain(test)
    overrides = overrides or {}
    if overrides.get("surfaces"):
        _check_surfaces(overrides["surfaces"], "--surface")
    if overrides.get("metrics"):
        _check_metrics(overrides["metrics"], "--metrics")
    pair = PairSpec(name=name or f"{ref[1]} vs {tst[1]}", reference=ref[0], test=tst[0],
                    reference_label=ref[1], test_label=tst[1])
    return _apply_overrides(pair, overrides)


def _expand_plain(text: str) -> tuple[str, str]:
    """A command-line BRDF argument -> (source, label); taken literally (no glob)."""
    if text.lstrip().startswith("{"):
        return text, f"spec:{hashlib.sha256(text.encode()).hexdigest()[:8]}"
    return text, text
