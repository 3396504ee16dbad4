"""The rules a gate pair is held to: :class:`Rules` (per-metric limits, per-pixel rules) and
the limits' syntax in ``brdfdiff.toml`` and on the command line (``metric=value,...``).  The
value names a rule may use, and which way each is better, are
:mod:`brdfdiff.metrics.directions`'; the rules' evaluation is :mod:`brdfdiff.gate.checks`'.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from brdfdiff.errors import InvalidInput
from brdfdiff.metrics.directions import (
    BLIND_SPOT_KEYS,
    DEFAULT_WARN_VISIBLE_FRACTION,
    base_metric,
)

__all__ = ["Rules", "RULE_KINDS", "parse_threshold", "parse_thresholds", "limits_from"]

#: Per-metric threshold tables, in report order.
RULE_KINDS = ("fail_above", "fail_below", "warn_above", "warn_below")
PIXEL_KEYS = ("pixel_fail", "pixel_fail_percent", "pixel_hardfail")


def check_number(value, what: str) -> float:
    """``value`` as a finite float, else :class:`~brdfdiff.errors.InvalidInput` naming
    ``what``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidInput(f"{what}: expected a number, got {value!r}")
    try:
        v = float(value)
    except OverflowError:  # an int beyond float's range
        raise InvalidInput(f"{what}: expected a finite number, got {value!r}") from None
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
        for k in PIXEL_KEYS:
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

    def as_dict(self) -> dict:
        """Plain-dict form (for the JSON report)."""
        d = {k: dict(getattr(self, k)) for k in RULE_KINDS if getattr(self, k)}
        for k in PIXEL_KEYS:
            if getattr(self, k) is not None:
                d[k] = getattr(self, k)
        return d


def rules_from_table(table: dict, where: str) -> Rules:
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
            limits[key] = check_number(value, f"{where}: {kind}.{key}")
        kw[kind] = limits
    for k in PIXEL_KEYS:
        if k in table:
            v = check_number(table[k], f"{where}: {k}")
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
    brdfdiff.errors.InvalidInput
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


def limits_from(value, field: str) -> dict[str, float]:
    """Limits given to the Python API (:func:`brdfdiff.check`,
    :func:`brdfdiff.testing.assert_brdf_close`): None, the command line's
    ``"metric=value,..."`` text, or a mapping ``{metric: number}``, each checked as
    :func:`parse_thresholds` checks the command line's.

    Raises
    ------
    TypeError
        ``value`` of another type, a key that is not a str, a value that is not a number.
    brdfdiff.errors.InvalidInput
        An unknown metric or a limit that is not finite (the gate's wording).
    """
    from collections.abc import Mapping

    if value is None:
        return {}
    if isinstance(value, str):
        return parse_thresholds([value], field)
    if isinstance(value, Mapping):
        out: dict[str, float] = {}
        for k, v in value.items():  # each key one metric name, each value one number
            if not isinstance(k, str):
                raise TypeError(f"{field}: metric names must be str, got {k!r}")
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise TypeError(f"{field}.{k}: expected a number, got {v!r}")
            try:
                base_metric(k)
            except InvalidInput as exc:
                raise InvalidInput(f"{field}: {exc}", field) from None
            out[k] = check_number(v, f"{field}: {k}")
        return out
    raise TypeError(f"{field}: expected a dict of metric -> limit or 'METRIC=VALUE,...', got "
                    f"{type(value).__name__}")
