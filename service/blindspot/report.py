"""The blind-spot report of one table: what share of a BRDF difference it sees, and where the
rest lies.

:class:`BlindSpotReport` is what :meth:`brdfdiff.blindspot.difference.DomainDifference.report`
gives for one table's (or stack's) seen cells; :func:`unseen_regions` puts the largest unseen
contributions into words (bands of max(theta_i, theta_o) and theta_h, angles that a rotation
about the normal keeps, so the words are the same on both domains).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from brdfdiff.infra.kernel_cache import kernel

from .domain import DEFAULT_SAMPLES_PER_AXIS, N_THETA_H_BANDS, THETA_BANDS_DEG, THETA_H_BANDS_DEG
from .measure import DEFAULT_MEASURE

__all__ = ["BlindSpotReport", "format_percent", "unseen_regions"]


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
        Which cells the report counts (:mod:`brdfdiff.blindspot.domain`).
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




def format_percent(fraction) -> str:
    """A fraction in [0, 1] as a percentage for people: ``"31 %"``, ``"2.4 %"``,
    ``"0.00046 %"`` (two significant digits below 10 %), ``"n/a"`` for None."""
    if fraction is None:
        return "n/a"
    p = 100.0 * float(fraction)
    if p == 0.0 or p >= 10.0:
        return f"{p:.0f} %"
    return f"{p:.2g} %"


def unseen_regions(band_difference: np.ndarray, unseen: np.ndarray, total: float,
                   top: int) -> list[dict]:
    """The ``top`` largest unseen contributions, largest first.

    Parameters
    ----------
    band_difference : ndarray of shape (cells, 42), float32
        ``D_c`` split by band (the ``band_difference`` of
        :class:`brdfdiff.blindspot.difference.DomainDifference`).
    unseen : ndarray of shape (cells,), bool
        The cells the table does not see.
    total : float
        sum_c D_c (> 0).
    top : int
        Most regions returned (>= 0).

    Returns
    -------
    list of dict
        :attr:`BlindSpotReport.unseen_regions`: bands without unseen difference are left out.
    """
    # a compiled sum over the unseen rows, not np.dot: a BLAS call leaves OpenBLAS's threads
    # spinning on the cores that numba's kernels of the same comparison need (measured: +30 ms
    # on the next image metrics on 2 cores); nor a copy of the unseen rows first (up to 4.8 MB
    # per report at n = 1)
    bands = _unseen_band_sum(band_difference, unseen) / total
    order = np.argsort(-bands, kind="stable")
    out = []
    for b in order[:top]:
        frac = float(bands[b])
        if frac <= 0.0:
            break
        t, h = divmod(int(b), N_THETA_H_BANDS)
        t0, t1 = THETA_BANDS_DEG[t], THETA_BANDS_DEG[t + 1]
        h0, h1 = THETA_H_BANDS_DEG[h], THETA_H_BANDS_DEG[h + 1]
        out.append({
            "description": f"max(θi, θo) {t0:g}–{t1:g}°, θh {h0:g}–{h1:g}°: "
                           f"{format_percent(frac)} of the difference",
            "theta_max_deg": [t0, t1], "theta_h_deg": [h0, h1], "fraction": frac,
        })
    return out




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


