"""Rule evaluation: metric thresholds, per-pixel ΔE2000 rules and baseline regressions.

Every rule yields a :class:`Check`; a surface fails when any check of severity ``"fail"`` did
not pass, and warns when only ``"warn"`` checks did not pass.  NaN never passes a threshold.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from brdfdiff.gate.thresholds import RULE_KINDS, Rules
from brdfdiff.metrics.directions import base_metric, direction

__all__ = [
    "Check",
    "evaluate_metrics",
    "evaluate_pixels",
    "evaluate_baseline",
    "evaluate_missing",
    "status_of",
]


@dataclass(frozen=True)
class Check:
    """The outcome of one rule on one surface.

    Attributes
    ----------
    rule : str
        ``fail_above``, ``fail_below``, ``warn_above``, ``warn_below``, ``pixel_fail``,
        ``pixel_hardfail``, ``baseline``, ``baseline_settings`` or ``missing_data``.
    metric : str
        Metric value name (``delta_e2000_p95``; ``delta_e2000`` for the pixel rules).
    value : float
        Measured value (for ``pixel_fail``: the percentage of lit pixels over the limit).
    threshold : float
        The limit the value was compared with (for ``baseline``: the largest/smallest accepted
        value).
    severity : {"fail", "warn"}
    passed : bool
    message : str
        One readable line.
    """

    rule: str
    metric: str
    value: float
    threshold: float
    severity: str
    passed: bool
    message: str

    def as_dict(self) -> dict:
        """Plain-dict form."""
        return asdict(self)


def _fmt(v: float) -> str:
    return f"{v:.4g}" if math.isfinite(v) else str(v)


def evaluate_metrics(values: dict, rules: Rules, skipped: dict | None = None) -> list[Check]:
    """Apply the per-metric threshold tables of ``rules`` to computed values.

    Parameters
    ----------
    values : dict of str -> float
        ``SurfaceResult.metrics``.
    rules : Rules
    skipped : dict, optional
        Metric -> reason for metrics the engine could not compute (a rule on one fails).

    Returns
    -------
    list of Check
        In the order of :data:`~brdfdiff.gate.thresholds.RULE_KINDS`, then the table's order.
    """
    checks = []
    for kind in RULE_KINDS:
        severity = "fail" if kind.startswith("fail") else "warn"
        above = kind.endswith("above")
        for key, limit in getattr(rules, kind).items():
            if key not in values:
                reason = (skipped or {}).get(base_metric(key), "not computed")
                checks.append(Check(kind, key, float("nan"), limit, severity, False,
                                    f"{key}: not available ({reason})"))
                continue
            v = float(values[key])
            ok = (v <= limit) if above else (v >= limit)  # False for NaN
            op = ("<=" if ok else ">") if above else (">=" if ok else "<")
            checks.append(Check(kind, key, v, limit, severity, bool(ok),
                                f"{key} = {_fmt(v)} {op} {_fmt(limit)} ({kind})"))
    return checks


def evaluate_pixels(de_map: np.ndarray, lit: np.ndarray, rules: Rules) -> tuple[list, dict]:
    """The idiff-style per-pixel rules on the ΔE2000 map over lit pixels.

    Parameters
    ----------
    de_map : ndarray, shape (H, W)
        Per-pixel CIEDE2000 of the display images.
    lit : ndarray of bool, shape (H, W)
        Lit pixels (the only ones counted).
    rules : Rules
        ``pixel_fail`` with ``pixel_fail_percent`` (fail when more than that percentage of lit
        pixels exceed ``pixel_fail``) and ``pixel_hardfail`` (fail when any lit pixel exceeds it).

    Returns
    -------
    checks : list of Check
    stats : dict
        ``lit_pixels``, ``max``, and ``percent_over`` / ``pixels_over`` for ``pixel_fail``.
    """
    de = np.asarray(de_map, np.float64)[np.asarray(lit, bool)]
    n = int(de.size)
    peak = float(de.max()) if n else 0.0
    stats: dict = {"lit_pixels": n, "max": peak}
    checks = []
    if rules.pixel_fail is not None:
        limit = float(rules.pixel_fail)
        allowed = float(rules.pixel_fail_percent or 0.0)
        over = int(np.count_nonzero(~(de <= limit)))  # NaN counts as over
        pct = 100.0 * over / n if n else 0.0
        ok = pct <= allowed
        stats.update(pixel_fail=limit, pixels_over=over, percent_over=pct)
        checks.append(Check("pixel_fail", "delta_e2000", pct, allowed, "fail", ok,
                            f"{pct:.3g} % of {n} lit pixels have ΔE2000 > {_fmt(limit)} "
                            f"({'<=' if ok else '>'} {allowed:g} % allowed)"))
    if rules.pixel_hardfail is not None:
        limit = float(rules.pixel_hardfail)
        ok = bool(n == 0 or np.all(de <= limit))
        checks.append(Check("pixel_hardfail", "delta_e2000", peak, limit, "fail", ok,
                            f"max lit-pixel ΔE2000 = {_fmt(peak)} {'<=' if ok else '>'} "
                            f"{_fmt(limit)} (pixel_hardfail)"))
    return checks, stats


def evaluate_missing(pixels: int, record: dict | None = None) -> list[Check]:
    """The warning of a surface whose BRDFs lack measurements at some of its pixels.

    Those pixels are left out of every metric and pixel rule
    (:data:`brdfdiff.engine.MISSING_DATA_RULE`), so no maximum (``delta_e2000_max``,
    ``pixel_hardfail``, ...) comes from them; the warning says how many were left out.

    Parameters
    ----------
    pixels : int
        ``SurfaceResult.missing_pixels``.
    record : dict, optional
        ``reproducibility["metrics"][surface]["missing_data"]`` (the reference's and the
        test's counts).

    Returns
    -------
    list of Check
        Empty when ``pixels`` is 0; else one ``missing_data`` check, severity ``"warn"``, not
        passed (the surface warns, never fails, for it), value = ``pixels``, threshold 0.
    """
    n = int(pixels)
    if n <= 0:
        return []
    rec = record or {}
    who = (f" (reference {rec['reference_pixels']}, test {rec['test_pixels']})"
           if "reference_pixels" in rec and "test_pixels" in rec else "")
    return [Check("missing_data", "*", float(n), 0.0, "warn", False,
                  f"{n} pixel{'s' if n != 1 else ''} without a measurement{who} left out of "
                  "every metric and pixel rule: the maxima come from measured pixels only")]


def _worse(value: float, stored: float, better: str, tol: float) -> tuple[bool, float]:
    """Whether ``value`` is worse than ``stored`` by more than ``tol``; and the accepted bound."""
    sign = 1.0 if better == "lower" else -1.0
    if math.isnan(value):
        return not math.isnan(stored), stored
    if math.isnan(stored):
        return False, stored
    if not math.isfinite(stored):  # e.g. PSNR of identical images: only equal is as good
        return (sign * (value - stored) > 0) if value != stored else False, stored
    bound = stored + sign * tol
    return sign * (value - bound) > 0, bound


def evaluate_baseline(values: dict, stored: dict | None, tolerance: float, epsilon: float,
                      metrics=()) -> list[Check]:
    """Compare values with a stored baseline, direction-aware.

    A value fails when it is worse than the stored one by more than ``tolerance * |stored| +
    epsilon``: larger for "lower is better" metrics (ΔE, RMSE, FLIP), smaller for "higher is
    better" ones (SSIM, PSNR).  Stats (``delta_e2000_p95``) use their base metric's direction.

    Parameters
    ----------
    values : dict of str -> float
        Current values.
    stored : dict of str -> float or None
        Baseline values of the same pair and surface; None = no entry (one warning).
    tolerance, epsilon : float
        Relative and absolute tolerance.
    metrics : sequence of str
        Value names to compare; empty = every stored value that was computed.

    Returns
    -------
    list of Check
    """
    if stored is None:
        return [Check("baseline", "*", float("nan"), float("nan"), "warn", False,
                      "no baseline entry for this pair and surface (run --update-baseline)")]
    checks = []
    keys = list(metrics) if metrics else [k for k in stored if k in values]
    for key in keys:
        if key not in stored or key not in values:
            continue
        v, s = float(values[key]), float(stored[key])
        better = direction(key)
        tol = tolerance * abs(s) + epsilon if math.isfinite(s) else 0.0
        bad, bound = _worse(v, s, better, tol)
        if bad:
            change = (v - s) / abs(s) * 100 if math.isfinite(s) and s != 0 else float("inf")
            msg = (f"{key} = {_fmt(v)} regressed from baseline {_fmt(s)} ({change:+.3g} %; "
                   f"{better} is better, tolerance {100 * tolerance:g} % + {epsilon:g})")
        else:
            msg = f"{key} = {_fmt(v)} within baseline {_fmt(s)} (bound {_fmt(bound)})"
        checks.append(Check("baseline", key, v, bound, "fail", not bad, msg))
    return checks


def status_of(checks) -> str:
    """``"fail"``, ``"warn"`` or ``"pass"`` for a list of checks."""
    if any(not c.passed and c.severity == "fail" for c in checks):
        return "fail"
    if any(not c.passed for c in checks):
        return "warn"
    return "pass"
