"""Blind spots of a test surface: how much of a BRDF difference its direction table can see.

A direction table samples only some of the 4D space of (incident, outgoing) direction pairs:
its ``onion_histogram`` (``tables/FORMAT.md``, "Coverage") counts the lit pixels in each of the
13^4 = 28,561 onion-slice cells.  Two BRDFs that differ only in cells the table never visits
render identically on it and pass every image metric.  This module measures the difference of
two BRDFs cell by cell over the *whole* domain, renderer-free, and reports which part of it the
table can see.  Pure numerics: no I/O (the PNG writer is :mod:`brdfdiff.blindspot_figure`).

Domain and cells
----------------
Onion-slice parameterisation (Havran, Filip, Myszkowski 2010, "Bidirectional texture function
compression based on multi-level vector quantization", CGF 29(1); HFM16 Section 4;
:mod:`brdfdiff.precompute.coverage`): a local unit vector is
``(x, y, z) = (sin beta, cos beta sin alpha, cos beta cos alpha)`` with alpha, beta in
[-90, 90] degrees, which covers the upper hemisphere exactly once.  Its solid-angle element is
``d omega = cos(beta) d alpha d beta`` (the two coordinate tangents are orthogonal, of lengths 1
and cos beta) and ``cos theta = z = cos(beta) cos(alpha)``.  Each angle has 13 bins centred on
-90, -75, ..., 90 degrees (``bin = round((deg + 90) / 15)``), so the cell edges are -90, -82.5,
-67.5, ..., 82.5, 90 (the two end bins are half-width).  A cell ``c`` is the box
``[beta_i, alpha_i, beta_o, alpha_o]`` of four such bins, the index order of
``onion_histogram``.

Measure
-------
For the measure ``"luminance"`` the difference in cell ``c`` is ::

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
domain, the onion cells as the partition) are this module's definition, not a copy of either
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

The isotropic domain
--------------------
An isotropic BRDF depends on (theta_i, theta_o, |phi_i - phi_o|) only, so a 4D cell hides
nothing from it when the surface sees a rotation of that cell about the normal.  For such a pair
(``domain="isotropic"``) the cells are those of ``iso_histogram``
(:mod:`brdfdiff.precompute.coverage`, ``tables/FORMAT.md``): theta_i and theta_o in 13 equal
bins of [0, 90] degrees, |delta phi| in 13 equal bins of [0, 180] degrees, folded by
reciprocity into ``[theta_lo, theta_hi, delta phi]`` (1,183 cells; lo > hi stays empty).  With
``d omega = sin(theta) d theta d phi`` the cosine-weighted measure of the pairs whose
(theta_i, theta_o, |delta phi|) lie in a box is ::

    W = [sin^2(theta) / 2]_{theta_i box} [sin^2(theta) / 2]_{theta_o box} 4 pi |box of delta phi|

(for each phi_i, phi_o lies in two arcs of the |delta phi| box: 2 x 2 pi), which again sums to
pi^2 over the domain.  D is the same integral as above, evaluated at ``phi_i = 0,
phi_o = delta phi`` (any rotation gives the same value for an isotropic BRDF).  A folded cell
with lo < hi is the union of the two boxes (theta_i in lo, theta_o in hi) and the mirror one,
both integrated, so a BRDF that is not reciprocal is still measured exactly; a cell is seen when
``iso_histogram > 0`` (a stack: any view).  ``domain_error`` is the same integral on either
domain; ``visible_fraction``, ``seen_error`` and ``unseen_regions`` count the seen cells of the
pair's domain.

Quadrature
----------
Each cell is split into ``n`` equal sub-intervals per axis (``n = samples_per_axis``, n^4
sub-boxes per cell); the BRDF is evaluated at the centre of each sub-box (a product midpoint
rule) and weighted by the *exact* cosine-weighted measure of the sub-box, which factorises:
``integral cos(alpha) d alpha = sin a1 - sin a0`` and
``integral cos^2(beta) d beta = [beta / 2 + sin(2 beta) / 4]``.  Hence ``sum_c W_c = pi^2`` to
rounding for every n, and a constant difference is integrated exactly.  On the isotropic domain
each (unfolded) box is split into n sub-intervals per axis (n^3 samples; ``sin^2 / 2`` and the
delta phi length are the exact weights).  The sample directions, weights and band labels are
computed once per n and domain (:func:`domain_samples`, cached).
"""

from __future__ import annotations

import contextlib
import functools
import math
from dataclasses import dataclass, field

import numba as nb

from brdfdiff.infra.kernel_cache import kernel
import numpy as np

from brdfdiff.brdf.base import planar_values
from brdfdiff.display import REC709_LUMA, quantize_uint8
from brdfdiff.precompute.coverage import N_ISO_BINS, N_NODES
from brdfdiff.precompute.frames import half_diff_angles
from brdfdiff.precompute.plot import unfold_iso, unfold_onion
from brdfdiff.errors import InvalidInput

__all__ = [
    "DEFAULT_SAMPLES_PER_AXIS",
    "DOMAINS",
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
    "clear_cache",
    "format_percent",
    "seen_cells",
    "domain_difference",
    "blind_spot",
    "domain_error",
    "blindspot_image",
]

#: Sub-intervals per onion axis and cell (n^4 samples per cell); chosen from the measurements
#: in ``docs/blindspot.md`` (``bench/bench_blindspot.py``): at n = 1 (the cell centre, exact
#: cosine weights) a whole report costs about 1 ms, and doubling to n = 2 changes
#: domain_error by 0.3 % for GGX alpha 0.2 vs 0.3 (3 % for the specular alpha 0.05 vs 0.08,
#: for which n = 2 is within 0.4 % of n = 4).  n = 2 costs about 10 ms per compare.
DEFAULT_SAMPLES_PER_AXIS = 1

#: The two domains (see the module docstring): the 13^4 onion cells of the whole 4D domain, and
#: the 1,183 cells of the isotropic domain.
DOMAINS = ("4d", "isotropic")

#: What a caller may ask for: ``"auto"`` (the default) takes the isotropic domain when both
#: BRDFs are isotropic (:attr:`brdfdiff.brdf.BRDF.isotropic` is True) and the 4D one otherwise.
DOMAIN_CHOICES = ("auto",) + DOMAINS

#: The two measures (see the module docstring).
MEASURES = ("luminance", "log_luminance")
#: The measure used when none is named (see the module docstring, "Measure").
DEFAULT_MEASURE = "log_luminance"

#: epsilon of the ``log_luminance`` measure, 1/sr (about a tenth of a dark, 3 % albedo,
#: Lambertian BRDF, 0.03 / pi = 0.0095 1/sr).
LOG_EPSILON = 1e-3

#: Relative squared difference below which two BRDFs count as equal (relative RMS 1e-5:
#: float32 BRDF values carry about 6e-8 relative rounding).
NO_DIFFERENCE_TOLERANCE = 1e-10

#: Band edges (degrees) of max(theta_i, theta_o) for ``unseen_regions``.
THETA_BANDS_DEG = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0)
#: Band edges (degrees) of theta_h (half vector to normal) for ``unseen_regions``; finer near 0
#: where specular lobes live.
THETA_H_BANDS_DEG = (0.0, 5.0, 10.0, 20.0, 30.0, 45.0, 60.0, 90.0)

_N_CELLS = N_NODES**4
#: Cell shapes (folded for the isotropic domain) and the shape of the unfolded boxes the
#: quadrature integrates (the isotropic boxes (theta_i, theta_o, delta phi) before folding).
_CELL_SHAPE = {"4d": (N_NODES,) * 4, "isotropic": (N_ISO_BINS,) * 3}
_N_BOXES = {"4d": _N_CELLS, "isotropic": N_ISO_BINS**3}
_N_HB = len(THETA_H_BANDS_DEG) - 1
_N_BANDS = (len(THETA_BANDS_DEG) - 1) * _N_HB
#: Largest n whose samples are kept in memory (n = 4: 7.3 M samples, about 160 MB); larger n
#: is evaluated in chunks of one beta_i bin and not cached.
_MAX_CACHED = 4
#: The same for the isotropic domain (n^3 per box: n = 8 is 1.1 M samples, about 25 MB).
_MAX_CACHED_ISO = 8


# ----------------------------------------------------------------------------- samples
def _cell_edges() -> np.ndarray:
    """The 14 onion cell edges per axis, radians: -90, -82.5, -67.5, ..., 82.5, 90 degrees."""
    step = 180.0 / (N_NODES - 1)
    inner = -90.0 + step * (np.arange(N_NODES - 1) + 0.5)
    return np.radians(np.concatenate([[-90.0], inner, [90.0]]))


def _axis_nodes(n: int):
    """Sub-box centres and exact weights along one onion axis.

    Returns
    -------
    centre : ndarray of shape (13, n)
        Sub-interval centres (radians), ``[bin, sub]``.
    w_alpha, w_beta : ndarray of shape (13, n)
        ``integral cos(a) da`` and ``integral cos^2(b) db`` over each sub-interval.
    """
    e = _cell_edges()
    t = np.linspace(0.0, 1.0, n + 1)
    sub = e[:-1, None] + (e[1:] - e[:-1])[:, None] * t[None, :]  # (13, n + 1)
    centre = 0.5 * (sub[:, :-1] + sub[:, 1:])
    w_alpha = np.diff(np.sin(sub), axis=1)
    w_beta = np.diff(0.5 * sub + 0.25 * np.sin(2.0 * sub), axis=1)
    return centre, w_alpha, w_beta


@dataclass(frozen=True, eq=False)
class DomainSamples:
    """Stratified sample pairs of the whole (incident, outgoing) hemisphere product.

    Samples are ordered cell-major: for the 4D domain the flat cell index
    ``((beta_i * 13 + alpha_i) * 13 + beta_o) * 13 + alpha_o`` (the C order of
    ``onion_histogram``), then the n^4 sub-boxes of the cell; for the isotropic domain the
    unfolded box ``(theta_i * 13 + theta_o) * 13 + dphi``, then its n^3 sub-boxes (``phi_i``
    is 0 and ``phi_o`` is delta phi).

    Attributes
    ----------
    samples_per_axis : int
        n.
    beta_i_bins : tuple of int
        The bins of the first axis covered (beta_i, or theta_i on the isotropic domain): all 13
        for :func:`domain_samples`, one for a chunk.
    theta_i, phi_i, theta_o, phi_o : ndarray of shape (N,), float32
        Local angles (radians, ``tables/FORMAT.md`` frame, phi in [0, 2 pi)) of the sub-box
        centres; ``N = len(beta_i_bins) * 13^3 * n^4`` (isotropic: ``13^2 * n^3``).
    weight : ndarray of shape (N,), float32
        Exact cosine-weighted measure ``integral cos(theta_i) cos(theta_o) d omega_i d omega_o``
        of each sub-box, sr^2.
    band : ndarray of shape (N,), int16
        ``unseen_regions`` band of the sample: ``t * 7 + h`` with ``t`` the
        :data:`THETA_BANDS_DEG` band of max(theta_i, theta_o) and ``h`` the
        :data:`THETA_H_BANDS_DEG` band of theta_h.
    cell_weight : ndarray of shape (13, 13, 13, 13) or (13, 13, 13), float64
        ``W_c`` (sr^2) of each 4D cell, or of each unfolded isotropic box
        ``[theta_i, theta_o, dphi]``; sums to pi^2 over the full domain.
    domain : {"4d", "isotropic"}
    """

    samples_per_axis: int
    beta_i_bins: tuple
    theta_i: np.ndarray
    phi_i: np.ndarray
    theta_o: np.ndarray
    phi_o: np.ndarray
    weight: np.ndarray
    band: np.ndarray
    cell_weight: np.ndarray
    domain: str = "4d"

    @property
    def samples_per_cell(self) -> int:
        """n^4 (isotropic: n^3 per unfolded box)."""
        return self.samples_per_axis ** (4 if self.domain == "4d" else 3)

    @property
    def size(self) -> int:
        """Number of sample pairs N."""
        return int(self.theta_i.shape[0])


def _build_samples(n: int, beta_i_bins) -> DomainSamples:
    centre, wa, wb = _axis_nodes(n)
    b = centre[:, None, :, None]  # direction grid [beta bin, alpha bin, beta sub, alpha sub]
    a = centre[None, :, None, :]
    x = np.broadcast_to(np.sin(b), (N_NODES, N_NODES, n, n))
    y = np.cos(b) * np.sin(a)
    z = np.cos(b) * np.cos(a)
    theta = np.arccos(np.clip(z, -1.0, 1.0))
    phi = np.mod(np.arctan2(y, x), 2.0 * np.pi)
    wdir = wb[:, None, :, None] * wa[None, :, None, :]  # (13, 13, n, n), sums to pi

    bins = tuple(int(k) for k in beta_i_bins)
    sel = np.asarray(bins)
    shape = (len(bins), N_NODES, N_NODES, N_NODES, n, n, n, n)

    def inc(arr):  # incident: [bi, ai, ., ., sbi, sai, ., .]
        return arr[sel][:, :, None, None, :, :, None, None]

    def out(arr):  # outgoing: [., ., bo, ao, ., ., sbo, sao]
        return arr[None, None, :, :, None, None, :, :]

    def flat(arr, dtype):
        return np.ascontiguousarray(np.broadcast_to(arr, shape), dtype=dtype).reshape(-1)

    ti = inc(theta)
    to = out(theta)
    weight = inc(wdir) * out(wdir)
    band = _band(ti, inc(phi), to, out(phi))
    cell_weight = np.zeros((N_NODES,) * 4)
    cw = (wdir.sum(axis=(2, 3)))  # (13, 13) per direction cell
    cell_weight[sel] = (cw[sel][:, :, None, None] * cw[None, None, :, :])
    return DomainSamples(
        samples_per_axis=n, beta_i_bins=bins,
        theta_i=flat(ti, np.float32), phi_i=flat(inc(phi), np.float32),
        theta_o=flat(to, np.float32), phi_o=flat(out(phi), np.float32),
        weight=flat(weight, np.float32), band=flat(band, np.int16),
        cell_weight=cell_weight,
    )


#: A theta_h within this (radians) of a band edge is on it, and an edge belongs to the band
#: above it: the 4D samples that lie on a theta_h edge exactly (symmetric sub-box centres on
#: the 30, 45 and 60 degree edges; 1.5 % of the weight at n = 1, 0.1 % at n = 2) then fall one
#: way whatever the last bits of their angles.  (max(theta_i, theta_o) is a sample's own
#: theta: no arithmetic moves it across an edge.)
_BAND_EDGE_TOLERANCE = 1e-9


def _band(theta_i, phi_i, theta_o, phi_o) -> np.ndarray:
    """``unseen_regions`` band ``t * 7 + h`` of max(theta_i, theta_o) and of theta_h
    (:func:`brdfdiff.precompute.frames.half_diff_angles`) of broadcastable angle arrays
    (radians); a theta_h edge belongs to the band above it (:data:`_BAND_EDGE_TOLERANCE`)."""
    theta_h, _ = half_diff_angles(theta_i, phi_i, theta_o, phi_o)
    tmax = np.maximum(theta_i, theta_o)
    tb = np.clip(np.searchsorted(np.radians(THETA_BANDS_DEG), tmax, side="right") - 1,
                 0, len(THETA_BANDS_DEG) - 2)
    hb = np.clip(np.searchsorted(np.radians(THETA_H_BANDS_DEG), theta_h + _BAND_EDGE_TOLERANCE,
                                 side="right") - 1, 0, _N_HB - 1)
    return tb * _N_HB + hb


def _iso_axes(n: int):
    """Sub-box centres and exact weights of the isotropic axes.

    Returns
    -------
    theta, w_theta : ndarray of shape (13, n)
        Centres (radians) and ``integral sin(t) cos(t) dt = [sin^2 / 2]`` of the sub-intervals
        of the 13 equal theta bins of [0, pi/2].
    dphi, w_dphi : ndarray of shape (13, n)
        Centres (radians) and ``4 pi x length`` (the measure of the (phi_i, phi_o) pairs whose
        |delta phi| lies in the sub-interval) of the 13 equal bins of [0, pi].
    """
    t = np.linspace(0.0, 1.0, n + 1)
    k = np.arange(N_ISO_BINS)[:, None]
    th = (np.pi / 2) / N_ISO_BINS * (k + t[None, :])  # (13, n + 1)
    dp = np.pi / N_ISO_BINS * (k + t[None, :])
    return (0.5 * (th[:, :-1] + th[:, 1:]), np.diff(0.5 * np.sin(th) ** 2, axis=1),
            0.5 * (dp[:, :-1] + dp[:, 1:]), 4.0 * np.pi * np.diff(dp, axis=1))


def _build_iso_samples(n: int, theta_i_bins) -> DomainSamples:
    theta, wt, dphi, wd = _iso_axes(n)
    bins = tuple(int(k) for k in theta_i_bins)
    sel = np.asarray(bins)
    m = N_ISO_BINS
    shape = (len(bins), m, m, n, n, n)  # [bi, bo, bd, si, so, sd]
    ti = theta[sel][:, None, None, :, None, None]
    to = theta[None, :, None, None, :, None]
    dp = dphi[None, None, :, None, None, :]
    weight = (wt[sel][:, None, None, :, None, None] * wt[None, :, None, None, :, None]
              * wd[None, None, :, None, None, :])
    # incident at phi_i = 0, outgoing at phi_o = delta phi
    band = _band(ti, 0.0, to, dp)

    def flat(arr, dtype):
        return np.ascontiguousarray(np.broadcast_to(arr, shape), dtype=dtype).reshape(-1)

    cell_weight = np.zeros((m, m, m))
    tw, dw = wt.sum(axis=1), wd.sum(axis=1)
    cell_weight[sel] = tw[sel][:, None, None] * tw[None, :, None] * dw[None, None, :]
    return DomainSamples(
        samples_per_axis=n, beta_i_bins=bins,
        theta_i=flat(ti, np.float32), phi_i=np.zeros(int(np.prod(shape)), np.float32),
        theta_o=flat(to, np.float32), phi_o=flat(dp, np.float32),
        weight=flat(weight, np.float32), band=flat(band, np.int16),
        cell_weight=cell_weight, domain="isotropic",
    )


def _check_domain(domain) -> str:
    from brdfdiff.validation import check_choice  # the one check of a choice

    return check_choice("domain", domain, DOMAINS)


def _check_n(samples_per_axis) -> int:
    """The request's check of a blind-spot density (:func:`brdfdiff.validation.check_samples`)."""
    from brdfdiff.validation import check_samples

    return check_samples("samples_per_axis", samples_per_axis)


@functools.lru_cache(maxsize=6)
def _cached_samples(n: int, domain: str = "4d") -> DomainSamples:
    if domain == "isotropic":
        return _build_iso_samples(n, range(N_ISO_BINS))
    return _build_samples(n, range(N_NODES))


def _max_cached(domain: str) -> int:
    return _MAX_CACHED if domain == "4d" else _MAX_CACHED_ISO


def domain_samples(samples_per_axis: int = DEFAULT_SAMPLES_PER_AXIS,
                   domain: str = "4d") -> DomainSamples:
    """The stratified sample pairs of the whole domain for ``samples_per_axis`` (cached).

    Parameters
    ----------
    samples_per_axis : int
        n: 1..4 on the 4D domain (n^4 samples per cell, 28,561 n^4 in all), 1..8 on the
        isotropic one (n^3 per unfolded box, 2,197 n^3 in all).  Larger n is not held in
        memory: :func:`domain_difference` evaluates it in chunks.
    domain : {"4d", "isotropic"}

    Returns
    -------
    DomainSamples
        The same (read-only) object on every call with the same n and domain.
    """
    n = _check_n(samples_per_axis)
    domain = _check_domain(domain)
    if n > _max_cached(domain):
        raise InvalidInput(f"samples_per_axis: {n} > {_max_cached(domain)} is evaluated in "
                         "chunks; call domain_difference / domain_error instead")
    s = _cached_samples(n, domain)
    for a in (s.theta_i, s.phi_i, s.theta_o, s.phi_o, s.weight, s.band, s.cell_weight):
        a.flags.writeable = False
    return s


def clear_cache() -> None:
    """Drop the cached samples (:func:`domain_samples`) of every n."""
    _cached_samples.cache_clear()


def _sample_chunks(n: int, domain: str = "4d"):
    """The samples of n: one cached object for small n, else one chunk per first-axis bin."""
    if n <= _max_cached(domain):
        yield domain_samples(n, domain)
    elif domain == "4d":
        for bi in range(N_NODES):
            yield _build_samples(n, [bi])
    else:
        for bi in range(N_ISO_BINS):
            yield _build_iso_samples(n, [bi])


def _isotropy_of(brdf) -> dict:
    iso = getattr(brdf, "isotropic", None)
    record = {"name": getattr(brdf, "name", type(brdf).__name__),
              "isotropic": None if iso is None else bool(iso),
              "basis": str(getattr(brdf, "isotropy_basis", "unknown"))}
    test = getattr(brdf, "isotropy_test", None)  # a user BRDF's rotation test: change, close
    if isinstance(test, dict):
        record["rotation_test"] = test
    return record


def pair_domain(reference, test, requested: str = "auto") -> tuple[str, dict]:
    """The domain of a pair's blind-spot report, and the record of how it was decided.

    Parameters
    ----------
    reference, test : BRDF or object
        Their ``isotropic`` (True, False or None) and ``isotropy_basis`` attributes are read;
        an object without them counts as unknown (None).
    requested : {"auto", "4d", "isotropic"}
        ``"auto"``: the isotropic domain when both are isotropic, else 4D.  ``"4d"`` and
        ``"isotropic"`` are taken as asked (the isotropic domain evaluates each BRDF at
        phi_i = 0 only, which for an anisotropic BRDF is one slice of it).

    Returns
    -------
    domain : {"4d", "isotropic"}
    record : dict
        ``{"requested", "domain", "pair_isotropic", "reference": {"name", "isotropic",
        "basis"}, "test": {...}}``; ``pair_isotropic`` is True when both sides are isotropic,
        False when one is not, None when neither is known to be anisotropic and one is unknown.
        A side decided by a rotation test (a user BRDF's ``isotropy_test``) also carries it as
        ``"rotation_test"``: ``{"change", "tolerance", "close", ...}``, ``close`` True (with a
        ``note``) when the change is within a factor of 3 of the tolerance.
    """
    from brdfdiff.validation import check_choice  # the one check of a choice

    check_choice("blind_spot_domain", requested, DOMAIN_CHOICES)
    sides = {"reference": _isotropy_of(reference), "test": _isotropy_of(test)}
    flags = [v["isotropic"] for v in sides.values()]
    pair = False if False in flags else (None if None in flags else True)
    domain = requested if requested != "auto" else ("isotropic" if pair else "4d")
    return domain, {"requested": requested, "domain": domain, "pair_isotropic": pair, **sides}


# ------------------------------------------------------------------------- seen cells
def seen_cells(histogram, domain: str = "4d") -> np.ndarray:
    """Cells a table sees: at least one lit pixel in the cell.

    Parameters
    ----------
    histogram : array_like of shape C, or (K, *C), or a sequence of K such arrays
        A table's ``onion_histogram`` (``domain="4d"``, C = (13, 13, 13, 13), counts
        ``[beta_i, alpha_i, beta_v, alpha_v]``) or ``iso_histogram`` (``"isotropic"``,
        C = (13, 13, 13), ``[theta_lo, theta_hi, dphi]``), or the per-view histograms of a view
        stack, whose union (sum of the counts) is used.
    domain : {"4d", "isotropic"}

    Returns
    -------
    ndarray of shape C, bool
        True where the (summed) count is > 0.
    """
    domain = _check_domain(domain)
    what = "onion_histogram" if domain == "4d" else "iso_histogram"
    if isinstance(histogram, list | tuple):
        if not histogram:
            raise InvalidInput(f"{what}: an empty list of views")
        hist = np.stack([np.asarray(h) for h in histogram])
    else:
        hist = np.asarray(histogram)
    cell = _CELL_SHAPE[domain]
    if hist.shape == cell:
        return hist > 0
    if hist.ndim == len(cell) + 1 and hist.shape[1:] == cell:
        return (hist > 0).any(axis=0)
    raise InvalidInput(f"{what}: expected shape {cell} or (K, *{cell}), got {hist.shape}")


def _as_seen(seen, domain: str = "4d") -> np.ndarray:
    """A bool mask of the domain's cell shape from a mask, a histogram or a list of per-view
    histograms."""
    arr = None if isinstance(seen, list | tuple) else np.asarray(seen)
    if arr is not None and arr.dtype == bool:
        if arr.shape != _CELL_SHAPE[domain]:
            raise InvalidInput(f"seen: expected a mask of shape {_CELL_SHAPE[domain]} "
                             f"({domain} domain), got {arr.shape}")
        return arr
    return seen_cells(seen, domain)


# ----------------------------------------------------------------------------- BRDFs
#: Sample sets up to this size (the 4D set of n = 1, 28,561 pairs; the isotropic ones up to
#: n = 3) are evaluated with numba's parallel kernels held to the calling thread: there a
#: BRDF kernel takes about 0.2 ms on one core of the 2-core reference machine (0.1 ms on
#: two), while waking the pool's sleeping worker, which waits for a core whenever another
#: process holds one, costs up to a scheduler slice (median 6 ms per BRDF evaluation within a
#: compare on a busy machine; ``bench/bench_blindspot_cold.py``).  Larger sets keep every
#: thread.
_ONE_THREAD_SAMPLES = 1 << 16


@contextlib.contextmanager
def _calling_thread_only(size: int):
    """Hold numba's parallel kernels to the calling thread while the body evaluates ``size``
    samples (<= :data:`_ONE_THREAD_SAMPLES`); numba's thread count is per thread, and the
    caller's is restored on leaving."""
    if size > _ONE_THREAD_SAMPLES or (threads := nb.get_num_threads()) == 1:
        yield
        return
    nb.set_num_threads(1)
    try:
        yield
    finally:
        nb.set_num_threads(threads)


def _planar(brdf, s: DomainSamples, field_name: str) -> np.ndarray:
    """(3, N) float32 BRDF values of ``brdf`` at the samples (as :func:`brdfdiff.shading.shade`
    calls it: ``evaluate_planar`` if present, else ``evaluate``, else a plain function).

    A small sample set is evaluated on the calling thread only
    (:func:`_calling_thread_only`): the BRDF kernels compute each sample on its own, so the
    values do not depend on the number of threads.
    """
    with _calling_thread_only(s.size):
        return planar_values(brdf, s.theta_i, s.phi_i, s.theta_o, s.phi_o, field_name)


def _luminance(brdf, s: DomainSamples, measure: str, field_name: str):
    """Y (luminance) or log(EPS + Y) (log_luminance) of ``brdf`` at the samples.

    Returns
    -------
    y : ndarray of shape (N,), float32
    scale : float
        ``sum_k weight_k Y_k^2`` (luminance) or ``sum_k weight_k`` (log).
    """
    f = np.ascontiguousarray(_planar(brdf, s, field_name))
    y = np.empty(s.size, np.float32)
    scale = _luma_kernel(f, REC709_LUMA, measure == "log_luminance", np.float32(LOG_EPSILON),
                         s.weight, y)
    if not math.isfinite(scale):
        raise InvalidInput(f"{field_name}: the BRDF returned non-finite values")
    return y, scale


@kernel(nogil=True)
def _luma_kernel(f, w, use_log, eps, weight, out):
    """out[k] = Y_k or log(eps + max(Y_k, 0)); returns sum weight Y^2 (or sum weight)."""
    acc = 0.0
    for k in range(out.shape[0]):
        y = w[0] * f[0, k] + w[1] * f[1, k] + w[2] * f[2, k]
        if use_log:
            out[k] = np.log(max(y, np.float32(0.0)) + eps)
            acc += weight[k] * (1.0 + 0.0 * y)  # y enters so that NaN/inf propagate
        else:
            out[k] = y
            acc += weight[k] * np.float64(y) * np.float64(y)
    return acc


@kernel(nogil=True)
def _difference_kernel(f, w, use_log, eps, y_ref, weight, band, spc, cell_d, band_d):
    """Per cell c (``spc`` consecutive samples): cell_d[c] = sum of weight (Y - Y_ref)^2 and
    band_d[c, b] the same sum over the samples of band b."""
    n_bands = band_d.shape[1]
    for c in range(cell_d.shape[0]):
        for b in range(n_bands):
            band_d[c, b] = 0.0
        acc = 0.0
        for k in range(c * spc, (c + 1) * spc):
            y = w[0] * f[0, k] + w[1] * f[1, k] + w[2] * f[2, k]
            if use_log:
                y = np.log(max(y, np.float32(0.0)) + eps)
            d = y - y_ref[k]
            v = d * d * weight[k]
            acc += np.float64(v)
            band_d[c, band[k]] += v
        cell_d[c] = acc


@kernel(nogil=True)
def _unseen_band_sum(band_d, unseen):
    """Sum of the rows of ``band_d`` (cells x bands, float32) where ``unseen`` (cells, bool),
    in float64 and in row order: ``band_d[unseen].sum(axis=0, dtype=np.float64)`` to the bit,
    without copying the rows.

    Returns
    -------
    ndarray of shape (bands,), float64
    """
    out = np.zeros(band_d.shape[1])
    for c in range(band_d.shape[0]):
        if unseen[c]:
            for b in range(band_d.shape[1]):
                out[b] += np.float64(band_d[c, b])
    return out


def _check_measure(measure) -> str:
    if measure not in MEASURES:
        raise InvalidInput(f"measure: expected one of {', '.join(MEASURES)}, got {measure!r}")
    return measure


# ------------------------------------------------------------------- reference side
@dataclass(frozen=True, eq=False)
class DomainReference:
    """The reference side of a blind-spot computation, reusable against many test BRDFs.

    Build it once with :meth:`from_brdf` and pass it as ``reference_side`` to
    :func:`domain_difference` / :func:`blind_spot`; it depends only on the reference BRDF, n
    and the measure (cache it under :meth:`key_for`).

    Attributes
    ----------
    samples_per_axis : int
    measure : str
    values : tuple of ndarray, each (N_chunk,), float32
        Y_ref (1/sr) or log(EPS + Y_ref) at the samples, one array per sample chunk (one
        chunk for n <= 4).
    scale : float
        ``sum_c W_c Y_ref^2`` (luminance, sr^-2 sr^2) or ``sum_c W_c`` (log), for the
        no-difference tolerance.
    name : str
        The reference's name.
    domain : {"4d", "isotropic"}
        The domain whose samples ``values`` holds.
    """

    samples_per_axis: int
    measure: str
    values: tuple
    scale: float
    name: str = "reference"
    domain: str = "4d"

    def nbytes(self) -> int:
        """Memory held (bytes), for :class:`brdfdiff.reference_cache.ReferenceCache`."""
        return int(sum(v.nbytes for v in self.values))

    @classmethod
    def from_brdf(cls, brdf, samples_per_axis: int = DEFAULT_SAMPLES_PER_AXIS,
                  measure: str = DEFAULT_MEASURE, domain: str = "4d") -> DomainReference:
        """Evaluate ``brdf`` at the samples of ``samples_per_axis`` once.

        Parameters
        ----------
        brdf : BRDF, object with ``evaluate``/``evaluate_planar``, or function
            ``(theta_i, phi_i, theta_o, phi_o) -> (N, 3)`` linear RGB in 1/sr.
        samples_per_axis : int
        measure : {"luminance", "log_luminance"}
        domain : {"4d", "isotropic"}
        """
        n = _check_n(samples_per_axis)
        measure = _check_measure(measure)
        domain = _check_domain(domain)
        values, scale = [], 0.0
        for s in _sample_chunks(n, domain):
            y, part = _luminance(brdf, s, measure, "reference")
            values.append(y)
            scale += part
        return cls(n, measure, tuple(values), scale, getattr(brdf, "name", "reference"),
                   domain)

    @staticmethod
    def key_for(brdf, samples_per_axis: int = DEFAULT_SAMPLES_PER_AXIS,
                measure: str = DEFAULT_MEASURE, domain: str = "4d") -> tuple | None:
        """A cache key for the :class:`DomainReference` of ``brdf``, or None (never cache).

        ``("blindspot", class, brdf.cache_key(), n, measure, domain)``; None when the BRDF has
        no ``cache_key`` or it returns None (user BRDFs).
        """
        key_fn = getattr(brdf, "cache_key", None)
        key = key_fn() if callable(key_fn) else None
        if key is None:
            return None
        return ("blindspot", type(brdf).__qualname__, key, int(samples_per_axis), str(measure),
                str(domain))


# --------------------------------------------------------------------- difference
@dataclass(frozen=True, eq=False)
class DomainDifference:
    """Cell-by-cell difference of two BRDFs over the whole domain (independent of any table).

    Compute it once per BRDF pair (:func:`domain_difference`), then :meth:`report` per surface.

    Attributes
    ----------
    samples_per_axis : int
    measure : str
    cell_difference : ndarray of shape C, float64
        ``D_c`` (sr^-2 sr^2 for luminance, sr^2 for log); C = (13, 13, 13, 13) on the 4D
        domain, (13, 13, 13) ``[theta_lo, theta_hi, dphi]`` (folded, zero where lo > hi) on
        the isotropic one.
    cell_weight : ndarray of shape C, float64
        ``W_c`` (sr^2).
    band_difference : ndarray of shape (prod(C), 42), float32
        ``D_c`` split by ``unseen_regions`` band (row = flat cell, column = band; see
        :attr:`DomainSamples.band`).
    scale : float
        The no-difference scale (:attr:`DomainReference.scale`).
    domain : {"4d", "isotropic"}
    """

    samples_per_axis: int
    measure: str
    cell_difference: np.ndarray
    cell_weight: np.ndarray
    band_difference: np.ndarray
    scale: float
    domain: str = "4d"

    @property
    def total(self) -> float:
        """sum_c D_c."""
        return float(self.cell_difference.sum())

    @property
    def domain_error(self) -> float:
        """sqrt(sum_c D_c / sum_c W_c): 1/sr (luminance) or log units (log_luminance)."""
        return math.sqrt(self.total / float(self.cell_weight.sum()))

    @property
    def differs(self) -> bool:
        """False when the BRDFs count as equal (:data:`NO_DIFFERENCE_TOLERANCE`)."""
        total = self.total
        return total > 0.0 and total > NO_DIFFERENCE_TOLERANCE * self.scale

    def report(self, seen, top: int = 3) -> BlindSpotReport:
        """The blind-spot report of one table (or stack).

        Parameters
        ----------
        seen : array_like
            A bool mask of the domain's cell shape (:func:`seen_cells`), a table's
            ``onion_histogram`` (4D) or ``iso_histogram`` (isotropic), or a stack's per-view
            histograms (a sequence, or one array with the views first).
        top : int
            Number of ``unseen_regions`` (>= 0).

        Returns
        -------
        BlindSpotReport
        """
        mask = _as_seen(seen, self.domain)
        if isinstance(top, bool) or not isinstance(top, int | np.integer) or top < 0:
            raise InvalidInput(f"top: expected an integer >= 0, got {top!r}")
        d, w = self.cell_difference, self.cell_weight
        total = self.total
        seen_d = float(d[mask].sum())
        seen_w = float(w[mask].sum())
        seen_error = math.sqrt(seen_d / seen_w) if seen_w > 0 else None
        if self.differs:
            visible, reason = min(1.0, seen_d / total), None
            unseen = ~mask.reshape(-1)
            # a compiled sum over the unseen rows, not np.dot: a BLAS call leaves OpenBLAS's
            # threads spinning on the cores that numba's kernels of the same comparison need
            # (measured: +30 ms on the next image metrics on 2 cores); nor a copy of the
            # unseen rows first (up to 4.8 MB per report at n = 1)
            bands = _unseen_band_sum(self.band_difference, unseen) / total
            regions = _regions(bands, top)
        else:
            visible, regions = None, []
            reason = (f"the two BRDFs do not differ over the domain: sum of D = {total:.3g} <= "
                      f"{NO_DIFFERENCE_TOLERANCE:g} x {self.scale:.3g}")
        return BlindSpotReport(
            visible_fraction=visible, reason=reason, domain_error=self.domain_error,
            seen_error=seen_error, unseen_regions=regions, measure=self.measure,
            samples_per_cell=self.samples_per_axis ** (4 if self.domain == "4d" else 3),
            cell_difference=d, seen=mask, domain=self.domain,
        )


def format_percent(fraction) -> str:
    """A fraction in [0, 1] as a percentage for people: ``"31 %"``, ``"2.4 %"``,
    ``"0.00046 %"`` (two significant digits below 10 %), ``"n/a"`` for None."""
    if fraction is None:
        return "n/a"
    p = 100.0 * float(fraction)
    if p == 0.0 or p >= 10.0:
        return f"{p:.0f} %"
    return f"{p:.2g} %"


def _regions(bands: np.ndarray, top: int) -> list[dict]:
    order = np.argsort(-bands, kind="stable")
    out = []
    for b in order[:top]:
        frac = float(bands[b])
        if frac <= 0.0:
            break
        t, h = divmod(int(b), _N_HB)
        t0, t1 = THETA_BANDS_DEG[t], THETA_BANDS_DEG[t + 1]
        h0, h1 = THETA_H_BANDS_DEG[h], THETA_H_BANDS_DEG[h + 1]
        out.append({
            "description": f"max(θi, θo) {t0:g}–{t1:g}°, θh {h0:g}–{h1:g}°: "
                           f"{format_percent(frac)} of the difference",
            "theta_max_deg": [t0, t1], "theta_h_deg": [h0, h1], "fraction": frac,
        })
    return out


def domain_difference(reference, test, samples_per_axis: int = DEFAULT_SAMPLES_PER_AXIS,
                      measure: str = DEFAULT_MEASURE,
                      reference_side: DomainReference | None = None,
                      domain: str = "4d") -> DomainDifference:
    """Cell-by-cell difference of two BRDFs over the whole domain.

    Parameters
    ----------
    reference, test : BRDF, object with ``evaluate``/``evaluate_planar``, or function
        ``(theta_i, phi_i, theta_o, phi_o) -> (N, 3)`` float32 linear RGB in 1/sr.
        ``reference`` may be None when ``reference_side`` is given.
    samples_per_axis : int
        n (n^4 samples per cell); default :data:`DEFAULT_SAMPLES_PER_AXIS`.
    measure : {"luminance", "log_luminance"}
    reference_side : DomainReference, optional
        A prebuilt reference side (same n, measure and domain), reused instead of evaluating
        ``reference``.
    domain : {"4d", "isotropic"}
        The 13^4 onion cells, or the 1,183 cells of the isotropic domain (for a pair of
        isotropic BRDFs; see the module docstring).

    Returns
    -------
    DomainDifference
    """
    n = _check_n(samples_per_axis)
    measure = _check_measure(measure)
    domain = _check_domain(domain)
    if reference_side is None:
        if reference is None:
            raise InvalidInput("reference: None without a reference_side")
        reference_side = DomainReference.from_brdf(reference, n, measure, domain)
    elif (reference_side.samples_per_axis, reference_side.measure,
          reference_side.domain) != (n, measure, domain):
        raise InvalidInput(f"reference_side: built for samples_per_axis="
                         f"{reference_side.samples_per_axis}, measure="
                         f"{reference_side.measure!r}, domain={reference_side.domain!r}; "
                         f"asked for {n}, {measure!r}, {domain!r}")
    boxes = _N_BOXES[domain]
    shape = _CELL_SHAPE[domain]
    per_bin = boxes // shape[0]  # boxes per first-axis bin
    spc = n ** len(shape)
    cell_d = np.empty(boxes)
    cell_w = np.zeros(shape)
    band_d = np.empty((boxes, _N_BANDS), np.float32)
    for s, y_ref in zip(_sample_chunks(n, domain), reference_side.values, strict=True):
        f = np.ascontiguousarray(_planar(test, s, "test"))
        first = s.beta_i_bins[0] * per_bin
        m = len(s.beta_i_bins) * per_bin
        _difference_kernel(f, REC709_LUMA, measure == "log_luminance",
                           np.float32(LOG_EPSILON), y_ref, s.weight, s.band, spc,
                           cell_d[first:first + m], band_d[first:first + m])
        cell_w += s.cell_weight
    if not np.isfinite(cell_d).all():
        raise InvalidInput("test: the BRDF returned non-finite values")
    cell_d = cell_d.reshape(shape)
    if domain == "isotropic":
        cell_d, cell_w = _fold(cell_d), _fold(cell_w)
        band_d = _fold(band_d.reshape(shape + (_N_BANDS,))).reshape(boxes, _N_BANDS)
    return DomainDifference(n, measure, cell_d, cell_w, band_d, reference_side.scale, domain)


def _fold(boxes: np.ndarray) -> np.ndarray:
    """Fold unfolded isotropic boxes ``[theta_i, theta_o, dphi, ...]`` by reciprocity into
    ``[theta_lo, theta_hi, dphi, ...]``: the box and its mirror summed where lo < hi, the box
    itself on the diagonal, zero where lo > hi."""
    m = boxes.shape[0]
    lo, hi = np.triu_indices(m, 1)
    out = np.zeros_like(boxes)
    out[lo, hi] = boxes[lo, hi] + boxes[hi, lo]
    k = np.arange(m)
    out[k, k] = boxes[k, k]
    return out


# ------------------------------------------------------------------------- reports
@dataclass(frozen=True, eq=False)
class BlindSpotReport:
    """How much of the difference of two BRDFs one table (or stack) can see.

    Attributes
    ----------
    visible_fraction : float or None
        sum over seen cells of D_c / sum_c D_c, in [0, 1]; None when the BRDFs do not differ.
    reason : str or None
        Why ``visible_fraction`` is None; None otherwise.
    domain_error : float
        sqrt(sum_c D_c / sum_c W_c): the renderer-free BRDF distance (1/sr for luminance, log
        units for log_luminance).
    seen_error : float or None
        The same over the seen cells only; None when the table sees no cell.
    unseen_regions : list of dict
        The largest unseen contributions: ``{"description", "theta_max_deg": [lo, hi],
        "theta_h_deg": [lo, hi], "fraction"}`` with ``fraction`` of the total difference
        sum_c D_c, largest first (bands :data:`THETA_BANDS_DEG` of max(theta_i, theta_o) and
        :data:`THETA_H_BANDS_DEG` of theta_h: angles that a rotation about the normal keeps,
        so the words are the same on both domains).
    measure : str
    samples_per_cell : int
        n^4 (4D) or n^3 per unfolded box (isotropic).
    cell_difference : ndarray of shape (13, 13, 13, 13) or (13, 13, 13), float64
        D_c, ``[beta_i, alpha_i, beta_o, alpha_o]`` (4D) or ``[theta_lo, theta_hi, dphi]``
        (isotropic).
    seen : ndarray of the same shape, bool
    domain : {"4d", "isotropic"}
        Which cells the report counts (see the module docstring).
    """

    visible_fraction: float | None
    reason: str | None
    domain_error: float
    seen_error: float | None
    unseen_regions: list = field(default_factory=list)
    measure: str = DEFAULT_MEASURE
    samples_per_cell: int = DEFAULT_SAMPLES_PER_AXIS**4
    cell_difference: np.ndarray | None = None
    seen: np.ndarray | None = None
    domain: str = "4d"

    def to_json(self) -> dict:
        """JSON-serialisable summary: ``visible_fraction, domain_error, seen_error,
        unseen_regions, measure, samples_per_cell, domain`` (+ ``reason`` when
        visible_fraction is None)."""
        out = {
            "visible_fraction": self.visible_fraction,
            "domain_error": float(self.domain_error),
            "seen_error": None if self.seen_error is None else float(self.seen_error),
            "unseen_regions": [dict(r) for r in self.unseen_regions],
            "measure": self.measure,
            "samples_per_cell": int(self.samples_per_cell),
            "domain": self.domain,
        }
        if self.visible_fraction is None:
            out["reason"] = self.reason
        return out


def blind_spot(reference, test, seen, samples_per_axis: int = DEFAULT_SAMPLES_PER_AXIS,
               measure: str = DEFAULT_MEASURE, top: int = 3,
               reference_side: DomainReference | None = None,
               domain: str = "4d") -> BlindSpotReport:
    """Blind-spot report of one table: :func:`domain_difference` then
    :meth:`DomainDifference.report`.

    Parameters
    ----------
    reference, test : BRDF, object with ``evaluate``, or function
        See :func:`domain_difference`.
    seen : array_like
        A bool mask of the domain's cells, a table's ``onion_histogram`` (4D) or
        ``iso_histogram`` (isotropic), or a stack's per-view histograms (their union is used).
    samples_per_axis, measure, reference_side, domain
        See :func:`domain_difference`.
    top : int
        Number of ``unseen_regions``.

    Returns
    -------
    BlindSpotReport

    Notes
    -----
    For several surfaces, compute :func:`domain_difference` once and call its
    :meth:`~DomainDifference.report` per surface: the difference does not depend on the table.
    """
    mask = _as_seen(seen, _check_domain(domain))  # check it before the expensive part
    diff = domain_difference(reference, test, samples_per_axis, measure, reference_side,
                             domain)
    return diff.report(mask, top)


def domain_error(reference, test, samples_per_axis: int = DEFAULT_SAMPLES_PER_AXIS,
                 measure: str = DEFAULT_MEASURE,
                 reference_side: DomainReference | None = None, domain: str = "4d") -> float:
    """The renderer-free BRDF distance sqrt(sum_c D_c / sum_c W_c) on its own.

    Parameters
    ----------
    reference, test, samples_per_axis, measure, reference_side, domain
        See :func:`domain_difference`.

    Returns
    -------
    float
        1/sr (luminance) or log units (log_luminance).  For two Lambertian BRDFs of albedo
        rho, rho' it is ``|Y(rho) - Y(rho')| / pi`` exactly.
    """
    return domain_difference(reference, test, samples_per_axis, measure,
                             reference_side, domain).domain_error


# --------------------------------------------------------------------------- image
def blindspot_image(report: BlindSpotReport, decades: float = 4.0) -> np.ndarray:
    """The seen and unseen difference on the unfolded cell layout, as an RGB image.

    4D: the layout of :func:`brdfdiff.precompute.plot.unfold_onion` (HFM16 Fig. 10): 13 x 13
    blocks (alpha_i rows, beta_i columns), each 13 x 13 (alpha_o rows, beta_o columns); row 0
    is alpha = -90 degrees (draw with ``origin="lower"`` to match ``plot_table``).  Isotropic:
    :func:`brdfdiff.precompute.plot.unfold_iso`, 13 rows (theta_lo) by 13 blocks of |delta phi|
    of 13 columns (theta_hi).  Brightness is ``log10 D_c`` over ``decades`` decades below the
    largest D_c; seen cells are blue, unseen cells orange, cells without difference black.

    Parameters
    ----------
    report : BlindSpotReport
    decades : float
        Dynamic range of the log scale (> 0).

    Returns
    -------
    ndarray of shape (169, 169, 3) (4D) or (13, 169, 3) (isotropic), uint8
    """
    if not decades > 0:
        raise InvalidInput(f"decades: expected > 0, got {decades!r}")
    unfold = unfold_onion if report.domain == "4d" else unfold_iso
    d = unfold(np.asarray(report.cell_difference, float))
    seen = unfold(np.asarray(report.seen, bool))
    v = np.zeros_like(d)
    top = d.max() if d.size else 0.0
    if top > 0:
        pos = d > 0
        v[pos] = np.clip(1.0 + np.log10(d[pos] / top) / decades, 0.0, 1.0)
        v[pos] = np.maximum(v[pos], 0.08)  # any difference stays visible
    seen_rgb = np.array([0.25, 0.6, 1.0])
    unseen_rgb = np.array([1.0, 0.55, 0.1])
    rgb = np.where(seen[..., None], seen_rgb, unseen_rgb) * v[..., None]
    return quantize_uint8(rgb)
