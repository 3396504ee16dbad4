"""Many tests against one reference (``brdfdiff.compare_batch``, ``brdfdiff.batch``): the table
equals the single compares, its CSV and pandas forms, the reference prepared once, its
displays, its progress, and the summary table of ``brdfdiff compare REF T1 T2 ...``."""

from __future__ import annotations

import base64
import csv
import io
import json
import logging
import math
import os
import re
import subprocess
import sys
from html.parser import HTMLParser

import pytest
from PIL import Image

import brdfdiff
import brdfdiff.notebook.html as nbdisplay
from brdfdiff.brdf import BRDFError
from brdfdiff.brdf.models import GGX
from brdfdiff.engine import default_reference_cache
from brdfdiff.errors import InvalidInput
from brdfdiff.reference_cache import ReferenceCache
from brdfdiff.reprs import MAX_LINES, num
from brdfdiff.table_store import TableStore

SMALL = (160, 120)
REF = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}
TESTS = [{"model": "ggx", "params": {"alpha_x": a, "alpha_y": 0.2}} for a in (0.25, 0.3, 0.4)]


@pytest.fixture(scope="module")
def tables_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("batch-tables")


@pytest.fixture(scope="module")
def store(tables_dir) -> TableStore:
    return TableStore(tables_dir)


@pytest.fixture(scope="module")
def batch(store):
    """REF against three GGX tests and an identical one (no difference: visible_fraction
    None), on two named surfaces."""
    return brdfdiff.compare_batch(REF, [*TESTS, REF], surfaces=["surface2", "waves"],
                                  resolution=SMALL, tables=store)


def _decoder(theta_i, phi_i, theta_o, phi_o):
    """A user BRDF: a Lambertian with a view-dependent tint."""
    import numpy as np

    rho = np.array([0.5, 0.4, 0.3]) * (1 - 0.1 * np.cos(theta_o)[:, None])
    return rho / np.pi


class CountingGGX(GGX):
    """A GGX that counts its evaluations (the reference's renders and domain samples)."""

    def __init__(self, **params):
        super().__init__(**params)
        self.calls = 0

    def evaluate_planar(self, theta_i, phi_i, theta_o, phi_o):
        self.calls += 1
        return super().evaluate_planar(theta_i, phi_i, theta_o, phi_o)


# ------------------------------------------------------------------------------ the table
def test_records_equal_the_individual_compares(batch, store):
    assert isinstance(batch, brdfdiff.BatchResult) and len(batch) == 4
    records = batch.to_records()
    assert len(records) == 4 * 2
    assert [(r["index"], r["surface"]) for r in records] == \
        [(k, s) for k in range(4) for s in ("surface2", "waves")]
    assert list(records[0]) == batch.columns == \
        ["test", "index", "surface", *batch.metrics, "visible_fraction"]
    for k, test in enumerate([*TESTS, REF]):
        single = brdfdiff.compare(REF, test, surfaces=["surface2", "waves"], resolution=SMALL,
                                  tables=store)
        assert isinstance(batch.results[k], brdfdiff.CompareResult)
        assert batch.results[k].to_json()["surfaces"].keys() == single.to_json()["surfaces"].keys()
        for r in (r for r in records if r["index"] == k):
            s = single.surfaces[r["surface"]]
            assert {m: r[m] for m in s.metrics} == s.metrics
            assert r["visible_fraction"] == s.blind_spot.visible_fraction
            assert r["test"] == nbdisplay.brdf_label(single.test)
    assert records[-1]["visible_fraction"] is None  # identical BRDFs: nothing to see
    assert records[0]["visible_fraction"] > 0 and records[2]["delta_e2000"] > 0


def test_default_surfaces_and_labels(store):
    """surfaces=None: the engine's choice, as compare makes it; labels given or the BRDF's
    (a user BRDF: its function's name)."""
    batch = brdfdiff.compare_batch(REF, [TESTS[0], _decoder], resolution=SMALL, tables=store,
                                   labels=["fit", "decoder"])
    assert batch.labels == ["fit", "decoder"]
    for k, test in enumerate([TESTS[0], _decoder]):
        single = brdfdiff.compare(REF, test, resolution=SMALL, tables=store)
        assert list(batch.results[k].surfaces) == list(single.surfaces)
        for name, s in single.surfaces.items():
            assert batch.results[k].surfaces[name].metrics == s.metrics
    default = brdfdiff.compare_batch(REF, [_decoder], resolution=SMALL, tables=store)
    assert default.labels == ["user BRDF _decoder"]


def test_reference_prepared_once(store):
    """The reference is evaluated as often for five tests as for one (its render and its
    blind-spot samples come from the first test), where five compares evaluate it five
    times."""
    counts = []
    for n in (1, 5):
        ref = CountingGGX(alpha_x=0.2, alpha_y=0.2)
        brdfdiff.compare_batch(ref, TESTS[:1] * n, resolution=SMALL, tables=store,
                               reference_cache=ReferenceCache())
        counts.append(ref.calls)
    assert counts[0] > 0 and counts[1] == counts[0]
    # with the cache off the batch still prepares it once (a private cache for the call)
    ref = CountingGGX(alpha_x=0.2, alpha_y=0.2)
    brdfdiff.compare_batch(ref, TESTS[:1] * 5, resolution=SMALL, tables=store,
                           reference_cache=ReferenceCache(0))
    assert ref.calls == counts[0]
    ref = CountingGGX(alpha_x=0.2, alpha_y=0.2)
    for _ in range(5):  # a loop of compare with a cold reference each time
        default_reference_cache().clear()
        brdfdiff.compare(ref, TESTS[0], resolution=SMALL, tables=store)
    assert ref.calls == 5 * counts[0]


def test_to_csv_round_trips_through_dictreader(batch, tmp_path):
    text = batch.to_csv()
    rows = list(csv.DictReader(io.StringIO(text)))
    records = batch.to_records()
    assert len(rows) == len(records) and list(rows[0]) == batch.columns
    for row, rec in zip(rows, records, strict=True):
        assert row["test"] == rec["test"] and row["surface"] == rec["surface"]
        assert int(row["index"]) == rec["index"]
        for key in (*batch.metrics, "visible_fraction"):
            if rec[key] is None:
                assert row[key] == ""
            else:
                assert float(row[key]) == rec[key] or (math.isnan(rec[key])
                                                       and math.isnan(float(row[key])))
    path = tmp_path / "batch.csv"
    assert batch.to_csv(path) is None
    assert path.read_text(encoding="utf-8") == text
    assert sorted(p.name for p in tmp_path.iterdir()) == ["batch.csv"]  # no temp file left
    buffer = io.StringIO()
    batch.to_csv(buffer)
    assert buffer.getvalue() == text
    with pytest.raises(InvalidInput, match="path_or_buffer: directory"):
        batch.to_csv(tmp_path / "missing" / "b.csv")


def test_to_pandas(batch):
    pd = pytest.importorskip("pandas")
    df = batch.to_pandas()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == batch.columns
    assert len(df) == len(batch.to_records())
    for rec, (_, row) in zip(batch.to_records(), df.iterrows(), strict=True):
        for key, value in rec.items():
            assert (value is None and pd.isna(row[key])) or row[key] == value


def test_to_pandas_without_pandas_names_it(batch, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "pandas", None)  # `import pandas` raises ImportError
    with pytest.raises(ImportError, match="pandas"):
        batch.to_pandas()


def test_bad_input_is_named(store):
    with pytest.raises(InvalidInput, match="tests: no test given"):
        brdfdiff.compare_batch(REF, [], tables=store)
    with pytest.raises(TypeError, match="tests: expected a sequence"):
        brdfdiff.compare_batch(REF, TESTS[0], tables=store)
    with pytest.raises(InvalidInput, match=r"labels: expected one label per test \(2\)"):
        brdfdiff.compare_batch(REF, TESTS[:2], labels=["a"], tables=store)
    with pytest.raises(BRDFError, match=r"^tests\[1\]"):
        brdfdiff.compare_batch(REF, [TESTS[0], {"model": "nowhere"}], tables=store)


# ---------------------------------------------------------------------------- displays
def test_repr_is_at_most_ten_lines(store, batch):
    text = repr(batch)
    assert text.startswith("BatchResult: 4 tests x 2 surfaces") and "reference" in text
    assert len(text.splitlines()) == MAX_LINES and "more rows" not in text  # 8 rows fit
    many = brdfdiff.compare_batch(REF, TESTS * 2, surfaces=["surface2", "waves"],
                                  resolution=SMALL, tables=store)
    lines = repr(many).splitlines()
    assert len(lines) == MAX_LINES and lines[-1] == \
        "  … 5 more rows (.to_records(), .to_csv(), .results[i])"  # 7 of 12 shown
    one = brdfdiff.compare_batch(REF, TESTS[:1], surfaces=["surface2"], resolution=SMALL,
                                 tables=store)
    lines = repr(one).splitlines()
    assert len(lines) == 3 and "delta_e2000" in lines[2] and "visible_fraction" in lines[2]


class Page(HTMLParser):
    """Table rows (cell texts), images (their attributes) and the text of a display."""

    def __init__(self, text: str):
        super().__init__(convert_charrefs=True)
        self.rows, self.images, self.text = [], [], []
        self._row = self._cell = None
        self._style = False
        self.feed(text)
        self.close()

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.images.append(dict(attrs))
        elif tag == "tr":
            self._row = []
        elif tag in ("td", "th"):
            self._cell = []
        self._style = tag == "style"

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._row is not None:
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr":
            self.rows.append(self._row)
            self._row = None
        self._style = False

    def handle_data(self, data):
        if not self._style:
            self.text.append(data)
            if self._cell is not None:
                self._cell.append(data)

    @property
    def plain(self) -> str:
        return "".join(self.text)


def images_by_caption(page: Page) -> dict:
    out = {}
    for img in page.images:
        src = img["src"]
        assert src.startswith("data:image/png;base64,")
        im = Image.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1], validate=True)))
        im.load()
        assert im.format == "PNG" and im.size == (int(img["width"]), int(img["height"]))
        out[img["alt"]] = im
    return out


def test_html_table_thumbnails_and_plot(batch):
    page = Page(batch._repr_html_())
    records = batch.to_records()
    rows = [r for r in page.rows if len(r) == 5 + len(batch.metrics)]
    body = [r for r in rows if r[0].isdigit()]
    assert len(body) == len(records)
    for cells, rec in zip(body, records, strict=True):
        assert int(cells[0]) == rec["index"] and cells[1] == rec["test"]
        assert cells[3] == rec["surface"]
        assert cells[4:] == [nbdisplay._num(rec[k]) for k in (*batch.metrics,
                                                               "visible_fraction")]
    images = images_by_caption(page)
    thumbs = [im for cap, im in images.items() if cap.endswith(" test")]
    assert len(thumbs) == len(records)
    assert all(max(im.size) <= nbdisplay.options.thumbnail_side // 4 for im in thumbs)
    plot = images["each metric across the tests (x: test #, one line per surface)"]
    assert plot.width > 2 * max(thumbs[0].size)
    with nbdisplay.display_options(max_bytes=30_000):
        small = batch._repr_html_()
    assert len(small.encode()) <= 30_000
    assert "left out" in small or "shrunk" in small
    with nbdisplay.display_options(max_rows=3):
        cut = Page(batch._repr_html_())
    assert "5 of 8 rows not shown" in cut.plain


def test_progress_is_logged_per_test(store, caplog):
    with caplog.at_level(logging.DEBUG, logger="brdfdiff"):
        brdfdiff.compare_batch(REF, TESTS, resolution=SMALL, tables=store, progress=False,
                               labels=["a", "b", "c"])
    lines = [r.getMessage() for r in caplog.records if r.name == "brdfdiff"]
    assert "comparing tests: 3 tests" in lines
    steps = [m for m in lines if re.match(r"comparing tests: \d/3 ", m)]
    assert [s.split()[2] for s in steps] == ["1/3", "2/3", "3/3"]
    assert "a" in steps[0] and "b" in steps[1] and "c" in steps[2]
    assert any(m.startswith("comparing tests: done in") for m in lines)


# -------------------------------------------------------------------------------- the CLI
def test_cli_summary_table_rows_equal_the_json(tables_dir, tmp_path):
    js = tmp_path / "many.json"
    env = dict(os.environ, BRDFDIFF_TABLES=str(tables_dir))
    r = subprocess.run([sys.executable, "-m", "brdfdiff.cli", "compare", json.dumps(REF),
                        *(json.dumps(t) for t in TESTS), "--resolution", "160x120",
                        "--surface", "surface2", "--surface", "waves", "--json", str(js)],
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    doc = json.loads(js.read_text())
    records = doc["summary"]
    assert len(records) == 3 * 2 and len(doc["results"]) == 3
    out = r.stdout
    assert out.index("== summary") > out.rindex("== TEST 3")  # after the per-test blocks
    lines = out[out.index("== summary"):].splitlines()[1:]
    head = re.split(r"\s{2,}", lines[0].strip())
    metrics = list(doc["results"][0]["surfaces"]["surface2"]["metrics"])
    assert head == ["#", "test", "surface", *metrics, "visible_fraction"]
    body = [re.split(r"\s{2,}", line.strip()) for line in lines[2:2 + len(records)]]
    for cells, rec in zip(body, records, strict=True):
        assert int(cells[0]) == rec["index"] + 1  # as in "== TEST k"
        assert rec["test"].startswith(cells[1].rstrip("…"))
        assert cells[2] == rec["surface"]
        assert cells[3:] == [num(rec[k]) for k in (*metrics, "visible_fraction")]
        single = doc["results"][rec["index"]]["surfaces"][rec["surface"]]
        assert {k: rec[k] for k in metrics} == single["metrics"]
        assert rec["visible_fraction"] == single["blind_spot"]["visible_fraction"]
