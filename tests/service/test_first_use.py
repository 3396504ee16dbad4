"""First use on a machine without prebuilt kernels: every phase is said (issue 30).

A source checkout (the editable install the tests run in) has no prebuilt kernels
(``brdfdiff.infra.kernel_cache.prebuilt_status``), so its first comparison compiles the
kernels listed in the manifest, then builds its table, and says so on ``brdfdiff`` loggers.
The subprocess below gets a kernel cache with this session's compiled kernels but none of the
markers that say a group is complete, so it goes through the first-use path for real (each
kernel is loaded or compiled, one by one) in seconds instead of minutes.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

SCRIPT = r"""
import json, logging, sys
records = []
class Keep(logging.Handler):
    def emit(self, record):
        records.append([record.name, record.levelname, record.getMessage()])
logging.getLogger("brdfdiff").addHandler(Keep())
logging.getLogger("brdfdiff").setLevel(logging.INFO)
import brdfdiff
from brdfdiff.infra.kernel_cache import prebuilt_status
r = brdfdiff.compare({"model": "ggx", "params": {"alpha_x": 0.2}},
                     {"model": "ggx", "params": {"alpha_x": 0.3}},
                     surfaces=["surface2"], resolution=(96, 72))
again = len(records)
brdfdiff.compare({"model": "ggx", "params": {"alpha_x": 0.2}},
                 {"model": "ggx", "params": {"alpha_x": 0.25}},
                 surfaces=["surface2"], resolution=(96, 72))
print(json.dumps({"records": records, "after_first": again, "prebuilt": prebuilt_status(),
                  "de": r.surfaces["surface2"].metrics["delta_e2000"]}))
"""


def _warm_kernels_without_markers(dest: Path) -> None:
    from brdfdiff.infra.kernel_cache import cache_root_for_kernels
    from brdfdiff.warmup import warm_kernels

    warm_kernels()  # this session's cache holds every comparison kernel (quick when warm)
    shutil.copytree(cache_root_for_kernels(), dest,
                    ignore=shutil.ignore_patterns("*.warm"))


def test_first_use_compare_logs_its_phases(tmp_path):
    numba_dir = tmp_path / "numba"
    _warm_kernels_without_markers(numba_dir)
    env = dict(os.environ, BRDFDIFF_CACHE_DIR=str(tmp_path / "cache"),
               NUMBA_CACHE_DIR=str(numba_dir))
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True,
                         text=True, timeout=600, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    doc = json.loads(out.stdout.strip().splitlines()[-1])
    assert doc["prebuilt"][0] is False and "no prebuilt kernels" in doc["prebuilt"][1]
    lines = [m for _, level, m in doc["records"] if level == "INFO"]
    text = "\n".join(lines)
    # the phases, in order: kernels of the comparison path, the table's kernels, the table
    order = [next(i for i, m in enumerate(lines) if m.startswith(p)) for p in (
        "kernels: first use on this machine", "compiling compare kernels: ",
        "compiling compare kernels: done in", "compiling tables kernels: ",
        "building table surface2 96x72", "built table surface2 96x72 in")]
    assert order == sorted(order), text
    n = int(lines[order[1]].split(": ")[1].split()[0])
    assert n > 30, text  # every kernel of the comparison path, counted
    # the second comparison has nothing to say: its kernels and table are there
    assert doc["after_first"] == len(doc["records"]), doc["records"][doc["after_first"]:]
    assert doc["de"] > 0
    # the groups are now marked complete in the kernel cache: a new process says nothing
    assert {p.name.rsplit("-", 1)[1] for p in numba_dir.glob("*.warm")} == \
        {"compare.warm", "tables.warm"}


def test_progress_logs_start_and_end_and_draws_no_bar_in_a_pipe(caplog):
    import logging

    from brdfdiff.progress import Progress, interactive

    assert interactive() is False  # pytest captures stderr: no terminal, no kernel
    with caplog.at_level(logging.DEBUG, logger="brdfdiff"):
        with Progress("doing things", 3, "thing") as bar:
            for k in range(3):
                bar.step(f"thing {k}")
    msgs = [r.getMessage() for r in caplog.records]
    assert msgs[0] == "doing things: 3 things"
    assert msgs[1].startswith("doing things: 1/3 thing 0")
    assert msgs[-1].startswith("doing things: done in ")
    assert [r.levelname for r in caplog.records] == ["INFO", "DEBUG", "DEBUG", "DEBUG", "INFO"]
    assert bar._bar is None
