"""The allocator thresholds: image-sized buffers are reused, not faulted in on every call."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="mallopt thresholds are glibc's")

# a fresh process: allocate, fill and free three image buffers (7.4 MB each) 20 times, as a
# compare's metrics do; count the minor page faults
_CHILD = r"""
import json, resource, sys
import numpy as np
from brdfdiff.infra.allocator import tune_allocator
tuned = tune_allocator()
def step():
    bufs = [np.ones((480, 640, 3)) for _ in range(3)]  # above the default mmap threshold
    for b in bufs:
        b += 1.0
step()  # the first one faults in any case
f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(20):
    step()
print(json.dumps({"tuned": tuned,
                  "faults": resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0}))
"""


def _run(env_tune: str | None) -> dict:
    env = dict(os.environ)
    env.pop("BRDFDIFF_MALLOC_TUNE", None)
    if env_tune is not None:
        env["BRDFDIFF_MALLOC_TUNE"] = env_tune
    out = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout)


def _is_glibc() -> bool:
    import platform

    return platform.libc_ver()[0] == "glibc"


@pytest.mark.skipif(not _is_glibc(), reason="glibc only")
def test_tuned_buffers_are_reused_without_page_faults():
    tuned = _run(None)
    assert tuned["tuned"] is True
    # 20 x 3 x 7.4 MB = 108,000 pages if each buffer were mapped afresh; reused, almost none
    assert tuned["faults"] < 200, tuned


@pytest.mark.skipif(not _is_glibc(), reason="glibc only")
def test_opt_out_keeps_glibc_defaults():
    untuned = _run("0")
    assert untuned["tuned"] is False
    # glibc's adaptive defaults still give the freed heap top back each time (its trim
    # threshold is twice the largest freed block): tens of thousands of faults, which is what
    # the tuning removes, so the test above could fail
    assert untuned["faults"] > 20000, untuned


def test_idempotent_in_this_process():
    from brdfdiff.infra.allocator import tune_allocator

    first = tune_allocator()
    assert tune_allocator() is first
