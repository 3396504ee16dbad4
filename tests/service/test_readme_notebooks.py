"""The README's "Notebooks and pytest" section: its code runs as written."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def _section() -> str:
    return README.read_text().split("\n## Notebooks and pytest", 1)[1].split("\n## ", 1)[0]


def test_the_notebooks_and_pytest_examples_run(tmp_path, monkeypatch, capsys):
    from brdfdiff.table_store import TableStore
    from brdfdiff.testing import BrdfCloseWarning

    blocks = re.findall(r"```python\n(.*?)```", _section(), re.S)
    assert blocks, "the section has no ```python block"
    monkeypatch.setenv("BRDFDIFF_TABLES", str(tmp_path / "tables"))
    namespace: dict = {}
    with warnings.catch_warnings():
        warnings.simplefilter("error", BrdfCloseWarning)  # the example passes without one
        exec(compile("\n".join(blocks), "README.md", "exec"), namespace)  # noqa: S102
    html = namespace["html"]
    assert "<table" in html and "data:image/png;base64," in html and len(html) <= 1_000_000
    assert namespace["report"].exit_code == 0
    out = capsys.readouterr().out
    # the printed failure names the surface, the metric, its value and its limit
    failure = out.split("\n", 1)[1]
    row = re.search(r"^\s*waves\s+delta_e2000\s+([0-9.]+)\s+<= 1\s+fail_above\s+FAIL$",
                    failure, re.M)
    assert row and float(row.group(1)) > 1.0, failure
    assert "blind spot: waves sees" in failure
    value = float(out.split("\n", 1)[0])
    assert 0 <= value <= 1.0
    # the test function of the example, with a store as the fixture gives it
    namespace["test_fit_is_close"](TableStore(tmp_path / "tables"))


def test_the_section_shows_the_viewer_screenshot_the_browser_test_takes():
    section = _section()
    shot = re.search(r"!\[[^]]*\]\((docs/viewer\.png)\)", section)
    assert shot, "no screenshot in the section"
    png = (README.parent / shot.group(1)).read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert "docs/viewer.png" in (README.parent / "tests/service/http/test_viewer.py").read_text()
