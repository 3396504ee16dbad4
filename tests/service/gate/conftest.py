"""Fixtures of the gate tests: real UTIA files, a table directory, a subprocess runner."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from brdfdiff.brdf import degrade_file

RES = "160x120"
#: Resampling steps (degrees of azimuth; UTIA's native step is 7.5).
MILD, STRONG = 15.0, 45.0


@pytest.fixture(scope="session")
def tables_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("gate_tables")


@pytest.fixture(scope="session")
def materials(tmp_path_factory, aniso_utia) -> dict[str, Path]:
    """ref.bin (the session's UTIA file, ``aniso_utia``) and its mild/strong resampled
    versions."""
    d = tmp_path_factory.mktemp("materials")
    ref = d / "ref" / "aniso.bin"
    ref.parent.mkdir()
    shutil.copyfile(aniso_utia, ref)
    (d / "compressed").mkdir()
    mild = d / "compressed" / "aniso_mild.bin"
    strong = d / "compressed" / "aniso_strong.bin"
    degrade_file(ref, mild, "resampling", MILD)
    degrade_file(ref, strong, "resampling", STRONG)
    return {"dir": d, "ref": ref, "mild": mild, "strong": strong}


@pytest.fixture(scope="session")
def env(tables_dir) -> dict:
    e = dict(os.environ)
    e["BRDFDIFF_TABLES"] = str(tables_dir)
    return e


@pytest.fixture(scope="session")
def run(env):
    """``run(*args, cwd=None)``: ``python -m brdfdiff.cli ARGS`` as a real subprocess."""

    def _run(*args, cwd=None):
        return subprocess.run([sys.executable, "-m", "brdfdiff.cli", *map(str, args)],
                              capture_output=True, text=True, cwd=cwd, env=env, timeout=300)

    return _run
