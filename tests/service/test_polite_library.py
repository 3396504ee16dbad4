"""A library leaves its caller's process alone: importing brdfdiff and comparing change no
environment variable, no numba setting, no matplotlib backend and no heap threshold; the heap
tuning is there for whoever asks for it.  Each check runs in a fresh interpreter."""

from __future__ import annotations

import json
import os
import subprocess
import sys

PROGRAM = r"""
import json, os, sys
before = dict(os.environ)
import matplotlib
import numba
numba.set_num_threads(1)  # the caller's own choice, which must survive
state = lambda: {"threads": numba.get_num_threads(), "cache": numba.config.CACHE_DIR,
                 "backend": matplotlib.get_backend()}
first = state()
import brdfdiff
result = brdfdiff.compare(
    {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}},
    {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}},
    surfaces=["surface2"], resolution=(48, 36), maps=["flip", "ssim"], tables=sys.argv[1])
assert result.surfaces["surface2"].metrics["rmse"] > 0
from brdfdiff.infra import allocator
out = {"env_changed": sorted(k for k in set(os.environ) | set(before)
                             if os.environ.get(k) != before.get(k)),
       "before": first, "after": state(), "tuned": allocator.is_tuned()}
allocator.tune_allocator()  # the opt-in
out["tuned_on_request"] = allocator.is_tuned()
print(json.dumps(out))
"""


def _run(code, env, *args):
    r = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True,
                       text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip().splitlines()[-1]


def test_import_and_compare_change_nothing(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "BRDFDIFF_MALLOC_TUNE"}
    # the kernels of this test session's cache, a choice of the caller's that must be kept
    env.setdefault("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    out = json.loads(_run(PROGRAM, env, tmp_path / "tables"))
    assert out["env_changed"] == []
    assert out["after"] == out["before"]
    assert out["after"]["threads"] == 1
    assert out["tuned"] is False and out["tuned_on_request"] is True


def test_import_sets_no_numba_cache_directory():
    """Without NUMBA_CACHE_DIR the import leaves numba's default alone (the brdfdiff command
    sets its own; a library caller keeps numba's choice)."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    code = ("import os, numba, brdfdiff, brdfdiff.api, brdfdiff.engine; "
            "print(repr((os.environ.get('NUMBA_CACHE_DIR'), numba.config.CACHE_DIR)))")
    assert _run(code, env) == repr((None, ""))


def test_brdfdiffs_kernels_cache_in_its_directory_and_nobody_elses(tmp_path):
    """Without NUMBA_CACHE_DIR, brdfdiff's kernels (and only those) use its user cache
    directory: no environment variable, no numba setting, nothing beside the sources; another
    numba function of the same process keeps numba's own cache locators."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["BRDFDIFF_CACHE_DIR"] = str(tmp_path / "cache")
    code = ("import os, numba\n"
            "from brdfdiff import display\n"
            "from brdfdiff.blindspot import difference\n"
            "@numba.njit(cache=True)\n"
            "def theirs(x):\n    return x\n"
            "print(repr((os.environ.get('NUMBA_CACHE_DIR'), numba.config.CACHE_DIR, "
            "display._luma._cache._cache_path, difference._difference_kernel._cache._cache_path, "
            "type(theirs._cache).__name__)))")
    script = tmp_path / "theirs.py"  # numba caches functions of source files only
    script.write_text(code)
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    unset, config, ours, also_ours, theirs = eval(r.stdout.strip())  # noqa: S307 - our repr
    assert unset is None and config == ""
    root = str(tmp_path / "cache" / "numba")
    assert ours.startswith(root) and also_ours.startswith(root)
    assert theirs == "FunctionCache"  # numba's own class, its own locators


def test_every_kernel_module_uses_brdfdiffs_cache():
    """Each module that defines kernels (``@kernel``) hands them brdfdiff's cache (a kernel
    made otherwise would write beside the installed sources)."""
    import importlib
    from pathlib import Path

    from numba.core.dispatcher import Dispatcher

    from brdfdiff.infra.kernel_cache import _cache_class

    repo = Path(__file__).resolve().parents[2]
    modules = []
    for folder, package in (("service", "brdfdiff"), ("precompute", "brdfdiff.precompute")):
        for path in (repo / folder).rglob("*.py"):
            text = path.read_text()
            if "@kernel" in text and path.name != "kernel_cache.py":  # kernel_cache.kernel
                rel = path.relative_to(repo / folder).with_suffix("")
                modules.append(".".join([package, *rel.parts]))
    assert len(modules) >= 10
    for name in modules:
        module = importlib.import_module(name)
        kernels = [v for v in vars(module).values() if isinstance(v, Dispatcher)]
        assert kernels, name
        wrong = [k.py_func.__name__ for k in kernels
                 if k._cache is not None and type(k._cache).__name__ not in
                 ("NullCache", _cache_class().__name__)]
        assert not wrong, (name, wrong)


def test_a_worker_pool_leaves_the_fork_servers_preload_list_alone():
    # the fork server's preload list is one setting of the whole process; brdfdiff's pools
    # import their modules in each worker instead (and the work still runs there)
    import multiprocessing.forkserver as fs

    from brdfdiff.infra.executors import ProcessExecutor

    before = list(fs._forkserver._preload_modules)
    with ProcessExecutor(1, preload=("brdfdiff.gate.runner",)) as pool:
        assert pool.map(abs, [-3, 4]) == [3, 4]
        assert pool.map(_imported_in_worker, ["brdfdiff.gate.runner"]) == [True]
    assert fs._forkserver._preload_modules == before


def _imported_in_worker(name):
    import sys

    return name in sys.modules
