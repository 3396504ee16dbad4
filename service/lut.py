"""Lookup tables of the colour kernels: the sRGB decode curve and the cube root on [0, 1].

One home for the tables that :mod:`brdfdiff.display` (sRGB encoding, ``L^(1/2.4)`` from the
cube root) and :mod:`brdfdiff.metrics.color` (sRGB decoding and CIELAB's ``f(t)``) read as
global constants inside their compiled loops: LLVM then knows the gathers cannot alias the
output arrays and vectorises the loops.

* :data:`SRGB_DECODE_LUT`: IEC 61966-2-1 decode, ``v / 12.92`` for ``v <= 0.04045`` else
  ``((v + 0.055) / 1.055)^2.4``, at ``LUT_N + 1`` nodes (linear interpolation error < 3e-8).
* :data:`CBRT_LUT`: ``t^(1/3)`` at the same nodes, the start of one Newton step
  (:func:`cbrt_unit`, final relative error < 1e-7).
"""

from __future__ import annotations

import numpy as np

from brdfdiff.infra.kernel_cache import kernel

__all__ = ["LUT_N", "SRGB_DECODE_LUT", "CBRT_LUT", "srgb_decode_unit", "cbrt_unit"]

#: Intervals of each table on [0, 1] (the tables have LUT_N + 1 float32 nodes).
LUT_N = 4096

_NODES = np.linspace(0.0, 1.0, LUT_N + 1)
#: sRGB decode at the nodes, float32.
SRGB_DECODE_LUT = np.where(_NODES <= 0.04045, _NODES / 12.92,
                           ((_NODES + 0.055) / 1.055) ** 2.4).astype(np.float32)
#: Cube root at the nodes, float32.
CBRT_LUT = np.cbrt(_NODES).astype(np.float32)
del _NODES


@kernel(inline="always", fastmath=True)
def srgb_decode_unit(v):
    """Linear value of one sRGB-encoded float32 ``v`` (clipped to [0, 1]), by linear
    interpolation of :data:`SRGB_DECODE_LUT`."""
    x = min(max(v, np.float32(0.0)), np.float32(1.0)) * np.float32(LUT_N)
    i = min(int(x), LUT_N - 1)
    f = x - np.float32(i)
    return SRGB_DECODE_LUT[i] + (SRGB_DECODE_LUT[i + 1] - SRGB_DECODE_LUT[i]) * f


@kernel(inline="always", fastmath=True, error_model="numpy")
def cbrt_unit(t):
    """``t^(1/3)`` of one float32 ``t`` in [0, 1]: :data:`CBRT_LUT` interpolated (``t``
    clipped for the lookup), then one Newton step on ``x^3 - t`` (relative error < 1e-7)."""
    u = min(max(t, np.float32(0.0)), np.float32(1.0)) * np.float32(LUT_N)
    i = min(int(u), LUT_N - 1)
    f = u - np.float32(i)
    x = CBRT_LUT[i] + (CBRT_LUT[i + 1] - CBRT_LUT[i]) * f
    return x - (x * x * x - t) / (np.float32(3.0) * x * x + np.float32(1e-30))
