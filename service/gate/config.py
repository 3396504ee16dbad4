"""Gate configuration: loading a ``brdfdiff.toml`` into a :class:`GateConfig` (its pairs and
baseline settings).

A gate run is a list of :class:`PairSpec` (one reference, one test, the surfaces to shade them
on and the :class:`Rules` to apply) plus :class:`BaselineSettings`.  Pairs come either from a
TOML file (:func:`load_config`) or from one ``REF TEST`` pair on the command line
(:func:`single_pair`).

Rules and their syntax are :mod:`brdfdiff.gate.thresholds`'; pairs, their settings and the glob
pairing rule :mod:`brdfdiff.gate.pairing`'s.  The names of both are importable from here.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from brdfdiff.errors import InvalidInput
from brdfdiff.infra.files import read_text
from brdfdiff.metrics.directions import (
    base_metric,
)

from .pairing import (
    PAIR_KEYS,
    SETTING_KEYS,
    PairSpec,
    apply_overrides,
    check_unique,
    make_pairs,
    pair_settings,
    str_list,
)
from .thresholds import (
    check_number,
)

__all__ = [
    "BaselineSettings",
    "GateConfig",
    "load_config",
    "DEFAULT_TOLERANCE",
    "DEFAULT_EPSILON",
]

#: Default relative baseline tolerance (2 %) and absolute epsilon.
DEFAULT_TOLERANCE = 0.02
DEFAULT_EPSILON = 1e-6
_BASELINE_KEYS = ("file", "tolerance", "epsilon", "metrics")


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
            kw[k] = check_number(table[k], f"{where}: baseline.{k}")
            if kw[k] < 0:
                raise InvalidInput(f"{where}: baseline.{k} must be >= 0")
    if "metrics" in table:
        kw["metrics"] = str_list(table["metrics"], where, "baseline.metrics")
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
    text = read_text(path, "config")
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
    bad = sorted(set(defaults_table) - set(SETTING_KEYS))
    if bad:
        raise InvalidInput(f"unknown key {bad[0]!r} in [defaults]; valid: "
                           f"{', '.join(SETTING_KEYS)}")
    defaults = pair_settings(defaults_table, "[defaults]")
    pairs_doc = doc.get("pair")
    if not isinstance(pairs_doc, list) or not pairs_doc:
        raise InvalidInput("no [[pair]] tables (each needs reference = ... and test = ...)")
    pairs: list[PairSpec] = []
    for i, entry in enumerate(pairs_doc, 1):
        where = f"pair {i}"
        if not isinstance(entry, dict):
            raise InvalidInput(f"{where}: must be a table")
        bad = sorted(set(entry) - set(PAIR_KEYS))
        if bad:
            raise InvalidInput(f"{where}: unknown key {bad[0]!r}; valid: {', '.join(PAIR_KEYS)}")
        pairs.extend(make_pairs(entry, defaults, base, where))
    pairs = [apply_overrides(p, overrides) for p in pairs]
    check_unique(pairs)
    baseline = _baseline_settings(doc.get("baseline", {}), base, "[baseline]")
    return GateConfig(pairs=tuple(pairs), baseline=baseline, source=str(path))
