"""Blind spots of a test surface: how much of a BRDF difference its direction table can see.

A direction table samples only some of the 4D space of (incident, outgoing) direction pairs:
its ``onion_histogram`` (``tables/FORMAT.md``, "Coverage") counts the lit pixels in each of the
13^4 = 28,561 onion-slice cells.  Two BRDFs that differ only in cells the table never visits
render identically on it and pass every image metric.  This package measures the difference of
two BRDFs cell by cell over the *whole* domain, renderer-free, and reports which part of it the
table can see (``docs/blindspot.md``)::

    domain_error     = sqrt(sum_c D_c / sum_c W_c)
    seen_error       = sqrt(sum_{c seen} D_c / sum_{c seen} W_c)
    visible_fraction = sum_{c seen} D_c / sum_c D_c

Its modules, each with its part of the theory:

* :mod:`~brdfdiff.blindspot.domain` - the cells (13^4 onion cells, or the 1,183 cells of the
  isotropic domain), their quadrature and the cells a table sees;
* :mod:`~brdfdiff.blindspot.measure` - what ``D_c`` and ``W_c`` integrate (luminance or log
  luminance, cosine-weighted);
* :mod:`~brdfdiff.blindspot.pairing` - which domain a pair is compared on (its isotropy);
* :mod:`~brdfdiff.blindspot.difference` - the integral itself (compiled kernels), once per pair;
* :mod:`~brdfdiff.blindspot.report` - the report of one table;
* :mod:`~brdfdiff.blindspot.figure` - its pictures (the PNG figure loads matplotlib only when
  drawn).

The public names of those modules are re-exported here.
"""

from __future__ import annotations

from .difference import (
    DomainDifference,
    DomainReference,
    blind_spot,
    domain_difference,
    domain_difference_trusted,
    domain_error,
)
from .domain import (
    DEFAULT_SAMPLES_PER_AXIS,
    DOMAIN_CELLS,
    DOMAIN_SEEN,
    DOMAINS,
    THETA_BANDS_DEG,
    THETA_H_BANDS_DEG,
    DomainSamples,
    clear_cache,
    domain_samples,
    seen_cells,
    table_histograms,
)
from .figure import blindspot_figure_png, blindspot_image, write_blindspot_figure
from .measure import DEFAULT_MEASURE, LOG_EPSILON, MEASURES, NO_DIFFERENCE_TOLERANCE
from .pairing import DOMAIN_CHOICES, pair_domain, pair_domain_trusted
from .report import BlindSpotReport, format_percent

__all__ = [
    "DEFAULT_SAMPLES_PER_AXIS",
    "DOMAINS",
    "DOMAIN_CELLS",
    "DOMAIN_SEEN",
    "LOG_EPSILON",
    "MEASURES",
    "DEFAULT_MEASURE",
    "NO_DIFFERENCE_TOLERANCE",
    "THETA_BANDS_DEG",
    "THETA_H_BANDS_DEG",
    "DomainSamples",
    "DomainReference",
    "DomainDifference",
    "BlindSpotReport",
    "DOMAIN_CHOICES",
    "domain_samples",
    "pair_domain",
    "pair_domain_trusted",
    "domain_difference_trusted",
    "clear_cache",
    "format_percent",
    "seen_cells",
    "table_histograms",
    "domain_difference",
    "blind_spot",
    "domain_error",
    "blindspot_image",
    "blindspot_figure_png",
    "write_blindspot_figure",
]
