"""Shared constants and helpers of the HTTP tests (imported by name; tests are not a package)."""

from __future__ import annotations

import contextlib

SMALL = (160, 120)
GGX_A = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}
GGX_B = {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}}


def make_client(settings, **changes):
    """A TestClient on an app built from ``settings`` with ``changes``."""
    from fastapi.testclient import TestClient

    from brdfdiff.http import create_app

    return TestClient(create_app(settings.with_(**changes) if changes else settings))


def free_port() -> int:
    """A free TCP port on loopback."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_ready(base: str, proc, timeout: float = 60.0) -> None:
    """Poll ``base``/v1/health until it answers; fail with the server's output if it died."""
    import time

    import httpx

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            out = proc.stdout.read() if proc.stdout else ""
            raise RuntimeError(f"server exited with {proc.returncode}:\n{out}")
        try:
            if httpx.get(f"{base}/v1/health", timeout=1).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.1)
    raise RuntimeError(f"server at {base} not ready after {timeout} s")


def compare_request(client, **extra):
    """POST /v1/compare of the GGX pair, with ``extra`` fields."""
    body = {"reference": GGX_A, "test": GGX_B, **extra}
    return client.post("/v1/compare", json=body)


def error_detail(resp, status: int) -> str:
    """The ``detail`` of an error response, after checking its status and shape."""
    assert resp.status_code == status, resp.text
    detail = resp.json()["detail"]
    assert isinstance(detail, str) and detail
    return detail


# ------------------------------------------------------------------- browser tests (Chromium)
def _find_chromium():
    import os
    import shutil

    return shutil.which("chromium") or (
        "/usr/bin/chromium" if os.path.exists("/usr/bin/chromium") else None)


#: Debian's chromium, which .ci/run installs; None when missing (the browser tests skip).
CHROMIUM = _find_chromium()
#: Chromium's flags for the browser tests: headless, no sandbox (root in CI), no network of
#: its own.
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]
NO_CHROMIUM = ("chromium is not installed (CI installs it via .ci/run: "
               "apt-get install -y chromium)")


def wait_while_alive(proc, output, what, timeout: float) -> None:
    """Poll ``what()`` every 50 ms until it is true, failing (with ``output()``, the server's
    log) when the server process ``proc`` exits or ``timeout`` seconds pass."""
    import time

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, output()
        if what():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out; server output:\n{output()}")


@contextlib.contextmanager
def chromium():
    """Debian's Chromium, headless, through playwright (the test skips without playwright);
    yields the browser, closed on exit."""
    import pytest

    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        try:
            yield b
        finally:
            b.close()


@contextlib.contextmanager
def watched_page(browser, width: int, height: int):
    """A page of ``width`` x ``height`` CSS pixels (60 s timeouts) whose uncaught script errors
    fail the test when it closes."""
    pg = browser.new_page(viewport={"width": width, "height": height})
    pg.set_default_timeout(60_000)
    errors = []
    pg.on("pageerror", errors.append)
    yield pg
    pg.close()
    assert not errors, errors


class _InThread:
    @staticmethod
    def poll():  # the server runs in this process: it is alive while the thread is
        return None


def serve_in_thread(app):
    """A context manager: ``app`` served by a real uvicorn on a free loopback port, in a
    thread; yields its base URL once /v1/health answers, stops it on exit."""
    import contextlib
    import threading

    import uvicorn

    @contextlib.contextmanager
    def running():
        port = free_port()
        server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port,
                                               log_level="warning"))
        thread = threading.Thread(target=server.run, daemon=True)
        thread.start()
        base = f"http://127.0.0.1:{port}"
        try:
            wait_ready(base, _InThread())
            yield base
        finally:
            server.should_exit = True
            thread.join(timeout=15)

    return running()


# ------------------------------------------------------ `brdfdiff serve` as a real process
#: The ``BRDFDIFF_*`` settings of the environment that a test server never inherits.
_DROPPED_SETTINGS = ("BRDFDIFF_TOKEN", "BRDFDIFF_MAX_UPLOAD_MB", "BRDFDIFF_MAX_BODY_MB",
                     "BRDFDIFF_DATA_DIR", "BRDFDIFF_PROCESSES")


class ServeProcess:
    """``brdfdiff serve`` as a real process on a free loopback port, in its own session (so
    that a test can signal it and check its whole session is gone), its stdout and stderr in
    the log file ``log`` in ``tmp``.

    Parameters
    ----------
    tmp : path-like
        A directory of the test's: the log file, and the marker directory with ``hold``.
    tables : path-like
        The table directory (``--tables``).
    *extra : str
        More ``serve`` arguments.
    hold : str or None
        None: the real command (``brdfdiff`` on ``PATH``, else ``python -m brdfdiff.cli``).
        A string: the command run by ``_hooked_serve.py`` with the phases it names held open
        (``BRDFDIFF_TEST_HOLD``, e.g. ``"build=2,kernels=0"``; ``""`` holds none) and
        announced by marker files in ``tmp/markers``.
    env : dict or None
        Environment variables over the defaults (160x120 tables, 2 workers, none of
        ``_DROPPED_SETTINGS``); a value of None removes that variable.

    Use as a context manager: the process starts on entry; on exit, if still running, it
    gets SIGINT, and its session SIGKILL after 30 s.
    """

    def __init__(self, tmp, tables, *extra: str, hold: str | None = None,
                 env: dict | None = None):
        import os
        import shutil
        import sys
        from pathlib import Path

        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.log = Path(tmp) / f"serve-{self.port}.log"
        self.markers = Path(tmp) / "markers"
        environ = {k: v for k, v in os.environ.items() if k not in _DROPPED_SETTINGS}
        environ.update(BRDFDIFF_DEFAULT_RESOLUTION="160x120", BRDFDIFF_WORKERS="2")
        if hold is None:
            exe = shutil.which("brdfdiff")
            command = [exe] if exe else [sys.executable, "-m", "brdfdiff.cli"]
            command.append("serve")
        else:
            self.markers.mkdir(exist_ok=True)
            environ.update(BRDFDIFF_TEST_HOLD=hold, BRDFDIFF_TEST_MARKERS=str(self.markers))
            command = [sys.executable, str(Path(__file__).with_name("_hooked_serve.py"))]
        environ.update(env or {})
        self._env = {k: v for k, v in environ.items() if v is not None}
        self._args = [*command, "--port", str(self.port), "--tables", str(tables), *extra]
        self.proc = None

    def __enter__(self):
        import subprocess

        with self.log.open("w") as out:  # the child writes to its own copy of the file
            self.proc = subprocess.Popen(self._args, env=self._env, stdout=out,
                                         stderr=subprocess.STDOUT, start_new_session=True)
        return self

    def __exit__(self, *exc):
        import os
        import signal
        import subprocess

        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()

    def output(self) -> str:
        """What the server has written so far (stdout and stderr)."""
        return self.log.read_text()

    def marks(self, phase: str) -> int:
        """How many times the held phase ``phase`` has been entered."""
        return sum(1 for _ in self.markers.glob(f"{phase}-*"))

    def wait_for(self, what, timeout: float = 240.0) -> None:
        """Wait until ``what()`` is true; the server must stay alive meanwhile."""
        wait_while_alive(self.proc, self.output, what, timeout)

    def ready(self) -> bool:
        """Whether ``GET /v1/health`` answers 200 (ready) now."""
        import httpx

        try:
            return self.get("/v1/health", timeout=2).status_code == 200
        except httpx.HTTPError:
            return False

    def health(self, timeout: float = 5.0) -> dict | None:
        """The body of ``GET /v1/health`` (ready or starting), None while nothing answers
        within ``timeout`` s."""
        import httpx

        try:
            return self.get("/v1/health", timeout=timeout).json()
        except (httpx.HTTPError, ValueError):
            return None

    def stop(self, sig, timeout: float) -> tuple[int, float]:
        """Send ``sig``; return the exit status and the seconds it took, failing (after
        SIGKILL to the session) when the process is still running after ``timeout`` s."""
        import os
        import signal
        import subprocess
        import time

        t0 = time.monotonic()
        self.proc.send_signal(sig)
        try:
            rc = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()
            raise AssertionError(f"hung after {sig!r}:\n{self.output()}") from None
        return rc, time.monotonic() - t0

    def get(self, path: str, **kwargs):
        """``GET`` of ``path`` on the server (httpx)."""
        import httpx

        return httpx.get(self.base + path, timeout=kwargs.pop("timeout", 10), **kwargs)
