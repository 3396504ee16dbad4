"""The values of any BRDF form (a :class:`~brdfdiff.brdf.base.BRDF`, an object with
``evaluate``/``evaluate_planar``, or a plain function) as one planar array: the one place that
chooses between them, for the shading, the blind-spot integral and the previews."""

from __future__ import annotations

import numpy as np

from brdfdiff.errors import InvalidInput

__all__ = ["planar_values"]


def planar_values(brdf, theta_i, phi_i, theta_o, phi_o, label: str | None = None) -> np.ndarray:
    """The values of any BRDF form as one planar float32 array: the one place that chooses
    between ``evaluate_planar`` and ``evaluate`` (the shading and the blind-spot integral both
    call it).

    Parameters
    ----------
    brdf : BRDF, object with ``evaluate_planar`` or ``evaluate``, or a function
        ``f(theta_i, phi_i, theta_o, phi_o) -> (N, 3)``: ``evaluate_planar`` is used when
        present (``(3, N)``), else ``evaluate`` (``(N, 3)``), else the function itself.
    theta_i, phi_i, theta_o, phi_o : ndarray of shape (N,)
        Local angles, radians.
    label : str, optional
        Names the BRDF in errors (default its ``name``).

    Returns
    -------
    ndarray of shape (3, N), float32, C-contiguous
        Linear RGB in 1/sr.

    Raises
    ------
    InvalidInput
        A returned array of the wrong shape (the message names the method and both shapes).
    TypeError
        ``brdf`` is none of the three forms.
    """
    n = len(theta_i)
    label = label or getattr(brdf, "name", "brdf")
    fn = getattr(brdf, "evaluate_planar", None)
    if fn is not None:
        f = np.ascontiguousarray(fn(theta_i, phi_i, theta_o, phi_o), np.float32)
        if f.shape != (3, n):
            raise InvalidInput(f"{label}: evaluate_planar returned shape {f.shape}, expected "
                               f"(3, {n})")
        return f
    fn = getattr(brdf, "evaluate", None)
    if fn is None:
        if not callable(brdf):
            raise TypeError(f"{label}: expected a BRDF, an object with evaluate() or a "
                            f"function, got {type(brdf).__name__}")
        fn = brdf
    f = np.asarray(fn(theta_i, phi_i, theta_o, phi_o), np.float32)
    if f.shape != (n, 3):
        raise InvalidInput(f"{label}: evaluate returned shape {f.shape}, expected ({n}, 3)")
    return np.ascontiguousarray(f.T)
