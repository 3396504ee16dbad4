"""Scale-out on Dask distributed: `check` and `tables optimize` give the local results, also when
a worker is killed mid-run (issue 8).

One `distributed.LocalCluster` (2 worker processes, 1 thread each, loopback, no dashboard) is
shared by every test of this module; the worker-kill test runs last.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")
pytestmark = pytest.mark.slow  # a Dask cluster of worker processes on loopback

from brdfdiff.infra.executors import DaskExecutor, SerialExecutor, make_executor  # noqa: E402
from brdfdiff.precompute.optimize import OptimizeConfig, optimize  # noqa: E402

RES = "160x120"
GATE = ["--no-fail", "--quiet"]


# --------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    from distributed import Client, LocalCluster

    cl = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=40,
                      local_directory=str(tmp_path_factory.mktemp("dask")))
    client = Client(cl, set_as_default=False)
    client.wait_for_workers(2, timeout=60)
    try:
        yield cl, client
    finally:
        client.close()
        cl.close()


@pytest.fixture(scope="module")
def env(tmp_path_factory) -> dict:
    e = dict(os.environ)
    e["BRDFDIFF_TABLES"] = str(tmp_path_factory.mktemp("scale_tables"))
    return e


@pytest.fixture(scope="module")
def gate_config(tmp_path_factory, aniso_utia) -> Path:
    """A config of 6 pairs x 2 surfaces: a glob pair over 4 materials, an analytic pair."""
    from brdfdiff.brdf import degrade_file

    d = tmp_path_factory.mktemp("scale_materials")
    (d / "ref").mkdir()
    (d / "cmp").mkdir()
    ref = aniso_utia  # conftest.ANISO
    for name, step in (("a", 15.0), ("b", 22.5), ("c", 30.0), ("d", 45.0), ("e", 60.0)):
        (d / "ref" / f"{name}.bin").write_bytes(ref.read_bytes())
        degrade_file(ref, d / "cmp" / f"{name}_q.bin", "resampling", step)
    spec = json.dumps({"model": "ggx", "params": {"alpha_x": 0.08, "alpha_y": 0.3, "f0": 0.9}})
    (d / "gate.toml").write_text(
        "[defaults]\n"
        'surfaces = ["surface2", "surface3"]\n'
        f'resolution = "{RES}"\n'
        "pixel_fail = 3.0\n"
        "pixel_fail_percent = 2.0\n"
        "[defaults.fail_above]\n"
        "delta_e2000 = 1.0\n"
        "[[pair]]\n"
        'name = "codec"\n'
        'reference = "ref/?.bin"\n'
        'test = "cmp/?_q.bin"\n'
        "[[pair]]\n"
        'name = "analytic"\n'
        f"reference = '{spec}'\n"
        'test = "cmp/d_q.bin"\n'
    )
    return d / "gate.toml"


def _check(env, config, out, *extra):
    r = subprocess.run([sys.executable, "-m", "brdfdiff.cli", "check", "--config", config, *GATE,
                        "--json", out, *map(str, extra)],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return json.loads(Path(out).read_text())


def _scrub(doc):
    """A report without wall times, worker counts and per-stage timings."""
    if isinstance(doc, dict):
        return {k: _scrub(v) for k, v in doc.items()
                if k not in ("seconds", "workers", "timings_ms", "time_ms")}
    if isinstance(doc, list):
        return [_scrub(v) for v in doc]
    return doc


def _first_difference(a, b, path="$"):
    """Path of the first difference between two JSON documents (assertion messages)."""
    if type(a) is not type(b):
        return f"{path}: {a!r} != {b!r}"
    if isinstance(a, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                return f"{path}.{k}: only on one side"
            d = _first_difference(a[k], b[k], f"{path}.{k}")
            if d:
                return d
        return None
    if isinstance(a, list):
        if len(a) != len(b):
            return f"{path}: length {len(a)} != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            d = _first_difference(x, y, f"{path}[{i}]")
            if d:
                return d
        return None
    return None if a == b else f"{path}: {a!r} != {b!r}"


def _assert_same_report(a, b):
    a, b = _scrub(a), _scrub(b)
    assert a == b, _first_difference(a, b)


@pytest.fixture(scope="module")
def local_report(env, gate_config, tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "local.json"
    return _check(env, gate_config, out, "--workers", "2")


# ------------------------------------------------------------------------------------ gate
def test_check_on_cluster_equals_local(cluster, env, gate_config, local_report, tmp_path):
    cl, _ = cluster
    remote = _check(env, gate_config, tmp_path / "dask.json", "--scheduler", cl.scheduler_address)
    assert len(local_report["pairs"]) == 6 and local_report["counts"]["total"] == 12
    assert remote["workers"] == 2
    _assert_same_report(remote, local_report)


def test_bad_scheduler_is_one_line_error(env, gate_config):
    r = subprocess.run([sys.executable, "-m", "brdfdiff.cli", "check", "--config", gate_config,
                        *GATE, "--scheduler", "tcp://127.0.0.1:9"],
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr and "--scheduler tcp://127.0.0.1:9" in r.stderr


# ------------------------------------------------------------------------------- optimizer
def _cfg(**kw):
    base = dict(family="surface1", evaluations=12, seed=5, chains=3, width=48, height=36)
    base.update(kw)
    return OptimizeConfig(**base)


def test_optimize_on_cluster_equals_local(cluster):
    _, client = cluster
    local = optimize(_cfg(), SerialExecutor(), progress=False)
    with DaskExecutor(client) as ex:
        remote = optimize(_cfg(), ex, progress=False)
    assert remote.fingerprint() == local.fingerprint()
    assert remote.evaluations == 12 and remote.best is not None


def test_optimize_checkpoint_resume_across_schedulers(cluster, tmp_path):
    """Half the run on the cluster, the rest resumed locally: the uninterrupted result."""
    _, client = cluster
    full = optimize(_cfg(), progress=False)
    ckpt = tmp_path / "ckpt.json"
    with DaskExecutor(client) as ex:
        part = optimize(_cfg(), ex, checkpoint=ckpt, checkpoint_every=3, progress=False,
                        stop_after=6)
    assert part.evaluations == 6 and ckpt.is_file()
    resumed = optimize(_cfg(), checkpoint=ckpt, progress=False)
    assert resumed.resumed and resumed.fingerprint() == full.fingerprint()


def test_optimize_cli_scheduler(cluster, env, tmp_path):
    cl, _ = cluster
    outs = {}
    for label, extra in (("local", ["--workers", "1"]),
                         ("dask", ["--scheduler", cl.scheduler_address])):
        d = tmp_path / label
        r = subprocess.run([sys.executable, "-m", "brdfdiff.cli", "tables", "optimize",
                            "--family", "surface1", "--evaluations", "8", "--chains", "2",
                            "--seed", "2", "--width", "48", "--height", "36", "--rerank", "2",
                            "--rerank-width", "64", "--rerank-height", "48",
                            "--recipe-width", "64", "--recipe-height", "48", "--out", d,
                            "--no-progress", *extra],
                           capture_output=True, text=True, env=env, timeout=300)
        assert r.returncode == 0, r.stdout + r.stderr
        log = json.loads((d / "surface1-opt.log.json").read_text())
        outs[label] = ({k: log[k] for k in ("best", "trace", "top", "rerank", "recipe")},
                       json.loads((d / "surface1-opt.json").read_text()))
    assert outs["dask"] == outs["local"]


def test_make_executor_picks_dask(cluster):
    cl, _ = cluster
    with make_executor(4, scheduler=cl.scheduler_address) as ex:
        assert isinstance(ex, DaskExecutor) and ex.workers == 2
        assert ex.map(abs, [-3, 2, -1]) == [3, 2, 1]


# ------------------------------------------------------------------------------ lost worker
def test_worker_killed_mid_run_loses_nothing(cluster, env, gate_config, local_report,
                                             tmp_path):
    """SIGKILL a worker process while it runs a pair: its tasks are rerun, the report is
    complete and identical to the undisturbed local one."""
    from brdfdiff.gate.config import load_config
    from brdfdiff.gate.reports import write_json
    from brdfdiff.gate.runner import run_gate

    cl, client = cluster
    os.environ["BRDFDIFF_TABLES"] = env["BRDFDIFF_TABLES"]
    pids = client.run(os.getpid)  # worker address -> pid
    killed = []

    def on_done():
        if killed:
            return
        busy = [w for w, keys in client.processing().items() if keys and w in pids]
        if busy:
            os.kill(pids[busy[0]], signal.SIGKILL)
            killed.append(pids[busy[0]])

    done = []
    with DaskExecutor(client) as ex:
        report = run_gate(load_config(gate_config), ex, no_fail=True,
                          on_done=lambda: (done.append(1), on_done()))
    assert killed, "no worker was busy to kill"
    assert len(done) == 6  # every pair reported once: nothing lost, nothing duplicated
    out = write_json(tmp_path / "killed.json", report)
    _assert_same_report(json.loads(Path(out).read_text()), local_report)
    # the worker really died, and its nanny started a new one
    deadline = time.time() + 60
    now = {}
    while time.time() < deadline:
        now = client.run(os.getpid)
        if len(now) == 2 and killed[0] not in now.values():
            break
        time.sleep(0.5)
    assert len(now) == 2 and killed[0] not in now.values(), now


# ------------------------------------------------------------------------ seam (no cluster)
def _add_shared(x, shared):
    return x + shared["k"]


def test_process_executor_ships_shared_once_per_pool_and_renews_it():
    from brdfdiff.infra.executors import ProcessExecutor

    with ProcessExecutor(2) as ex:
        done = []
        assert ex.map(_add_shared, [1, 2, 3], lambda: done.append(1),
                      shared={"k": 10}) == [11, 12, 13]
        assert len(done) == 3
        assert ex.map(_add_shared, [1], shared={"k": 20}) == [21]  # a new run's data
    assert SerialExecutor().map(_add_shared, [1, 2], shared={"k": 1}) == [2, 3]
