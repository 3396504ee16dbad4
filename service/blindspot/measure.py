"""What the blind-spot report integrates: the measures of a BRDF difference over the domain.

For the measure ``"luminance"`` the difference in cell ``c`` (one of the cells of
:mod:`brdfdiff.blindspot.domain`) is ::

    D_c = integral over c of (Y_ref - Y_test)^2 cos(theta_i) cos(theta_o) d omega_i d omega_o

with ``Y = 0.2126 R + 0.7152 G + 0.0722 B`` the Rec. 709 relative luminance of the linear RGB
BRDF value (ITU-R BT.709-6 item 3.2; :data:`brdfdiff.display.REC709_LUMA`, the weights the rest
of brdfdiff uses), in 1/sr. ``"log_luminance"`` replaces the squared difference by ``(log(EPS +
Y_ref) - log(EPS + Y_test))^2`` with :data:`LOG_EPSILON` = 1e-3 1/sr, which keeps a narrow
specular peak from dominating the sum. ``"log_luminance"`` is the default
(:data:`DEFAULT_MEASURE`): with the plain luminance measure a microfacet BRDF's difference
concentrates at grazing mirror pairs (height-correlated Smith GGX grows like 1/cos theta there),
so the quadrature does not converge at affordable densities (domain_error of GGX alpha 0.2 vs
0.3 changes by 34 % from n = 2 to n = 4, against 0.02 % for the log measure;
``docs/blindspot.md``) and visible_fraction is ~0 for every surface. ``W_c`` is the same
integral of 1 (the cosine-weighted measure of the cell, sr^2; summed over all cells it is pi^2).
Both are the cosine-weighted L2 BRDF distances of the BRDF-fitting literature: Ngan, Durand,
Matusik 2005, "Experimental analysis of BRDF models" (EGSR), fit models by a cosine-weighted L2
error over the measured directions; log-compressed errors for specular materials are used e.g.
by Löw, Kronander, Ynnerman, Unger 2012, "BRDF models for accurate and efficient rendering of
glossy surfaces" (ACM TOG 31(1)). The weights here (cos theta_i cos theta_o over the whole
domain, the onion cells as the partition) are brdfdiff's definition, not a copy of either
paper's.

::

    domain_error     = sqrt(sum_c D_c / sum_c W_c)                       (1/sr, or log units)
    seen_error       = sqrt(sum_{c seen} D_c / sum_{c seen} W_c)
    visible_fraction = sum_{c seen} D_c / sum_c D_c

A cell is *seen* by a table when at least one lit pixel falls in it (``onion_histogram > 0``;
for a view stack the union of its views).  ``visible_fraction`` is None when the BRDFs do not
differ: ``sum D_c <= NO_DIFFERENCE_TOLERANCE * sum_c W_c Y_ref^2`` (luminance) or
``<= NO_DIFFERENCE_TOLERANCE * sum_c W_c`` (log, whose differences are already relative), i.e.
a relative RMS difference below 1e-5.
"""

from __future__ import annotations

__all__ = ["MEASURES", "DEFAULT_MEASURE", "LOG_EPSILON", "NO_DIFFERENCE_TOLERANCE"]

#: The two measures (see the module docstring).
MEASURES = ("luminance", "log_luminance")
#: The measure used when none is named (see the module docstring).
DEFAULT_MEASURE = "log_luminance"

#: epsilon of the ``log_luminance`` measure, 1/sr (about a tenth of a dark, 3 % albedo,
#: Lambertian BRDF, 0.03 / pi = 0.0095 1/sr).
LOG_EPSILON = 1e-3

#: Relative squared difference below which two BRDFs count as equal (relative RMS 1e-5:
#: float32 BRDF values carry about 6e-8 relative rounding).
NO_DIFFERENCE_TOLERANCE = 1e-10
