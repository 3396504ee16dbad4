"""Stopping ``brdfdiff serve`` (SIGINT, SIGTERM) in each phase: exit 0 within the bound.

Each phase is held open by construction (``_hooked_serve.py``: a build, compare or kernel
step that sleeps, announced by a marker file), so no test depends on the machine's speed.
Each server runs in its own session; after it exits, nothing of that session may be left
(no orphaned kernel-compiling process), no temporary file may remain in the table directory,
and every table file there must read back whole.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import threading
import time
from pathlib import Path

import httpx
import pytest
from _http_support import GGX_A, GGX_B, SMALL, ServeProcess

from brdfdiff.http.server import SHUTDOWN_BOUND_S

pytestmark = pytest.mark.slow
SIGNALS = [pytest.param(signal.SIGINT, id="SIGINT"), pytest.param(signal.SIGTERM, id="SIGTERM")]
FIVE = ("sphere", "blob", "surface1", "surface2", "surface3")
#: How long a test waits for a signalled server to exit before it calls it hung (s).
STOP_WAIT_S = SHUTDOWN_BOUND_S + 20


@pytest.fixture
def serve(tmp_path):
    """``serve(tables, hold, *extra, env=None)``: a hooked ``brdfdiff serve`` (its log and
    markers in ``tmp_path``) holding the phases ``hold``; one still running at teardown is
    stopped."""
    with contextlib.ExitStack() as running:
        def start(tables: Path, hold: str, *extra: str, env: dict | None = None):
            return running.enter_context(
                ServeProcess(tmp_path, tables, *extra, hold=hold, env=env))

        yield start


def _assert_session_gone(served: ServeProcess) -> None:
    """No process of the server's session is left (a kernel helper, say)."""
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        try:
            os.killpg(served.proc.pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.05)
    os.killpg(served.proc.pid, signal.SIGKILL)
    raise AssertionError("a process of the stopped server's session was still running")


def _assert_stopped_cleanly(served: ServeProcess, sig, tables: Path, rc: int, took: float) -> None:
    out = served.output()
    assert rc == 0, out
    assert took <= SHUTDOWN_BOUND_S, (took, out)
    for bad in ("Segmentation fault", "Fatal Python error", "Traceback"):
        assert bad not in out, out
    _assert_session_gone(served)
    _assert_tables_whole(tables)


def _assert_tables_whole(tables: Path) -> None:
    from brdfdiff.tables.stackfile import read_any_table

    leftovers = [p.name for p in tables.iterdir() if p.name.startswith(".")]
    assert not leftovers, leftovers
    for path in tables.glob("*.h5"):
        read_any_table(path, load_geometry=False)  # raises on a truncated file


def _five_tables(http_tables: Path, dest: Path, skip: tuple[str, ...] = ()) -> Path:
    """A table directory with the five shipped 160x120 tables of the session (less ``skip``)."""
    from brdfdiff.table_store import TableStore

    store = TableStore(http_tables)
    dest.mkdir()
    for name in FIVE:
        if name not in skip:
            shutil.copy2(store.path(name, SMALL), dest / store.path(name, SMALL).name)
    return dest


@pytest.mark.parametrize("sig", SIGNALS)
def test_stop_while_a_startup_table_builds(tmp_path, http_tables, serve, sig):
    # surface2 is missing: the warm-up's tables phase builds it, and the build is held (60 s,
    # longer than the bound): the stop abandons it and no file is left for it
    tables = _five_tables(http_tables, tmp_path / "tables", skip=("surface2",))
    served = serve(tables, "build=60,kernels=0")
    served.wait_for(lambda: served.marks("build"))
    rc, took = served.stop(sig, STOP_WAIT_S)
    _assert_stopped_cleanly(served, sig, tables, rc, took)
    assert not any(tables.glob("surface2*")), "a half-built table was left"
    assert "abandoned" in served.output()


@pytest.mark.parametrize("sig", SIGNALS)
def test_stop_while_kernels_compile_in_a_second_process(tmp_path, http_tables, serve, sig):
    # a fresh numba cache: the warm-up starts `brdfdiff warmup --kernels-only` to compile
    # (tens of seconds on any machine); the stop must terminate it, not orphan it
    tables = _five_tables(http_tables, tmp_path / "tables")
    served = serve(tables, "", env={"NUMBA_CACHE_DIR": str(tmp_path / "numba")})
    served.wait_for(lambda: (served.health() or {}).get("warmup", {}).get("current")
                    == "compiling in a second process")
    rc, took = served.stop(sig, STOP_WAIT_S)
    _assert_stopped_cleanly(served, sig, tables, rc, took)


@pytest.mark.parametrize("sig", SIGNALS)
def test_stop_while_kernels_compile_in_process(tmp_path, http_tables, serve, sig):
    tables = _five_tables(http_tables, tmp_path / "tables")
    served = serve(tables, "kernels=60")
    served.wait_for(lambda: served.marks("kernels"))
    rc, took = served.stop(sig, STOP_WAIT_S)
    _assert_stopped_cleanly(served, sig, tables, rc, took)


@pytest.mark.parametrize("sig", SIGNALS)
def test_stop_between_background_builds_then_restart(tmp_path, http_tables, serve, sig):
    # only the five shipped tables exist: after ready, the others build in the background,
    # each held 1 s; the stop ends the builder between two tables (a clean exit, nothing
    # abandoned), and a restart builds what is missing and serves every table
    tables = _five_tables(http_tables, tmp_path / "tables")
    served = serve(tables, "build=1,kernels=0")
    served.wait_for(lambda: served.marks("build"))
    before = {p.name: p.read_bytes() for p in tables.glob("*.h5")}
    rc, took = served.stop(sig, STOP_WAIT_S)
    _assert_stopped_cleanly(served, sig, tables, rc, took)
    assert "abandoned" not in served.output()
    assert "warm-up stopped by the shutdown" in served.output()
    from brdfdiff.table_store import TableStore

    store = TableStore(tables)
    assert not all(store.path(n, SMALL).is_file() for n in store.names())  # stopped early
    assert {n: (tables / n).read_bytes() for n in before} == before  # untouched
    if sig == signal.SIGINT:  # the restart once is enough
        again = serve(tables, "kernels=0")
        again.wait_for(lambda: (again.health() or {}).get("warmup", {}).get("background")
                       == "done")
        for name in store.names():
            r = httpx.get(f"{again.base}/v1/tables/{name}", timeout=30)
            assert r.status_code == 200, (name, r.text)
            # what it serves is the file on disk: the tables kept from before, the rest built
            assert r.content == store.path(name, SMALL).read_bytes(), name
        assert {n: (tables / n).read_bytes() for n in before} == before
        rc, took = again.stop(signal.SIGTERM, STOP_WAIT_S)
        _assert_stopped_cleanly(again, signal.SIGTERM, tables, rc, took)


@pytest.mark.parametrize("sig", SIGNALS)
def test_stop_during_a_compare_answers_it(tmp_path, http_tables, serve, sig):
    # the compare job is held 60 s: its request gets 503 after the grace time, the process
    # exits within the bound; a request waiting behind it (one worker) gets 503 at once
    tables = _five_tables(http_tables, tmp_path / "tables")
    served = serve(tables, "compare=60", "--no-warmup", "--workers", "1")
    served.wait_for(lambda: served.health() is not None)
    answers = {}

    def post(key):
        try:
            answers[key] = httpx.post(f"{served.base}/v1/compare", timeout=60,
                                      json={"reference": GGX_A, "test": GGX_B})
        except httpx.HTTPError as exc:
            answers[key] = exc

    running = threading.Thread(target=post, args=("running",))
    running.start()
    served.wait_for(lambda: served.marks("compare"))
    waiting = threading.Thread(target=post, args=("waiting",))
    waiting.start()
    time.sleep(0.3)  # it is queued behind the held job (one worker); no timing is asserted
    rc, took = served.stop(sig, STOP_WAIT_S)
    running.join(10)
    waiting.join(10)
    _assert_stopped_cleanly(served, sig, tables, rc, took)
    for key in ("running", "waiting"):
        r = answers[key]
        assert isinstance(r, httpx.Response), (key, r)
        assert r.status_code == 503 and "shutting down" in r.json()["detail"], (key, r.text)


@pytest.mark.parametrize("sig", SIGNALS)
def test_stop_during_an_upload(tmp_path, http_tables, serve, grid_file, sig):
    # the upload's headers and half its body are sent, then the signal, then the rest: the
    # request is answered (stored, or 503 when the pool had closed) and the process exits 0
    tables = _five_tables(http_tables, tmp_path / "tables")
    served = serve(tables, "", "--no-warmup")
    served.wait_for(lambda: served.health() is not None)
    with socket.create_connection(("127.0.0.1", served.port), timeout=30) as s:
        head = (f"POST /v1/brdfs?filename=ggx.h5 HTTP/1.1\r\nHost: x\r\n"
                f"Content-Type: application/octet-stream\r\n"
                f"Content-Length: {len(grid_file)}\r\n\r\n").encode()
        half = len(grid_file) // 2
        s.sendall(head + grid_file[:half])
        time.sleep(0.2)
        served.proc.send_signal(sig)
        t0 = time.monotonic()
        time.sleep(0.2)
        s.sendall(grid_file[half:])
        reply = b""
        while chunk := s.recv(65536):
            reply += chunk
    status = int(reply.split(b" ", 2)[1])
    assert status in (200, 201, 503), reply[:300]
    rc = served.proc.wait(timeout=STOP_WAIT_S)
    _assert_stopped_cleanly(served, sig, tables, rc, time.monotonic() - t0)
