"""Base class, error type and shared helpers of the BRDF layer.

Conventions (used by every BRDF in :mod:`brdfdiff.brdf`)
------------------------------------------------------
* Local shading frame: ``z`` is the surface normal, ``x`` the tangent, ``y = z x x`` the bitangent.
* A direction is given by its polar angle ``theta`` (radians, from the normal) and azimuth
  ``phi = atan2(y, x)`` (radians, any value; it is used through ``cos``/``sin`` or wrapped
  into ``[0, 2 pi)``).
* ``evaluate`` returns the BRDF value ``f_r`` in 1/sr (no cosine factor) as ``(N, 3)`` float32
  linear RGB, and 0 where either direction is at or below the horizon (``theta >= pi/2``).
"""

from __future__ import annotations

import hashlib
import math

import numpy as np

from brdfdiff.errors import InvalidInput
from brdfdiff.notebook.html import brdf_label
from brdfdiff.reprs import ShortRepr, clip

from .preview import brdf_html

__all__ = ["BRDF", "BRDFError", "prepare_angles", "interleave",
           "sha256_hex", "HALF_PI"]

HALF_PI = 0.5 * math.pi


class BRDFError(InvalidInput):
    """Invalid BRDF specification or BRDF file.

    The message always names the offending file or spec field first, then says what is wrong,
    e.g. ``"lobes[1].params.alpha_x: 3.0 outside [0.001, 1]"`` or
    ``"red.binary: MERL file truncated: 1000 bytes, expected 34992012"``.
    """


class BRDF(ShortRepr):
    """Base class (protocol) of every BRDF: analytic models, lobe sums and measured tables.

    ``repr()`` is one short line: the class and the one-line label of :meth:`describe`
    (:func:`brdfdiff.notebook.html.brdf_label`: model and parameters, or format and file).

    Attributes
    ----------
    name : str
        Short human-readable name (model name or file name).
    """

    name: str = "brdf"
    #: Whether the BRDF depends on (theta_i, theta_o, |phi_i - phi_o|) only (invariant under
    #: a joint rotation of both directions about the normal): True, False, or None when
    #: unknown.  :mod:`brdfdiff.brdf.isotropy` says how each kind of BRDF decides it.
    isotropic: bool | None = None
    #: How :attr:`isotropic` was decided: ``"parameters"``, ``"lobes"``, ``"format"``,
    #: ``"metadata"``, ``"content"``, ``"declared"``, ``"rotation test"`` or ``"unknown"``.
    isotropy_basis: str = "unknown"

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # A subclass that overrides evaluate() alone (the documented protocol) must be shaded
        # through it, not through an inherited evaluate_planar() of its parent.
        if "evaluate" in cls.__dict__ and "evaluate_planar" not in cls.__dict__:
            cls.evaluate_planar = BRDF._planar_from_evaluate

    def _planar_from_evaluate(self, theta_i, phi_i, theta_o, phi_o) -> np.ndarray:
        return np.ascontiguousarray(
            np.asarray(self.evaluate(theta_i, phi_i, theta_o, phi_o), np.float32).T)

    def evaluate(self, theta_i, phi_i, theta_o, phi_o) -> np.ndarray:
        """Evaluate the BRDF for N direction pairs.

        Parameters
        ----------
        theta_i, phi_i, theta_o, phi_o : array_like, shape (N,)
            Polar angle and azimuth of the incident and outgoing directions in radians
            (float32 or float64), local frame as described in the module docstring.

        Returns
        -------
        numpy.ndarray, shape (N, 3), float32
            Linear RGB ``f_r`` in 1/sr, without the cosine factor; 0 where ``theta_i >= pi/2``
            or ``theta_o >= pi/2``; finite everywhere.

        Notes
        -----
        Subclasses implement this or :meth:`evaluate_planar` (the numba kernels write planar
        output; this default interleaves it).
        """
        planar = _native_planar(type(self))
        if planar is None:
            raise NotImplementedError(f"{type(self).__name__} implements neither evaluate "
                                      "nor evaluate_planar")
        return interleave(planar(self, theta_i, phi_i, theta_o, phi_o))

    def evaluate_planar(self, theta_i, phi_i, theta_o, phi_o) -> np.ndarray:
        """:meth:`evaluate` in planar layout: one contiguous row per channel.

        Returns
        -------
        numpy.ndarray, shape (3, N), float32
            ``evaluate(...).T`` (C-contiguous); shading reads this layout without a transpose.
        """
        if type(self).evaluate is BRDF.evaluate:
            raise NotImplementedError(f"{type(self).__name__} implements neither evaluate "
                                      "nor evaluate_planar")
        return self._planar_from_evaluate(theta_i, phi_i, theta_o, phi_o)

    def describe(self) -> dict:
        """Return a JSON-serialisable record that identifies this BRDF for reproducibility."""
        raise NotImplementedError

    def cache_key(self) -> tuple | None:
        """A hashable key equal for BRDFs that evaluate identically, or None (never cached).

        Used by the engine's reference cache
        (:class:`brdfdiff.reference_cache.ReferenceCache`), which also keys on the BRDF's
        class: two BRDFs of one class with equal keys must give identical :meth:`evaluate`
        output.  The default is None, so a BRDF class must opt in.
        """
        return None

    def __repr__(self) -> str:
        """``<ClassName label>``: the model and its parameters, the file and its format, or the
        name (when :meth:`describe` is not implemented or fails); one line of at most about
        200 characters."""
        try:
            desc = self.describe()
        except Exception:  # wholesale-ok: a repr must not raise; the name still says what it is
            desc = None
        if isinstance(desc, dict):
            label = brdf_label(desc)
        else:
            label = repr(getattr(self, "name", type(self).__name__))
        return clip(f"<{type(self).__name__} {label}>", 200)

    def _repr_html_(self) -> str:
        """Jupyter's rich display (:func:`brdfdiff.brdf.preview.brdf_html`)."""
        return brdf_html(self)


def _native_planar(cls):
    """The nearest evaluate_planar in ``cls``'s MRO that is a real implementation (not the
    base's, nor the wrapper a subclass overriding evaluate() gets), or None.  Keeps
    ``super().evaluate(...)`` of such a subclass from recursing into its own evaluate()."""
    for klass in cls.__mro__:
        fn = klass.__dict__.get("evaluate_planar")
        if fn is not None and fn is not BRDF._planar_from_evaluate and \
                fn is not BRDF.__dict__["evaluate_planar"]:
            return fn
    return None


def prepare_angles(theta_i, phi_i, theta_o, phi_o) -> tuple[np.ndarray, ...]:
    """Check and convert four angle arrays for the numba kernels.

    Parameters
    ----------
    theta_i, phi_i, theta_o, phi_o : array_like, shape (N,)
        Angles in radians.

    Returns
    -------
    tuple of 4 numpy.ndarray, shape (N,)
        C-contiguous arrays; float32 and float64 inputs keep their dtype (no copy when already
        contiguous), any other dtype is converted to float64.

    Raises
    ------
    ValueError
        If the arrays are not 1-D or their lengths differ.
    """
    arrays = []
    for name, value in (("theta_i", theta_i), ("phi_i", phi_i), ("theta_o", theta_o),
                        ("phi_o", phi_o)):
        arr = np.asarray(value)
        if arr.dtype != np.float32 and arr.dtype != np.float64:
            arr = arr.astype(np.float64)
        if arr.ndim != 1:
            raise InvalidInput(f"evaluate: {name} must be 1-D, got shape {arr.shape}")
        arrays.append(np.ascontiguousarray(arr))
    n = arrays[0].shape[0]
    if any(a.shape[0] != n for a in arrays):
        raise InvalidInput("evaluate: theta_i, phi_i, theta_o, phi_o must have equal lengths, got "
                         + ", ".join(str(a.shape[0]) for a in arrays))
    dtypes = {a.dtype for a in arrays}
    if len(dtypes) > 1:  # one dtype for all four keeps the number of compiled kernels small
        arrays = [a.astype(np.float64) for a in arrays]
    return tuple(arrays)


def sha256_hex(data: bytes) -> str:
    """Return the hexadecimal SHA-256 digest of ``data``."""
    return hashlib.sha256(data).hexdigest()


def interleave(planar: np.ndarray) -> np.ndarray:
    """Turn planar kernel output into the public layout.

    The numba kernels write one contiguous row per channel because interleaved (stride-3)
    stores stop LLVM from vectorising the loops (measured: about 10x slower).

    Parameters
    ----------
    planar : numpy.ndarray, shape (3, N), float32

    Returns
    -------
    numpy.ndarray, shape (N, 3), float32, C-contiguous
    """
    return np.ascontiguousarray(planar.T)
