"""The evaluate()/describe() contract, checked on every kind of BRDF the layer produces."""

import hashlib
import json

import numpy as np
import pytest

from brdfdiff.brdf import (
    load_brdf,
    parse_material,
    tabulate_microfacet_rgl,
    write_grid,
    write_merl,
    write_utia,
)
from brdfdiff.brdf.measured.grid import default_phi_axis, default_theta_axis

SPEC = {"lobes": [{"model": "lambert", "params": {"albedo": 0.3}},
                  {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}}]}


@pytest.fixture(scope="module")
def brdfs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("contract")
    base = parse_material(SPEC)
    write_merl(tmp / "m.binary", base)
    write_utia(tmp / "u.bin", base)
    write_grid(tmp / "g.h5", base, theta_i=default_theta_axis(4), phi_i=default_phi_axis(8),
               theta_v=default_theta_axis(4), phi_v=default_phi_axis(8))
    tabulate_microfacet_rgl(tmp / "r.bsdf", base, 0.3, 0.3, n_theta_i=4, res=8, ndf_res=8)
    out = {"analytic": parse_material({"model": "ward"}), "sum": base}
    for name in ("m.binary", "u.bin", "g.h5", "r.bsdf"):
        out[name] = load_brdf(tmp / name)
        out[name].path = tmp / name
    return out


@pytest.mark.parametrize("kind", ["analytic", "sum", "m.binary", "u.bin", "g.h5", "r.bsdf"])
def test_evaluate_contract(brdfs, kind):
    brdf = brdfs[kind]
    rng = np.random.default_rng(0)
    n = 3000
    a = [rng.uniform(0, np.pi, n), rng.uniform(-10, 10, n), rng.uniform(0, np.pi, n),
         rng.uniform(-10, 10, n)]
    for dtype in (np.float64, np.float32):
        f = brdf.evaluate(*(x.astype(dtype) for x in a))
        assert f.shape == (n, 3) and f.dtype == np.float32 and f.flags.c_contiguous
        assert np.isfinite(f).all() and (f >= 0).all()
        below = (a[0].astype(dtype) >= np.pi / 2) | (a[2].astype(dtype) >= np.pi / 2)
        assert (f[below] == 0).all() and (f[~below] > 0).any()
    empty = brdf.evaluate(*(np.zeros(0) for _ in range(4)))
    assert empty.shape == (0, 3) and empty.dtype == np.float32
    rec = brdf.describe()
    json.dumps(rec)
    if hasattr(brdf, "path"):
        assert rec["type"] == "measured" and rec["file"] == brdf.path.name
        assert rec["sha256"] == hashlib.sha256(brdf.path.read_bytes()).hexdigest()
