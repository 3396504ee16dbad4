"""Prebuilt kernels: the manifest, its signatures, the build (brdfdiff.precompute.prebuild).

The installed wheel's use of them (nothing compiled into the user cache) is tested in
tests/test_packaging.py.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from numba.core import types

from brdfdiff.infra.kernels import MANIFEST, load_manifest, parse_signature
from brdfdiff.precompute.prebuild import _partition, build


@pytest.mark.parametrize("sig", [
    (types.Array(types.float32, 2, "C"), types.int64),
    (types.Array(types.float32, 1, "C", readonly=True), types.boolean, types.float32),
    (types.Array(types.int16, 3, "A"), types.UniTuple(types.float64, 8)),
    (types.literal(3), types.literal(True), types.uint8),
])
def test_signatures_parse_back_from_their_repr(sig):
    assert parse_signature(repr(sig)) == sig


def test_manifest_entries_are_dispatchers_of_brdfdiff_with_parsable_signatures():
    import importlib

    from numba.core.dispatcher import Dispatcher

    entries = load_manifest()
    assert len(entries) > 50
    for e in entries:
        disp = getattr(importlib.import_module(e["module"]), e["name"])
        assert isinstance(disp, Dispatcher), e
        assert disp.py_func.__module__ == e["module"]
        assert e["signatures"] and all(parse_signature(s) for s in e["signatures"])


def test_partition_balances_recorded_compile_time():
    entries = [{"name": str(k), "seconds": s} for k, s in enumerate([8, 7, 3, 3, 2, 1, 1])]
    parts = _partition(entries, 2)
    loads = sorted(sum(e["seconds"] for e in p) for p in parts)
    assert loads == [12.0, 13.0]
    assert sorted(e["name"] for p in parts for e in p) == sorted(e["name"] for e in entries)
    assert len(_partition(entries[:1], 4)) == 1


COVERAGE = r"""
import json, numpy as np
import brdfdiff
from brdfdiff.precompute import prebuild
from brdfdiff.warmup import warm_kernels
from brdfdiff.infra import kernels
kernels._ensured.update(kernels.KERNEL_GROUPS)  # what the paths call, not the manifest
warm_kernels()
def user(ti, pi, to, po):
    return (np.ones((len(ti), 3)) * 0.1).astype(np.float32)
brdfdiff.compare({"model": "ggx", "params": {"alpha_x": 0.2}}, user, surfaces=["waves-iso"],
                 resolution=(64, 48))
listed = {(e["module"], e["name"], s) for e in kernels.load_manifest()
          for s in e["signatures"]}
used = {(m, n, repr(tuple(s))) for m, n, d in prebuild._dispatchers() for s in d.signatures}
print(json.dumps(sorted(used - listed)))
"""


def test_manifest_lists_every_kernel_the_comparison_paths_compile(tmp_path):
    """A kernel (or signature) added without ``prebuild record`` would compile on a user's
    first compare again: the warm-up's paths and a user BRDF find all theirs listed."""
    env = dict(os.environ, BRDFDIFF_CACHE_DIR=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", COVERAGE], env=env, capture_output=True,
                         text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    missing = json.loads(out.stdout.strip().splitlines()[-1])
    assert missing == [], f"run python -m brdfdiff.precompute.prebuild record: {missing}"


def test_build_compiles_a_manifest_into_the_prebuilt_layout(tmp_path):
    manifest = tmp_path / "manifest.json"
    small = [e for e in load_manifest(MANIFEST)
             if e["module"] in ("brdfdiff.shading", "brdfdiff.precompute.frames")]
    assert small
    manifest.write_text(json.dumps({"kernels": small}))
    target = tmp_path / "_kernels"
    env = dict(os.environ, BRDFDIFF_CACHE_DIR=str(tmp_path / "cache"))
    info = build(target, jobs=2, manifest=manifest, env=env)
    assert info["kernels"] == len(small)
    assert info["signatures"] == sum(len(e["signatures"]) for e in small)
    assert info["compiled_in_check"] == 0  # the workers left nothing for the check to do
    on_disk = json.loads((target / "BUILD.json").read_text())
    assert on_disk == info
    from brdfdiff.infra.kernel_cache import target_description

    assert {k: on_disk[k] for k in target_description()} == target_description()
    # one folder per package, whatever the path the package is installed at
    indexes = sorted(str(p.relative_to(target)) for p in target.rglob("*.nbi"))
    assert len(indexes) == len(small), indexes
    assert {i.split("/")[0] for i in indexes} == {"brdfdiff", "brdfdiff.precompute"}
    assert not (tmp_path / "cache").exists() or not list((tmp_path / "cache").rglob("*.nbc"))
