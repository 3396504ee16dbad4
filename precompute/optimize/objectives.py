"""The objectives of a search: scores to maximise, of a table's direction histogram.

The 4D objectives score the (13, 13, 13, 13) onion histogram of the full domain
(:data:`N_BINS` cells); ``iso`` scores the (13, 13, 13) ``iso_histogram`` of the isotropic
domain (its 1,183 reachable cells, :data:`brdfdiff.precompute.coverage.N_ISO_CELLS`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from brdfdiff.precompute.coverage import N_ISO_CELLS, N_NODES

__all__ = ["OBJECTIVES", "ISO_OBJECTIVES", "N_BINS"]

#: Cells of the onion histogram of the 4D domain (13^4).
N_BINS = N_NODES**4


def _score_coverage(hist: np.ndarray) -> float:
    return float(np.count_nonzero(hist)) / hist.size


def _probabilities(hist: np.ndarray) -> np.ndarray:
    h = hist.astype(np.float64).ravel()
    total = h.sum()
    return h / total if total > 0 else np.full(h.size, 0.0)


def _score_variance(hist: np.ndarray) -> float:
    p = _probabilities(hist)
    return -float(np.var(p)) * p.size * p.size  # variance relative to the uniform 1/N


def _score_total_variation(hist: np.ndarray) -> float:
    p = _probabilities(hist)
    return -0.5 * float(np.abs(p - 1.0 / p.size).sum())


def _score_hellinger(hist: np.ndarray) -> float:
    p = _probabilities(hist)
    bc = float(np.sqrt(p / p.size).sum())
    return -math.sqrt(max(0.0, 1.0 - bc))


def _score_iso_coverage(hist: np.ndarray) -> float:
    # the occupied share of the 1,183 reachable cells (the (13, 13, 13) array also holds the
    # 1,014 cells with theta_lo > theta_hi, which stay empty)
    return float(np.count_nonzero(hist)) / N_ISO_CELLS


#: Objective name -> score to MAXIMISE.  ``coverage`` (alias ``4d``), ``variance``,
#: ``total-variation`` and ``hellinger`` score the (13,13,13,13) onion histogram of the full
#: 4D domain; ``iso`` scores the (13,13,13) ``iso_histogram``: coverage_iso, the occupied share
#: of the 1,183 cells of the isotropic domain (:mod:`brdfdiff.precompute.coverage`), the
#: coverage that counts for isotropic materials.
OBJECTIVES: dict[str, Callable[[np.ndarray], float]] = {
    "coverage": _score_coverage,
    "4d": _score_coverage,
    "iso": _score_iso_coverage,
    "variance": _score_variance,
    "total-variation": _score_total_variation,
    "hellinger": _score_hellinger,
}
#: The objectives scored on the isotropic domain's histogram.
ISO_OBJECTIVES = frozenset({"iso"})
