"""The blind-spot domain: its cells, their quadrature, and which cells a table sees.

The difference of two BRDFs (:mod:`brdfdiff.blindspot.difference`) is integrated cell by cell
over the whole (incident, outgoing) domain, on one of two partitions (:data:`DOMAINS`); this
module holds the cells, the stratified samples that integrate them and the seen-cell masks of a
table's histograms.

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
pi^2 over the domain.  D is the same integral (:mod:`brdfdiff.blindspot.measure`), evaluated
at ``phi_i = 0, phi_o = delta phi`` (any rotation gives the same value for an isotropic
BRDF).  A folded cell with lo < hi is the union of the two boxes (theta_i in lo, theta_o in
hi) and the mirror one, both integrated, so a BRDF that is not reciprocal is still measured
exactly; a cell is seen when ``iso_histogram > 0`` (a stack: any view).  ``domain_error`` is
the same integral on either domain; ``visible_fraction``, ``seen_error`` and
``unseen_regions`` count the seen cells of the pair's domain.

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

import functools
from dataclasses import dataclass

import numpy as np

from brdfdiff.errors import InvalidInput
from brdfdiff.precompute.coverage import N_ISO_BINS, N_NODES
from brdfdiff.precompute.frames import half_diff_angles
from brdfdiff.validation import check_choice, check_samples

__all__ = [
    "DEFAULT_SAMPLES_PER_AXIS",
    "DOMAINS",
    "THETA_BANDS_DEG",
    "THETA_H_BANDS_DEG",
    "CELL_SHAPE",
    "N_BOXES",
    "N_THETA_H_BANDS",
    "N_BANDS",
    "DOMAIN_CELLS",
    "DOMAIN_SEEN",
    "DomainSamples",
    "domain_samples",
    "sample_chunks",
    "clear_cache",
    "seen_cells",
    "as_seen",
    "table_histograms",
    "fold_reciprocal",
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

#: How each domain's cells are defined (the ``cells`` of a comparison's
#: ``reproducibility["blind_spot"]``).
DOMAIN_CELLS = {
    "4d": "13^4 onion-slice cells of coverage_4d (tables/FORMAT.md)",
    "isotropic": "1,183 cells [theta_lo, theta_hi, dphi] of coverage_iso (tables/FORMAT.md)"}
#: How a table sees each domain's cells (the ``seen`` of ``reproducibility["blind_spot"]``).
DOMAIN_SEEN = {"4d": "onion_histogram > 0 (a stack: any view)",
               "isotropic": "iso_histogram > 0 (a stack: any view)"}

#: Band edges (degrees) of max(theta_i, theta_o) for ``unseen_regions``.
THETA_BANDS_DEG = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0)
#: Band edges (degrees) of theta_h (half vector to normal) for ``unseen_regions``; finer near 0
#: where specular lobes live.
THETA_H_BANDS_DEG = (0.0, 5.0, 10.0, 20.0, 30.0, 45.0, 60.0, 90.0)

_N_CELLS = N_NODES**4
#: Cell shapes (folded for the isotropic domain) and the shape of the unfolded boxes the
#: quadrature integrates (the isotropic boxes (theta_i, theta_o, delta phi) before folding).
CELL_SHAPE = {"4d": (N_NODES,) * 4, "isotropic": (N_ISO_BINS,) * 3}
N_BOXES = {"4d": _N_CELLS, "isotropic": N_ISO_BINS**3}
#: Number of theta_h bands, and of ``unseen_regions`` bands (theta_max band x theta_h band).
N_THETA_H_BANDS = len(THETA_H_BANDS_DEG) - 1
N_BANDS = (len(THETA_BANDS_DEG) - 1) * N_THETA_H_BANDS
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
                                 side="right") - 1, 0, N_THETA_H_BANDS - 1)
    return tb * N_THETA_H_BANDS + hb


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
        memory: :func:`brdfdiff.blindspot.difference.domain_difference` evaluates it in
        chunks.
    domain : {"4d", "isotropic"}

    Returns
    -------
    DomainSamples
        The same (read-only) object on every call with the same n and domain.
    """
    n = check_samples("samples_per_axis", samples_per_axis)
    domain = check_choice("domain", domain, DOMAINS)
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


def sample_chunks(n: int, domain: str = "4d"):
    """The samples of n: one cached object for small n, else one chunk per first-axis bin."""
    if n <= _max_cached(domain):
        yield domain_samples(n, domain)
    elif domain == "4d":
        for bi in range(N_NODES):
            yield _build_samples(n, [bi])
    else:
        for bi in range(N_ISO_BINS):
            yield _build_iso_samples(n, [bi])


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
    domain = check_choice("domain", domain, DOMAINS)
    what = "onion_histogram" if domain == "4d" else "iso_histogram"
    if isinstance(histogram, list | tuple):
        if not histogram:
            raise InvalidInput(f"{what}: an empty list of views")
        hist = np.stack([np.asarray(h) for h in histogram])
    else:
        hist = np.asarray(histogram)
    cell = CELL_SHAPE[domain]
    if hist.shape == cell:
        return hist > 0
    if hist.ndim == len(cell) + 1 and hist.shape[1:] == cell:
        return (hist > 0).any(axis=0)
    raise InvalidInput(f"{what}: expected shape {cell} or (K, *{cell}), got {hist.shape}")


def as_seen(seen, domain: str = "4d") -> np.ndarray:
    """A bool mask of the domain's cell shape from a mask, a histogram or a list of per-view
    histograms."""
    arr = None if isinstance(seen, list | tuple) else np.asarray(seen)
    if arr is not None and arr.dtype == bool:
        if arr.shape != CELL_SHAPE[domain]:
            raise InvalidInput(f"seen: expected a mask of shape {CELL_SHAPE[domain]} "
                             f"({domain} domain), got {arr.shape}")
        return arr
    return seen_cells(seen, domain)


def table_histograms(table, domain: str = "4d"):
    """The histogram(s) that say which cells of ``domain`` a table (or each view of a stack)
    sees: ``onion_histogram`` (4D) or ``iso_histogram`` (isotropic).

    Parameters
    ----------
    table : LoadedTable or StackTable
        A direction table (its ``data``), or a stack (its ``views``, each with ``data``).
    domain : {"4d", "isotropic"}

    Returns
    -------
    ndarray or list of ndarray
        The table's histogram, or one per view of a stack (for :func:`seen_cells`).
    """
    key = "onion_histogram" if domain == "4d" else "iso_histogram"
    views = getattr(table, "views", None)
    if views:
        return [v.data[key] for v in views]
    return table.data[key]


def fold_reciprocal(boxes: np.ndarray) -> np.ndarray:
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
