"""Analysis of the experiment's rows: sensitivity ratios to the baseline surface and the
medians of the blind-spot visible fraction.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

from .definitions import BASELINE_SURFACE, ISOTROPIC_DOMAIN, VISIBLE_FRACTION, response


def _main_rows(rows, metrics):
    keep = set(metrics)
    return [r for r in rows if r[5] in keep]


def sensitivity_ratios(rows, metrics, surfaces, baseline: str = BASELINE_SURFACE) -> dict:
    """Mean response per surface and its ratio to the baseline surface, per metric.

    Parameters
    ----------
    rows : list of tuple
        CSV rows ``(material, kind, filter, level, surface, metric, value)``.
    metrics, surfaces : list of str
    baseline : str
        Denominator surface (the sphere).

    Returns
    -------
    dict
        ``{metric: {"mean_response": {surface: float}, "ratio": {surface: float},
        "ratio_by_filter": {filter: {surface: float}}, "ratio_by_kind": {kind: {surface:
        float}}, "n": int}}``; the means run over every (material, filter, level > 0) of the
        rows; a ratio is NaN where the baseline mean is 0 or the baseline is absent.
    """
    acc = defaultdict(list)  # (metric, group, surface) -> responses
    cases = defaultdict(set)
    for material, kind, filt, level, surface, metric, value in _main_rows(rows, metrics):
        if float(level) == 0.0:
            continue
        r = response(metric, value)
        for group in ("all", f"filter:{filt}", f"kind:{kind}"):
            acc[(metric, group, surface)].append(r)
        cases[metric].add((material, filt, float(level)))

    def ratios(metric, group):
        means = {s: float(np.mean(acc[(metric, group, s)])) for s in surfaces
                 if acc.get((metric, group, s))}
        base = means.get(baseline)
        out = {s: (v / base if base else float("nan")) for s, v in means.items()}
        return means, out

    summary = {}
    for m in metrics:
        means, ratio = ratios(m, "all")
        groups = sorted({g for (mm, g, _) in acc if mm == m and g != "all"})
        summary[m] = {
            "mean_response": means,
            "ratio": ratio,
            "ratio_by_filter": {g.split(":", 1)[1]: ratios(m, g)[1] for g in groups
                                if g.startswith("filter:")},
            "ratio_by_kind": {g.split(":", 1)[1]: ratios(m, g)[1] for g in groups
                              if g.startswith("kind:")},
            "n": len(cases[m]),
        }
    return summary


def visible_fraction_medians(rows, surfaces) -> dict:
    """Median ``visible_fraction`` (the blind-spot report, :mod:`brdfdiff.blindspot`) of the
    degraded pairs (level > 0) per surface, with the number of pairs it is defined for, also
    per material kind and per domain of the pair's report (``"isotropic"`` when both BRDFs
    are isotropic, else ``"4d"``), and how many pairs were counted on the isotropic domain.

    Returns
    -------
    dict
        ``{surface: {"median": float, "n": int, "isotropic_domain": int,
        "by_kind": {kind: {"median", "n"}}, "by_domain": {domain: {"median", "n"}}}}``; NaN
        (n 0) where no pair had a value.
    """
    values = {}
    domain = {}
    for material, kind, filt, level, surface, metric, value in rows:
        if float(level) <= 0:
            continue
        key = (material, kind, filt, float(level), surface)
        if metric == VISIBLE_FRACTION and math.isfinite(float(value)):
            values[key] = float(value)
        elif metric == ISOTROPIC_DOMAIN:
            domain[key] = "isotropic" if float(value) == 1.0 else "4d"
    acc, by_kind, by_domain = defaultdict(list), defaultdict(list), defaultdict(list)
    for key, v in values.items():
        acc[key[4]].append(v)
        by_kind[key[4], key[1]].append(v)
        by_domain[key[4], domain.get(key, "4d")].append(v)

    def med(vs):
        return {"median": float(np.median(vs)) if vs else float("nan"), "n": len(vs)}

    kinds = sorted({k for _, k in by_kind})
    return {s: {**med(acc[s]), "isotropic_domain": len(by_domain[s, "isotropic"]),
                "by_kind": {k: med(by_kind[s, k]) for k in kinds},
                "by_domain": {d: med(by_domain[s, d]) for d in ("isotropic", "4d")}}
            for s in surfaces}
