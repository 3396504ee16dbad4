"""The reproducibility record names what decides a metric's last bits (brdfdiff.reproducibility)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import h5py
import llvmlite
import numba
import numpy as np
import OpenEXR

from brdfdiff.reproducibility import LAST_BITS, environment


def test_environment_names_the_software_and_the_target():
    env = environment()
    assert env["numpy"] == np.__version__ and env["numba"] == numba.__version__
    assert env["llvmlite"] == llvmlite.__version__ and env["h5py"] == h5py.__version__
    assert env["OpenEXR"] == OpenEXR.__version__
    assert env["last_bits"] == list(LAST_BITS) and set(LAST_BITS) <= set(env)
    import llvmlite.binding as llvm

    if not numba.config.CPU_NAME:
        assert env["numba_target_cpu"] == llvm.get_host_cpu_name()
        features = llvm.get_host_cpu_features()
        if env["numba_isa"] != "unknown":
            assert features[env["numba_isa"]]
    env["numpy"] = "changed"
    assert environment()["numpy"] == np.__version__  # a copy each time


def test_an_explicit_numba_target_is_recorded():
    code = "import json; from brdfdiff.reproducibility import environment; " \
           "print(json.dumps(environment()))"
    e = {**os.environ, "NUMBA_CPU_NAME": "generic"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=e, timeout=300, check=True)
    rec = json.loads(out.stdout)
    # numba then compiles for "generic" with the host's features (NUMBA_CPU_FEATURES unset)
    assert rec["numba_target_cpu"] == "generic"
    assert rec["numba_isa"] == environment()["numba_isa"]


def test_every_compare_carries_it(tmp_path):
    import brdfdiff

    r = brdfdiff.compare({"model": "lambert", "params": {"albedo": 0.3}},
                         {"model": "lambert", "params": {"albedo": 0.4}},
                         surfaces=["sphere"], resolution=(48, 36), tables=tmp_path)
    rec = r.to_json()["reproducibility"]["environment"]
    assert rec == json.loads(json.dumps(environment()))
