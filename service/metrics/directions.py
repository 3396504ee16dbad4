"""Which way is better for every value a rule or a display names: the registry metrics and
their stats (``delta_e2000_p95`` is better lower, as ``delta_e2000`` is) and the values of the
blind-spot report; and the share of the BRDF difference below which a surface warns.

The gate's rules (:mod:`brdfdiff.gate.thresholds`, :mod:`brdfdiff.gate.checks`) and the
notebook's metric tables (:mod:`brdfdiff.notebook.results`) read them from here.
"""

from __future__ import annotations

from brdfdiff.errors import InvalidInput

from . import METRICS

__all__ = ["BLIND_SPOT_KEYS", "DEFAULT_WARN_VISIBLE_FRACTION", "metric_keys", "base_metric",
           "direction"]

#: Values of the blind-spot report a rule may use, and which way is better
#: (:mod:`brdfdiff.blindspot`; a pair whose BRDFs do not differ has visible_fraction 1).
BLIND_SPOT_KEYS = {"visible_fraction": "higher", "domain_error": "lower",
                   "seen_error": "lower"}
#: Every pair warns when the surface sees less than this share of the difference, unless a
#: rule on visible_fraction is given; the notebook's display of a result warns below it too.
DEFAULT_WARN_VISIBLE_FRACTION = 0.5


def metric_keys() -> list[str]:
    """Every metric value name a rule may use: registry names plus their stats.

    Returns
    -------
    list of str
        E.g. ``["rmse", ..., "delta_e2000", "delta_e2000_p95", "delta_e2000_max", ...]``.
    """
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
        Key of :data:`brdfdiff.metrics.METRICS` (or of :data:`BLIND_SPOT_KEYS`).

    Raises
    ------
    brdfdiff.errors.InvalidInput
        Unknown metric (the message lists the valid names).
    """
    if key in METRICS or key in BLIND_SPOT_KEYS:
        return key
    for name, spec in METRICS.items():
        for s in spec.stats:
            if key == f"{name}_{s}":
                return name
    raise InvalidInput(f"unknown metric {key!r}; valid: {', '.join(metric_keys())}")


def direction(key: str) -> str:
    """``"lower"`` or ``"higher"`` is better for a metric value name (stats use their base's).

    Parameters
    ----------
    key : str
        E.g. ``"ssim"`` or ``"delta_e2000_p95"``.

    Raises
    ------
    brdfdiff.errors.InvalidInput
        Unknown metric (:func:`base_metric`).
    """
    base = base_metric(key)
    return BLIND_SPOT_KEYS[base] if base in BLIND_SPOT_KEYS else METRICS[base].direction
