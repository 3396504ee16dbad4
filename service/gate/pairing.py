"""Gate pairs: :class:`PairSpec`, the settings a pair carries (checked as the request checks
them), and the pairing of reference and test files.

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
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

from brdfdiff.blindspot import DOMAIN_CHOICES
from brdfdiff.errors import InvalidInput, NotFound
from brdfdiff.metrics import METRICS
from brdfdiff.metrics.base import IMPLEMENTATION_CHOICES
from brdfdiff.metrics.context import REGIONS
from brdfdiff.precompute.recipes import shipped_recipes, shipped_stacks
from brdfdiff.validation import check_choice, check_names, check_surfaces, names, parse_resolution

from .thresholds import PIXEL_KEYS, RULE_KINDS, Rules, rules_from_table

__all__ = ["PairSpec", "SETTING_KEYS", "PAIR_KEYS", "pair_settings", "make_pairs",
           "apply_overrides", "check_unique", "single_pair"]

_GLOB_CHARS = re.compile(r"[*?\[]")
#: Keys of a ``[defaults]`` or ``[[pair]]`` table that set a pair's settings and rules.
SETTING_KEYS = (("surfaces", "resolution", "region", "metrics", "implementation",
                 "blind_spot_domain") + RULE_KINDS + PIXEL_KEYS)
#: Keys of a ``[[pair]]`` table.
PAIR_KEYS = ("name", "reference", "test") + SETTING_KEYS


@dataclass(frozen=True)
class PairSpec:
    """One reference/test comparison of a gate run.

    Attributes
    ----------
    name : str
        Unique identifier (reports, baseline key).
    reference, test : str
        BRDF sources as accepted by :func:`brdfdiff.brdf.load_brdf` (resolved path, inline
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
    surfaces: tuple = ()  # none named: the engine's per-pair default (surface_choice)
    resolution: tuple | None = None
    region: str = "image"
    metrics: tuple = ()
    rules: Rules = field(default_factory=Rules)
    implementation: str = "fast"
    blind_spot_domain: str = "auto"


def _parse_resolution(value, where: str) -> tuple[int, int]:
    if isinstance(value, tuple):
        raise InvalidInput(f"{where}: resolution: expected 'WxH' or [W, H], got {value!r}")
    return parse_resolution(value, f"{where}: resolution")


def str_list(value, where: str, key: str) -> tuple[str, ...]:
    """A list of names of a ``brdfdiff.toml`` table (one name or a list of them, not empty):
    :func:`brdfdiff.validation.names`, the message after where it was written."""
    try:
        if not isinstance(value, str | list):  # a TOML table or number is no list of names
            raise TypeError(key)
        return tuple(names(value, key))
    except (TypeError, InvalidInput):
        raise InvalidInput(f"{where}: {key} must be a non-empty list of strings") from None


def _check_surfaces(surfaces, where: str) -> None:
    known = [*shipped_recipes(), *shipped_stacks()]  # a view stack gates like a surface
    try:
        check_surfaces(surfaces, known)
    except NotFound as exc:  # the request's wording after where it was written: a mistake in
        raise InvalidInput(f"{where}: {exc}", "surfaces") from None  # the gate's input


def _choice(table: dict, key: str, valid, where: str) -> str:
    """``table[key]`` checked as the request checks it, the message after ``where``."""
    try:
        return check_choice(key, table[key], valid)
    except InvalidInput as exc:
        raise InvalidInput(f"{where}: {exc}", key) from None


def _check_metrics(metrics, where: str) -> None:
    try:
        check_names("metrics", metrics, list(METRICS), "metric")
    except InvalidInput as exc:  # the request's wording, after where it was written
        raise InvalidInput(f"{where}: {exc}", "metrics") from None


def pair_settings(table: dict, where: str) -> dict:
    """The shared pair settings of a ``[defaults]`` or ``[[pair]]`` table."""
    out: dict = {}
    if "surfaces" in table:
        out["surfaces"] = str_list(table["surfaces"], where, "surfaces")
        _check_surfaces(out["surfaces"], where)
    if "resolution" in table:
        out["resolution"] = _parse_resolution(table["resolution"], where)
    if "region" in table:
        out["region"] = _choice(table, "region", REGIONS, where)
    if "metrics" in table:
        out["metrics"] = str_list(table["metrics"], where, "metrics")
        _check_metrics(out["metrics"], where)
    if "implementation" in table:
        out["implementation"] = _choice(table, "implementation", IMPLEMENTATION_CHOICES, where)
    if "blind_spot_domain" in table:
        out["blind_spot_domain"] = _choice(table, "blind_spot_domain", DOMAIN_CHOICES, where)
    out["rules"] = rules_from_table(table, where)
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


def make_pairs(entry: dict, defaults: dict, base: Path, where: str) -> list[PairSpec]:
    for key in ("reference", "test"):
        if key not in entry:
            raise InvalidInput(f"{where}: missing key {key!r}")
        if not isinstance(entry[key], str) or not entry[key].strip():
            raise InvalidInput(f"{where}: {key} must be a non-empty string")
    name = entry.get("name")
    if name is not None and (not isinstance(name, str) or not name.strip()):
        raise InvalidInput(f"{where}: name must be a non-empty string")
    own = pair_settings(entry, where)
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


def apply_overrides(pair: PairSpec, overrides: dict) -> PairSpec:
    kw = {k: v for k, v in overrides.items() if k != "rules" and v}
    rules = overrides.get("rules")
    if rules is not None:
        kw["rules"] = pair.rules.merged(rules)
    return replace(pair, **kw)


def check_unique(pairs) -> None:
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
    return apply_overrides(pair, overrides)


def _expand_plain(text: str) -> tuple[str, str]:
    """A command-line BRDF argument -> (source, label); taken literally (no glob)."""
    if text.lstrip().startswith("{"):
        return text, f"spec:{hashlib.sha256(text.encode()).hexdigest()[:8]}"
    return text, text
