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
           "ROTATION_TURNS", "ROTATION_RTOL", "ROTATION_SCALE_PERCENTILE", "ROTATION_EPS_FACTOR",
           "ROTATION_CLOSE_FACTOR", "TABLE_RTOL"]

#: Direction pairs of the rotation test.
ROTATION_SAMPLES = 2048
#: Joint rotations about the normal tried per pair (random angles in [0, 2 pi)).
ROTATION_TURNS = 4
#: Tolerance of the rotation test on the change relative to the BRDF's own scale (see
#: :func:`rotation_test`).
ROTATION_RTOL = 1e-3
#: Percentile of |f| over the probe samples (per channel) that is the BRDF's scale.
ROTATION_SCALE_PERCENTILE = 99.0
#: The rounding floor of the tolerance: this many machine epsilons of the output dtype
#: (never less than float32's, the dtype of the angles the test passes).
ROTATION_EPS_FACTOR = 32.0
#: A decision is reported as close when the change is within this factor of the tolerance.
ROTATION_CLOSE_FACTOR = 3.0
#: Relative tolerance of :func:`table_is_isotropic` (against the table's largest value).
TABLE_RTOL = 1e-6


class RotationTest:
    """Outcome of :func:`rotation_test`.

    Attributes
    ----------
    isotropic : bool
        ``worst <= tolerance``.
    worst : float
        Largest change seen, ``|f(turned) - f| / max(|f|, |f(turned)|, scale)`` (dimensionless).
    samples, turns : int
        Pairs and rotations evaluated.
    tolerance : float
        ``rtol + ROTATION_EPS_FACTOR * eps(dtype)``.
    close : bool
        ``tolerance / 3 <= worst <= 3 tolerance``: the decision was close.
    scale : tuple of 3 float
        The BRDF's scale per channel (1/sr): the 99th percentile of ``|f|`` over the probe
        samples (their maximum where that is 0).
    dtype : str
        The output dtype whose rounding the tolerance allows for (``"float32"`` at least).
    """

    def __init__(self, isotropic: bool, worst: float, samples: int, turns: int,
                 tolerance: float = ROTATION_RTOL, scale=(), dtype: str = "float32"):
        self.isotropic = isotropic
        self.worst = worst
        self.samples = samples
        self.turns = turns
        self.tolerance = tolerance
        self.scale = tuple(float(v) for v in scale)
        self.dtype = dtype
        self.close = bool(tolerance / ROTATION_CLOSE_FACTOR <= worst
                          <= tolerance * ROTATION_CLOSE_FACTOR)

    def record(self) -> dict:
        """The JSON record of the test: ``{"change", "tolerance", "close", "samples",
        "turns", "scale", "dtype"}`` (``close`` True means the decision could go either way
        within a factor of 3; ``note`` then says so in words)."""
        out = {"change": float(self.worst), "tolerance": float(self.tolerance),
               "close": self.close, "samples": self.samples, "turns": self.turns,
               "scale": list(self.scale), "dtype": self.dtype}
        if self.close:
            out["note"] = (f"close decision: the change under rotation, {self.worst:.3g}, is "
                           f"within a factor of {ROTATION_CLOSE_FACTOR:g} of the tolerance "
                           f"{self.tolerance:.3g}")
        return out

    def __repr__(self) -> str:  # pragma: no cover - debugging aid
        return (f"RotationTest(isotropic={self.isotropic}, worst={self.worst:.3g}, "
                f"tolerance={self.tolerance:.3g}, close={self.close})")


def rotation_test(evaluate, samples: int = ROTATION_SAMPLES, turns: int = ROTATION_TURNS,
                  rtol: float = ROTATION_RTOL, seed: int = 0, dtype=None) -> RotationTest:
    """Whether ``evaluate`` is invariant under joint rotations about the normal.

    Draws ``samples`` direction pairs (theta uniform in [0, 89] degrees, phi uniform in
    [0, 2 pi)), evaluates them and the same pairs turned by ``turns`` random angles, and
    compares channel by channel, judging each change against the BRDF's own scale: with
    ``S_c`` the 99th percentile of ``|f_c|`` over the probe samples (its maximum where that is
    0), the change is

    ``max |f_c(turned) - f_c| / max(|f_c|, |f_c(turned)|, S_c)``

    (relative to the value where it is above the scale, relative to the scale below it), and
    the BRDF is isotropic when it is at most ``rtol + 32 eps`` (``eps`` the machine epsilon of
    the output dtype, at least float32's: 1.19e-7; float16: 9.77e-4), so 1.004e-3 for float32
    and float64 output, 3.2e-2 for float16.  A float32 or float16 network that is isotropic by
    construction (its inputs drop phi_h) still changes under a turn by the rounding of its
    inputs and arithmetic: most where its values are small (judged against the scale here,
    not against themselves) and near the pole, where phi_d of float32 directions is
    ill-conditioned (the probe set's smallest theta_h, 0.010 rad, moves phi_d by about 1e-5
    rad): measured up to 1.0e-4 for float32 MLPs and 7.1e-3 for float16 ones (40 random
    networks each, plain and 8-bit quantized weights), so they pass.  A change below about
    1e-3 of the BRDF's typical bright value is not seen.

    Smallest anisotropy detected (measured by bisection; the change is about 4.6 ``delta``):
    a GGX with ``alpha_y = (1 + delta) alpha_x`` is found anisotropic from ``delta`` =
    2.2e-4 (alpha_x 0.2 and 0.5; 2.9e-4 at 0.05, 3.1e-4 at 0.02);
    ``alpha_y = 1.05 alpha_x`` changes the values by 0.20, 200 times the tolerance.  For
    float16 output the threshold is about 32 times coarser (``delta`` about 7e-3).

    Parameters
    ----------
    evaluate : callable
        ``evaluate(theta_i, phi_i, theta_o, phi_o) -> (N, 3)``, angles float32 (N,) radians.
    samples, turns : int
    rtol : float
        Tolerance of the change (dimensionless, relative to the larger of the value and the
        scale).
    seed : int
        The samples are reproducible.
    dtype : numpy dtype, optional
        The dtype the BRDF computes in (its rounding sets the floor of the tolerance);
        default the dtype ``evaluate`` returns (float32 at least).

    Returns
    -------
    RotationTest
        ``worst``, ``tolerance`` and ``close`` (within a factor of 3) say how clear it was.
    """
    rng = np.random.default_rng(seed)
    ti, to = (rng.uniform(0.0, np.radians(89.0), samples).astype(np.float32) for _ in range(2))
    pi_, po = (rng.uniform(0.0, 2 * np.pi, samples).astype(np.float32) for _ in range(2))
    raw = np.asarray(evaluate(ti, pi_, to, po))
    if dtype is None:
        dtype = raw.dtype if raw.dtype.kind == "f" else np.float32
    eps = max(float(np.finfo(dtype).eps), float(np.finfo(np.float32).eps))
    dtype_name = np.dtype(dtype).name if np.finfo(dtype).eps > np.finfo(np.float32).eps \
        else "float32"
    tolerance = rtol + ROTATION_EPS_FACTOR * eps
    base = np.abs(raw.astype(np.float64).reshape(samples, -1))
    scale = np.percentile(base, ROTATION_SCALE_PERCENTILE, axis=0)
    scale = np.where(scale > 0, scale, base.max(axis=0))
    floor = np.maximum(scale, 1e-30)  # a channel that is 0 everywhere changes by 0
    base = raw.astype(np.float64).reshape(samples, -1)
    worst = 0.0
    for s in rng.uniform(0.0, 2 * np.pi, turns):
        turned = np.asarray(evaluate(ti, ((pi_ + s) % (2 * np.pi)).astype(np.float32), to,
                                     ((po + s) % (2 * np.pi)).astype(np.float32)),
                            np.float64).reshape(samples, -1)
        rel = np.abs(turned - base) / np.maximum(np.maximum(np.abs(base), np.abs(turned)),
                                                 floor)
        worst = max(worst, float(rel.max()))
    return RotationTest(worst <= tolerance, worst, samples, turns, tolerance, scale,
                        dtype_name)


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
