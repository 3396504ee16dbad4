"""``domain_error``: the renderer-free BRDF distance over the whole domain, as a registry metric.

Unlike the image metrics it reads no image: its value is the blind-spot integral of the two
BRDFs over the 13^4 onion-slice cells (:mod:`brdfdiff.blindspot`, ``docs/blindspot.md``),
``sqrt(sum_c D_c / sum_c W_c)`` with the default log-luminance measure.  The engine computes
that integral once per comparison and hands it to every view's :class:`MetricContext`
(``ctx.memo("domain_difference", ...)``); a context built from images alone cannot provide it.
"""

from __future__ import annotations

from brdfdiff.errors import InvalidInput

from .base import Implementation, Metric

__all__ = ["DOMAIN_ERROR", "DOMAIN_DIFFERENCE_KEY"]

#: The memo key under which the engine stores the comparison's DomainDifference.
DOMAIN_DIFFERENCE_KEY = "domain_difference"


def _missing():
    raise InvalidInput("domain_error needs the two BRDFs, not images: compute it with "
                     "brdfdiff.compare / engine.compare (or brdfdiff.blindspot.domain_error)")


def _value(ctx) -> dict:
    difference = ctx.memo(DOMAIN_DIFFERENCE_KEY, _missing)
    return {"domain_error": float(difference.domain_error)}


DOMAIN_ERROR = Metric(
    name="domain_error", direction="lower", value_range=(0.0, float("inf")), input="brdf",
    reference="cosine-weighted L2 distance of log(1e-3 + luminance) over all pairs of "
    "directions, per onion-slice cell (docs/blindspot.md; Ngan et al. 2005, Löw et al. 2012)",
    fast=Implementation("brdfdiff", "stratified onion-cell quadrature (brdfdiff.blindspot)",
                        values=_value),
)
