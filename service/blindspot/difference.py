"""The difference of two BRDFs over the whole domain, cell by cell: the blind spot's numerics.

The reference side (:class:`DomainReference`: the reference BRDF's luminance at the samples
of :mod:`brdfdiff.blindspot.domain`) is evaluated once and reused against many tests; the test
side is integrated against it by compiled kernels into a :class:`DomainDifference`
(``D_c`` per cell and per ``unseen_regions`` band, the measures of
:mod:`brdfdiff.blindspot.measure`), which gives each table's :class:`BlindSpotReport`
(:mod:`brdfdiff.blindspot.report`).  Renderer-free, no I/O.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from brdfdiff.brdf.values import planar_values
from brdfdiff.display import REC709_LUMA
from brdfdiff.errors import InvalidInput
from brdfdiff.infra.kernel_cache import kernel
from brdfdiff.validation import check_choice, check_samples

from .domain import (
    CELL_SHAPE,
    DEFAULT_SAMPLES_PER_AXIS,
    DOMAINS,
    N_BANDS,
    N_BOXES,
    DomainSamples,
    as_seen,
    fold_reciprocal,
    sample_chunks,
)
from .measure import DEFAULT_MEASURE, LOG_EPSILON, MEASURES, NO_DIFFERENCE_TOLERANCE
from .report import BlindSpotReport, unseen_regions

__all__ = ["DomainReference", "DomainDifference", "domain_difference",
           "domain_difference_trusted", "blind_spot", "domain_error"]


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
        n = check_samples("samples_per_axis", samples_per_axis)
        measure = check_choice("measure", measure, MEASURES)
        domain = check_choice("domain", domain, DOMAINS)
        values, scale = [], 0.0
        for s in sample_chunks(n, domain):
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
        :attr:`~brdfdiff.blindspot.domain.DomainSamples.band`).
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
            A bool mask of the domain's cell shape
            (:func:`~brdfdiff.blindspot.domain.seen_cells`), a table's ``onion_histogram``
            (4D) or ``iso_histogram`` (isotropic), or a stack's per-view histograms (a
            sequence, or one array with the views first).
        top : int
            Number of ``unseen_regions`` (>= 0).

        Returns
        -------
        BlindSpotReport
        """
        mask = as_seen(seen, self.domain)
        if isinstance(top, bool) or not isinstance(top, int | np.integer) or top < 0:
            raise InvalidInput(f"top: expected an integer >= 0, got {top!r}")
        d, w = self.cell_difference, self.cell_weight
        total = self.total
        seen_d = float(d[mask].sum())
        seen_w = float(w[mask].sum())
        seen_error = math.sqrt(seen_d / seen_w) if seen_w > 0 else None
        if self.differs:
            visible, reason = min(1.0, seen_d / total), None
            regions = unseen_regions(self.band_difference, ~mask.reshape(-1), total, top)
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
        n (n^4 samples per cell); default
        :data:`~brdfdiff.blindspot.domain.DEFAULT_SAMPLES_PER_AXIS`.
    measure : {"luminance", "log_luminance"}
    reference_side : DomainReference, optional
        A prebuilt reference side (same n, measure and domain), reused instead of evaluating
        ``reference``.
    domain : {"4d", "isotropic"}
        The 13^4 onion cells, or the 1,183 cells of the isotropic domain (for a pair of
        isotropic BRDFs; :mod:`brdfdiff.blindspot.domain`).

    Returns
    -------
    DomainDifference
    """
    return domain_difference_trusted(reference, test,
                                     check_samples("samples_per_axis", samples_per_axis),
                                     check_choice("measure", measure, MEASURES),
                                     reference_side, check_choice("domain", domain, DOMAINS))


def domain_difference_trusted(reference, test, n: int, measure: str,
                              reference_side: DomainReference | None,
                              domain: str) -> DomainDifference:
    """:func:`domain_difference` of a density, measure and domain already checked (a
    :class:`brdfdiff.request.CompareRequest`'s, as the engine passes them): nothing is checked
    again.  Same parameters (``n`` is ``samples_per_axis``) and result."""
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
    boxes = N_BOXES[domain]
    shape = CELL_SHAPE[domain]
    per_bin = boxes // shape[0]  # boxes per first-axis bin
    spc = n ** len(shape)
    cell_d = np.empty(boxes)
    cell_w = np.zeros(shape)
    band_d = np.empty((boxes, N_BANDS), np.float32)
    for s, y_ref in zip(sample_chunks(n, domain), reference_side.values, strict=True):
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
        cell_d, cell_w = fold_reciprocal(cell_d), fold_reciprocal(cell_w)
        band_d = fold_reciprocal(band_d.reshape(shape + (N_BANDS,))).reshape(boxes, N_BANDS)
    return DomainDifference(n, measure, cell_d, cell_w, band_d, reference_side.scale, domain)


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
    # the seen cells are checked before the expensive part
    mask = as_seen(seen, check_choice("domain", domain, DOMAINS))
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


