"""Isotropy of a BRDF: whether it depends on (theta_i, theta_o, |phi_i - phi_o|) only.

An isotropic BRDF is invariant under a joint rotation of both directions about the normal,
``f(theta_i, phi_i + s, theta_o, phi_o + s) = f(theta_i, phi_i, theta_o, phi_o)`` for every
``s``.  Every BRDF of :mod:`brdfdiff.brdf` says whether it is (``BRDF.isotropic``: True, False
or None for unknown) and how that was decided (``BRDF.isotropy_basis``):

``"parameters"``
    analytic models: Lambert, Phong and Blinn-Phong always; Ward, GGX and Beckmann when
    ``alpha_x == alpha_y``; Ashikhmin-Shirley when ``nu == nv``.
``"lobes"``
    a lobe sum: isotropic when every lobe is, anisotropic when a lobe is (the lobes are
    non-negative, so one anisotropic lobe cannot be cancelled), unknown otherwise.
``"format"``
    MERL files (the format stores (theta_h, theta_d, phi_d) only).
``"metadata"``
    RGL files (isotropic when the file has at most two phi_i nodes).
``"content"``
    tabulated files on a periodic azimuth grid (UTIA, brdfdiff grid): the table equals itself
    shifted by one azimuth step in both phi_i and phi_v (:func:`table_is_isotropic`).  So a
    file written by a filter is judged by what the filter produced: flattening to ``t = 1``
    makes a table isotropic; smoothing keeps isotropy or anisotropy (it commutes with a
    turn); resampling to a step coarser than the grid's ties the values to the absolute
    azimuth, so it leaves even an isotropic table anisotropic (only turns by its step remain).
``"declared"``, ``"rotation test"``
    user BRDFs: an explicit ``isotropic=`` (a declared True is checked by the rotation test),
    otherwise the rotation test decides (:func:`rotation_test`).

Pure numerics; no I/O.
"""

from __future__ import annotations

import numpy as np

__all__ = ["rotation_test", "RotationTest", "table_is_isotropic", "ROTATION_SAMPLES",
           "ROTATION_TURNS", "ROTATION_RTOL", "TABLE_RTOL"]

#: Direction pairs of the rotation test.
ROTATION_SAMPLES = 2048
#: Joint rotations about the normal tried per pair (random angles in [0, 2 pi)).
ROTATION_TURNS = 4
#: Relative tolerance of the rotation test: ``|f(rotated) - f| <= ROTATION_RTOL (|f| + 1e-6)``
#: (1e-6 1/sr absolute floor), per channel; float32 kernels round at about 1e-7.
ROTATION_RTOL = 1e-4
#: Relative tolerance of :func:`table_is_isotropic` (against the table's largest value).
TABLE_RTOL = 1e-6


class RotationTest:
    """Outcome of :func:`rotation_test`.

    Attributes
    ----------
    isotropic : bool
    worst : float
        Largest relative change ``|f(rotated) - f| / (|f| + 1e-6)`` seen.
    samples, turns : int
        Pairs and rotations evaluated.
    """

    def __init__(self, isotropic: bool, worst: float, samples: int, turns: int):
        self.isotropic = isotropic
        self.worst = worst
        self.samples = samples
        self.turns = turns

    def __repr__(self) -> str:  # pragma: no cover - debugging aid
        return f"RotationTest(isotropic={self.isotropic}, worst={self.worst:.3g})"


def rotation_test(evaluate, samples: int = ROTATION_SAMPLES, turns: int = ROTATION_TURNS,
                  rtol: float = ROTATION_RTOL, seed: int = 0) -> RotationTest:
    """Whether ``evaluate`` is invariant under joint rotations about the normal.

    Draws ``samples`` direction pairs (theta uniform in [0, 89] degrees, phi uniform in
    [0, 2 pi)), evaluates them and the same pairs turned by ``turns`` random angles, and
    compares channel by channel.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(theta_i, phi_i, theta_o, phi_o) -> (N, 3)``, angles float32 (N,) radians.
    samples, turns : int
    rtol : float
        ``|f(rotated) - f| <= rtol (|f| + 1e-6)`` everywhere counts as isotropic.
    seed : int
        The samples are reproducible.

    Returns
    -------
    RotationTest
    """
    rng = np.random.default_rng(seed)
    ti, to = (rng.uniform(0.0, np.radians(89.0), samples).astype(np.float32) for _ in range(2))
    pi_, po = (rng.uniform(0.0, 2 * np.pi, samples).astype(np.float32) for _ in range(2))
    base = np.asarray(evaluate(ti, pi_, to, po), np.float64)
    worst = 0.0
    for s in rng.uniform(0.0, 2 * np.pi, turns):
        turned = np.asarray(evaluate(ti, ((pi_ + s) % (2 * np.pi)).astype(np.float32), to,
                                     ((po + s) % (2 * np.pi)).astype(np.float32)), np.float64)
        rel = np.abs(turned - base) / (np.abs(base) + 1e-6)
        worst = max(worst, float(rel.max()))
    return RotationTest(worst <= rtol, worst, samples, turns)


def table_is_isotropic(values: np.ndarray, phi_axes: tuple[int, int],
                       rtol: float = TABLE_RTOL) -> bool:
    """Whether a table on periodic, equal azimuth grids is invariant under a joint shift.

    Parameters
    ----------
    values : ndarray
        The tabulated BRDF; axes ``phi_axes`` sample phi_i and phi_v on the same uniform
        periodic grid (a shift by one node is a rotation by one step).
    phi_axes : (int, int)
    rtol : float
        Tolerance relative to the largest absolute value.

    Returns
    -------
    bool
        True when ``values`` equals itself shifted by one node along both azimuth axes (so by
        every multiple of the step: the rotations the table can represent).
    """
    values = np.asarray(values, np.float64)
    shifted = np.roll(np.roll(values, 1, axis=phi_axes[0]), 1, axis=phi_axes[1])
    scale = float(np.abs(values).max()) or 1.0
    return bool(np.abs(shifted - values).max() <= rtol * scale)
