"""Record outputs of brdfdiff's kernels (tables, renders, maps, metrics) to an .npz file.

``tests/service/test_kernel_outputs.py`` compares today's kernels against the file this
writes, so that a change in how kernels are built (prebuilt into the wheel, cached, compiled
lazily) or a rewrite of one kernel is caught when it changes a number by more than float32
rounding.  The file in ``tests/data/kernel_outputs.npz`` was recorded at commit 8bcaace
(numba 0.68.1), before kernels were prebuilt; rerun only when a change of output is intended::

    python bench/record_kernel_outputs.py tests/data/kernel_outputs.npz
"""

from __future__ import annotations

import sys
import tempfile

import numpy as np

#: (label, reference spec, test spec): an anisotropic analytic pair, an isotropic one, and
#: a Lambert against a GGX (the diffuse path)
PAIRS = [
    ("ggx_aniso", {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.35}},
     {"model": "ggx", "params": {"alpha_x": 0.25, "alpha_y": 0.3}}),
    ("ggx_iso", {"model": "ggx", "params": {"alpha_x": 0.2}},
     {"model": "ggx", "params": {"alpha_x": 0.3}}),
    ("lambert_ggx", {"model": "lambert", "params": {"albedo": [0.5, 0.4, 0.3]}},
     {"model": "ggx", "params": {"alpha_x": 0.4}}),
]
SURFACES = ["surface2", "waves-iso"]
RESOLUTION = (240, 180)  # MS-SSIM needs 176 pixels a side
TABLE_ARRAYS = ("theta_i", "phi_i", "theta_v", "phi_v", "mask", "light_distance")
#: images and maps are kept on every STRIDE-th row and column (the file stays small; a
#: changed kernel changes far more pixels than it skips)
STRIDE = 4


def table_digest(a: np.ndarray) -> np.ndarray:
    """sha256 of an array's dtype, shape and bytes, as a 32-byte uint8 array (tables are
    bit-identical, so their digest is what is recorded)."""
    import hashlib

    a = np.ascontiguousarray(a)
    h = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode())
    h.update(a.tobytes())
    return np.frombuffer(h.digest(), np.uint8)


def record() -> dict[str, np.ndarray]:
    """Every recorded array, keyed ``table/<surface>/<array>`` and
    ``<pair>/<surface>/{reference_linear,test_linear,map_<name>,metric_<name>}``."""
    import brdfdiff
    from brdfdiff.maps import MAP_NAMES
    from brdfdiff.metrics import METRICS
    from brdfdiff.table_store import TableStore

    out: dict[str, np.ndarray] = {}
    with tempfile.TemporaryDirectory() as d:
        store = TableStore(d)
        for s in SURFACES:
            t = store.get(s, RESOLUTION)
            for k in TABLE_ARRAYS:
                out[f"table/{s}/{k}"] = table_digest(np.asarray(t.data[k]))
        metrics = [m for m in METRICS if m != "vdp"]
        for label, ref, test in PAIRS:
            r = brdfdiff.compare(ref, test, surfaces=SURFACES, resolution=RESOLUTION,
                                 metrics=metrics, maps=list(MAP_NAMES), tables=d)
            for s, sr in r.surfaces.items():
                key = f"{label}/{s}"
                out[f"{key}/reference_linear"] = np.asarray(sr.reference_linear)[::STRIDE, ::STRIDE]
                out[f"{key}/test_linear"] = np.asarray(sr.test_linear)[::STRIDE, ::STRIDE]
                for m, v in sr.maps.items():
                    out[f"{label}/{s}/map_{m}"] = np.asarray(v)[::STRIDE, ::STRIDE]
                for m, v in sr.metrics.items():
                    out[f"{label}/{s}/metric_{m}"] = np.asarray(v, dtype=np.float64)
    return out


if __name__ == "__main__":
    target = sys.argv[1] if len(sys.argv) > 1 else "kernel_outputs.npz"
    arrays = record()
    np.savez_compressed(target, **arrays)
    print(f"{len(arrays)} arrays written to {target}")
