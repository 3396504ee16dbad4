"""Ctrl-C in the offline commands: exit 130, one line on stderr, no orphaned process.

Ctrl-C in a terminal sends SIGINT to every process of the foreground group; the tests do the
same (``os.killpg``) to a command started in its own session.  The step under test is held
open by construction (``hold/sitecustomize.py``, loaded by every process of the session, the
gate's worker processes included), and announced by a marker file.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

HOLD = Path(__file__).with_name("hold")
BOUND_S = 10.0


def _start(tmp_path: Path, args: list[str], hold: str, env: dict | None = None):
    markers = tmp_path / "markers"
    markers.mkdir()
    full = {**os.environ, "BRDFDIFF_TEST_HOLD": hold, "BRDFDIFF_TEST_MARKERS": str(markers),
            "PYTHONPATH": os.pathsep.join([str(HOLD), os.environ.get("PYTHONPATH", "")]),
            **(env or {})}
    # a terminal's foreground command has SIGINT's default disposition; a test run started
    # as a background job (``cmd &`` ignores SIGINT in its children) must not pass that on,
    # or Python never installs its KeyboardInterrupt handler and Ctrl-C is ignored
    proc = subprocess.Popen([sys.executable, "-m", "brdfdiff.cli", *args], env=full,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    return proc, markers


def _wait_marker(proc, markers: Path, count: int = 1, timeout: float = 300.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if len(list(markers.iterdir())) >= count:
            return
        if proc.poll() is not None:
            raise AssertionError(f"exited {proc.returncode} early:\n{proc.communicate()}")
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    raise AssertionError("the held step was never reached")


def _ctrl_c(proc) -> tuple[int, str, str, float]:
    t0 = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=BOUND_S + 20)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise AssertionError(f"hung after Ctrl-C:\n{proc.communicate()}") from None
    return proc.returncode, out, err, time.monotonic() - t0


def _assert_clean_interrupt(proc, rc, err, took) -> None:
    assert rc == 130, err
    assert took <= BOUND_S, took
    assert "Traceback" not in err, err
    assert err.strip().splitlines()[-1] == "brdfdiff: interrupted", err
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:  # every process of the session has exited
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    raise AssertionError("a worker or helper process outlived the interrupted command")


def test_ctrl_c_in_tables_build_leaves_no_file(tmp_path):
    out = tmp_path / "out"
    proc, markers = _start(tmp_path, ["tables", "build", "--surface", "surface2", "--width",
                                      "160", "--height", "120", "--out", str(out)], "build=60")
    _wait_marker(proc, markers)
    rc, _, err, took = _ctrl_c(proc)
    _assert_clean_interrupt(proc, rc, err, took)
    assert not out.exists() or not any(out.iterdir()), list(out.iterdir())


def test_ctrl_c_in_warmup_stops_its_compiling_helper(tmp_path):
    # a cold numba cache: warm-up starts a second process to compile the kernels while this
    # one builds a table (held); Ctrl-C must end both
    tables = tmp_path / "tables"
    tables.mkdir()
    proc, markers = _start(tmp_path, ["warmup", "--surface", "surface2", "--resolution",
                                      "160x120", "--tables", str(tables)], "build=60",
                           env={"NUMBA_CACHE_DIR": str(tmp_path / "numba")})
    _wait_marker(proc, markers)
    rc, _, err, took = _ctrl_c(proc)
    _assert_clean_interrupt(proc, rc, err, took)
    assert not any(tables.iterdir()), list(tables.iterdir())


@pytest.mark.parametrize("workers", [2])
def test_ctrl_c_in_check_ends_its_worker_processes(tmp_path, workers):
    # four pairs on two worker processes, each pair held 60 s in its worker
    toml = tmp_path / "brdfdiff.toml"
    pairs = "".join(
        f"[[pair]]\nname = 'p{k}'\n"
        "reference = '{\"model\": \"ggx\", \"params\": {\"alpha_x\": 0.2}}'\n"
        f"test = '{{\"model\": \"ggx\", \"params\": {{\"alpha_x\": {0.21 + 0.01 * k}}}}}'\n"
        for k in range(4))
    toml.write_text('[defaults]\nsurfaces = ["surface2"]\nresolution = "160x120"\n'
                    'fail_above = { delta_e2000 = 50.0 }\n\n' + pairs)
    proc, markers = _start(tmp_path, ["check", "--config", str(toml), "--workers",
                                      str(workers)], "pair=60",
                           env={"BRDFDIFF_TABLES": str(tmp_path / "tables")})
    _wait_marker(proc, markers, count=workers)
    rc, _, err, took = _ctrl_c(proc)
    _assert_clean_interrupt(proc, rc, err, took)
