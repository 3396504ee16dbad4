"""The code base passes ruff with the project's configuration (pyproject.toml)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_clean():
    ruff = shutil.which("ruff")
    cmd = [ruff] if ruff else [sys.executable, "-m", "ruff"]
    try:
        r = subprocess.run([*cmd, "check", "--no-cache", "."], cwd=ROOT, capture_output=True,
                           text=True, timeout=120)
    except FileNotFoundError:
        pytest.fail("ruff is not installed (it is in the test extra)")
    assert r.returncode == 0, r.stdout + r.stderr
