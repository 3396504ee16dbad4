"""Rich displays in notebooks (``brdfdiff.notebook``): the example notebook executed in a fresh
kernel, and the HTML of each display: its numbers, its images, its byte budget, its escaping."""

from __future__ import annotations

import base64
import io
import math
import warnings
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import brdfdiff
import brdfdiff.notebook.html as nbdisplay
from brdfdiff.api import UserBRDF
from brdfdiff.errors import InvalidInput
from brdfdiff.notebook.results import _thumb_map
from brdfdiff.table_store import TableStore

SMALL = (160, 120)
NOTEBOOK = Path(__file__).resolve().parents[2] / "examples" / "compare-a-fit.ipynb"
GGX_A = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}
GGX_B = {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}}
LAMBERT = {"model": "lambert", "params": {"albedo": [0.5, 0.4, 0.3]}}
PNG_URI = "data:image/png;base64,"


@pytest.fixture(scope="module")
def tables_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("notebook-tables")


@pytest.fixture(scope="module")
def store(tables_dir) -> TableStore:
    return TableStore(tables_dir)


@pytest.fixture(scope="module")
def pair_result(store):
    """GGX 0.2 against 0.3 on surface2 and waves, with two maps."""
    return brdfdiff.compare(GGX_A, GGX_B, surfaces=["surface2", "waves"],
                            maps=["delta_e2000", "flip"], resolution=SMALL, tables=store)


# ---------------------------------------------------------------------------------- parsing
class Page(HTMLParser):
    """Checks that tags nest and close, and collects images, table rows and text."""

    VOID = {"img", "br", "hr", "meta", "input", "link", "wbr", "col", "source"}

    def __init__(self, text: str):
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.errors: list[str] = []
        self.images: list[dict] = []
        self.rows: list[list[str]] = []
        self._row: list[str] | None = None
        self._cell: list[str] | None = None
        self.text: list[str] = []
        self.tags: list[str] = []
        self.feed(text)
        self.close()
        if self.stack:
            self.errors.append(f"unclosed: {self.stack}")

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        if tag == "img":
            self.images.append(dict(attrs))
        elif tag not in self.VOID:
            self.stack.append(tag)
        if tag == "tr":
            self._row = []
        elif tag in ("td", "th"):
            self._cell = []

    def handle_startendtag(self, tag, attrs):
        self.handle_starttag(tag, attrs)
        if tag not in self.VOID:
            self.stack.pop()

    def handle_endtag(self, tag):
        if tag in self.VOID:
            return
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.stack[-1:] or 'nothing'}")
            return
        self.stack.pop()
        if tag in ("td", "th") and self._row is not None and self._cell is not None:
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.rows.append(self._row)
            self._row = None

    def handle_data(self, data):
        if self.stack and self.stack[-1] == "style":
            return
        self.text.append(data)
        if self._cell is not None:
            self._cell.append(data)

    @property
    def plain(self) -> str:
        return "".join(self.text)


def parse(text: str) -> Page:
    page = Page(text)
    assert not page.errors, page.errors
    return page


def png_of(img: dict) -> Image.Image:
    src = img["src"]
    assert src.startswith(PNG_URI), src[:40]
    data = base64.b64decode(src[len(PNG_URI):], validate=True)
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    im = Image.open(io.BytesIO(data))
    im.load()
    assert im.format == "PNG"
    assert (im.width, im.height) == (int(img["width"]), int(img["height"]))
    return im


def images_by_caption(page: Page) -> dict:
    return {img["alt"]: png_of(img) for img in page.images}


def metric_rows(page: Page) -> list[dict]:
    """The metric tables' rows: {"metric", "value", "better"} per row, in order."""
    return [{"metric": r[0], "value": r[1], "better": r[2]} for r in page.rows
            if len(r) >= 3 and r[2] in ("lower ↓", "higher ↑", "–")]


# --------------------------------------------------------------------------- the notebook
def test_stored_notebook_has_no_outputs():
    import nbformat

    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(c.outputs == [] and c.execution_count is None for c in code)
    assert nb.metadata.kernelspec.name == "python3"
    assert any("parameters" in c.metadata.get("tags", []) for c in code)


def test_notebook_runs_in_a_fresh_kernel_and_shows_tables_and_images(tables_dir):
    """The example executed from a fresh python3 kernel (nbclient, ipykernel): every cell runs,
    and the rich displays come out as HTML tables with inline PNG images."""
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.read(NOTEBOOK, as_version=4)
    at = next(i for i, c in enumerate(nb.cells) if "parameters" in c.metadata.get("tags", []))
    # papermill's convention: a cell after the parameters sets them (the module's tables)
    nb.cells.insert(at + 1, nbformat.v4.new_code_cell(f"TABLES = {str(tables_dir)!r}"))
    client = NotebookClient(nb, timeout=180, kernel_name="python3",
                            resources={"metadata": {"path": str(tables_dir)}})
    client.execute()
    htmls, errors = [], []
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            if out.output_type == "error":
                errors.append(f"{out.ename}: {out.evalue}")
            html = out.get("data", {}).get("text/html")
            if html:
                htmls.append(html)
    assert not errors, errors
    assert len(htmls) >= 7, len(htmls)
    kinds = ["MERLBRDF", "UserBRDF", "CompareResult", "brdfdiff check", "LoadedTable"]
    for kind in kinds:
        assert any(kind in h for h in htmls), kind
    assert all("<table" in h for h in htmls)
    pages = [parse(h) for h in htmls]
    images = [img for p in pages for img in p.images]
    assert len(images) >= 20
    for img in images:
        png_of(img)
    # the last display ran under display_options(max_bytes=150_000)
    assert len(htmls[-1].encode()) <= 150_000
    assert "to keep this display within 150,000 bytes" in pages[-1].plain
    assert all(len(h.encode()) <= nbdisplay.options.max_bytes for h in htmls)


# --------------------------------------------------------------------------- comparisons
def test_identical_brdfs_show_zero_delta_e_and_unit_ssim(store):
    result = brdfdiff.compare(GGX_A, GGX_A, surfaces="surface2", resolution=SMALL,
                              maps=["delta_e2000"], tables=store)
    page = parse(result._repr_html_())
    rows = {r["metric"]: r for r in metric_rows(page)}
    assert rows["delta_e2000"]["value"] == "0"
    assert rows["delta_e2000"]["better"] == "lower ↓"
    assert rows["ssim"]["value"] == "1"
    assert rows["ssim"]["better"] == "higher ↑"
    assert rows["psnr"]["value"] == "inf"
    # no difference: the blind-spot report says why there is no share, and draws no picture
    reason = result.surfaces["surface2"].blind_spot.reason
    assert reason and reason in page.plain
    captions = [img["alt"] for img in page.images]
    assert captions == ["surface2: reference", "surface2: test", "surface2: delta_e2000 map"]


def test_compare_display_metrics_maps_and_blind_spot(pair_result):
    from brdfdiff.metrics.directions import DEFAULT_WARN_VISIBLE_FRACTION, direction

    with nbdisplay.display_options(thumbnail_side=80):
        html = pair_result._repr_html_()
    page = parse(html)
    # one metrics row per value, in order, each with the gate's direction
    rows = metric_rows(page)
    expected = [(s, k, v) for s in pair_result.surfaces.values() for k, v in s.metrics.items()]
    assert [r["metric"] for r in rows] == [k for _, k, _ in expected]
    for r, (_, key, value) in zip(rows, expected, strict=True):
        assert r["value"] == f"{value:.4g}"
        assert r["better"] == {"lower": "lower ↓", "higher": "higher ↑"}[direction(key)]
    # thumbnails: both renders, the two maps and the blind spot of each surface
    pics = images_by_caption(page)
    assert len(pics) == 10
    for name in ("surface2", "waves"):
        assert pics[f"{name}: reference"].size == (80, 60)  # 160x120 reduced by 2
        assert pics[f"{name}: test"].size == (80, 60)
        for m in ("delta_e2000", "flip"):
            assert pics[f"{name}: {m} map"].size == (80 + 70, 120)  # map_heatmap's bar
        report = pair_result.surfaces[name].blind_spot
        assert report.domain == "isotropic"
        assert pics[f"{name}: blind spot (difference seen blue, unseen orange)"].size == (85, 26)
    # the thumbnail is the display image, reduced: its mean matches the image's
    ref = np.asarray(pics["surface2: reference"], np.float64) / 255
    full = pair_result.surfaces["surface2"].reference_display
    assert abs(ref.mean() - float(np.mean(full))) < 2e-3
    # the blind-spot share and the CLI's warning, exactly where the share is below one half
    text = page.plain
    warnings_shown = text.count("most of this difference lies where the surface does not look")
    below = [s.blind_spot.visible_fraction < DEFAULT_WARN_VISIBLE_FRACTION
             for s in pair_result.surfaces.values()]
    assert warnings_shown == sum(below)
    for s in pair_result.surfaces.values():
        assert f"{100 * s.blind_spot.visible_fraction:.1f} %" in text
        for region in s.blind_spot.unseen_regions:
            assert region["description"] in text
    # a single surface shows alone, and the default display fits the default budget
    alone = parse(pair_result.surfaces["waves"]._repr_html_())
    assert "SurfaceResult" in alone.plain and len(alone.images) == 5
    assert len(pair_result._repr_html_().encode()) <= 1_000_000


def test_stack_surface_shows_each_view(store):
    result = brdfdiff.compare(GGX_A, GGX_B, surfaces="surface2-stack2", resolution=SMALL,
                              tables=store)
    page = parse(result._repr_html_())
    head = next(r for r in page.rows if r[:3] == ["metric", "value", "better"])
    assert head[3:] == ["view 0", "view 1"]
    s = result.surfaces["surface2-stack2"]
    row = next(r for r in page.rows if r[0] == "delta_e2000")
    assert row[3:] == [f"{v['delta_e2000']:.4g}" for v in s.views]
    pics = images_by_caption(page)
    assert pics["surface2-stack2: reference"].size == (160, 240)  # two views, stacked


# ---------------------------------------------------------------------------- the budget
def test_byte_budget_shrinks_thumbnails_then_drops_images(pair_result):
    full = pair_result._repr_html_()
    page = parse(full)
    assert "to keep this display within" not in page.plain
    assert len(page.images) == 10
    sizes = {img["alt"]: png_of(img).size for img in page.images}

    # a budget a third of that: every image stays, smaller
    budget = len(full.encode()) // 3
    with nbdisplay.display_options(max_bytes=budget):
        small = pair_result._repr_html_()
    assert len(small.encode()) <= budget
    page = parse(small)
    assert "Thumbnails shrunk to" in page.plain and "left out" not in page.plain
    assert len(page.images) == 10
    for img in page.images:
        w, h = png_of(img).size
        assert w * h < sizes[img["alt"]][0] * sizes[img["alt"]][1]

    # budgets for some of the images at the smallest side: maps go first, then the blind
    # spot pictures, renders last (later surfaces before earlier ones)
    text_only = len(_without_images(full).encode())
    # the images' sizes at the smallest side: room for all but the maps, then for the first
    # surface's two renders alone
    with nbdisplay.display_options(thumbnail_side=nbdisplay.options.min_thumbnail_side):
        smallest = parse(pair_result._repr_html_())
    at_min = {img["alt"]: len(img["src"]) + 200 for img in smallest.images}
    no_maps = sum(v for k, v in at_min.items() if not k.endswith(" map"))
    first_renders = at_min["surface2: reference"] + at_min["surface2: test"]
    smallest_map = min(v for k, v in at_min.items() if k.endswith(" map"))
    slack = min(1500, smallest_map // 2)  # the note saying what was left out, and markup
    for extra, left_out in ((no_maps + slack, " map"),
                            (first_renders + slack,
                             (" map", "orange)", "waves: reference", "waves: test"))):
        budget = text_only + extra
        with nbdisplay.display_options(max_bytes=budget):
            tiny = pair_result._repr_html_()
        assert len(tiny.encode()) <= budget
        page = parse(tiny)
        kept = [img["alt"] for img in page.images]
        assert 0 < len(kept) < 10
        assert f"{10 - len(kept)} of 10 image(s) left out" in page.plain
        assert all(c.endswith(left_out) for c in sizes if c not in kept), (extra, kept)
        assert "surface2: reference" in kept
        dropped = [c for c in sizes if c not in kept]
        if any(c.endswith((": reference", ": test")) for c in dropped):
            assert not any(c.endswith((" map", "orange)")) for c in kept)
        for img in page.images:
            assert max(png_of(img).size) <= 150  # at the smallest side (map: + the bar)

    # below the text alone: no image, and the display says the text is over the limit
    with nbdisplay.display_options(max_bytes=100):
        bare = pair_result._repr_html_()
    page = parse(bare)
    assert page.images == [] and "the text alone is over that size" in page.plain


def _without_images(html: str) -> str:
    import re

    return re.sub(r"<figure.*?</figure>", "", html)


def test_set_display_checks_and_restores():
    before = nbdisplay.set_display(thumbnail_side=100)
    try:
        assert nbdisplay.options.thumbnail_side == 100
        with nbdisplay.display_options(max_bytes=5000, thumbnail_side=64):
            assert (nbdisplay.options.max_bytes, nbdisplay.options.thumbnail_side) == (5000, 64)
        assert nbdisplay.options.thumbnail_side == 100
        assert nbdisplay.options.max_bytes == before.max_bytes
    finally:
        nbdisplay.set_display(thumbnail_side=before.thumbnail_side)
    for bad in ({"max_bytes": 0}, {"thumbnail_side": "big"}, {"max_rows": True},
                {"min_thumbnail_side": 2.5}):
        with pytest.raises(InvalidInput, match=next(iter(bad))):
            nbdisplay.set_display(**bad)


# ------------------------------------------------------------------------------ escaping
EVIL = "<script>alert('x')</script>"


def test_text_is_escaped(store):
    user = UserBRDF(lambda ti, pi, to, po: np.full((len(ti), 3), 0.1), EVIL)
    for html in (user._repr_html_(),
                 brdfdiff.compare(LAMBERT, user, surfaces="sphere", resolution=SMALL,
                                  tables=store)._repr_html_()):
        assert "<script>" not in html
        assert "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt;" in html
        page = parse(html)
        assert "script" not in page.tags
        assert EVIL in page.plain  # shown as text
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from brdfdiff.testing import assert_brdf_close

        report = assert_brdf_close(GGX_A, GGX_A, surfaces="sphere", resolution=SMALL,
                                   store=store, name=EVIL)
    html = report._repr_html_()
    assert "<script>" not in html and EVIL in parse(html).plain


# ---------------------------------------------------------------------------------- gate
def test_gate_report_verdict_table(store):
    from brdfdiff.testing import assert_brdf_close

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        report = assert_brdf_close(GGX_A, {"model": "ggx", "params": {"alpha_x": 0.22,
                                                                      "alpha_y": 0.22}},
                                   surfaces=["surface2", "waves"], resolution=SMALL,
                                   fail_above={"delta_e2000": 3.0}, fail_below="ssim=0.9",
                                   store=store, name="fit")
    page = parse(report._repr_html_())
    header = ["pair", "surface", "metric", "value", "limit", "rule", "status"]
    assert header in page.rows
    rows = [r for r in page.rows if len(r) == 7 and r != header]
    expected = [[p.pair.name, s.surface, c.metric, f"{c.value:.4g}", f"{c.threshold:.4g}",
                 c.rule, "pass" if c.passed else c.severity] for p, s in report.cases()
                for c in s.checks]
    assert rows == expected
    assert {r[2] for r in rows} == {"delta_e2000", "ssim", "visible_fraction"}
    assert f"brdfdiff check: {report.status.upper()}" in page.plain

    with nbdisplay.display_options(max_rows=2):
        page = parse(report._repr_html_())
    rows = [r for r in page.rows if len(r) == 7 and r != header]
    assert len(rows) == 2 and f"{len(expected) - 2} of {len(expected)} rows not shown" in \
        page.plain
    not_passing = [r for r in expected if r[-1] != "pass"]
    assert all(r in rows for r in not_passing[:2])  # failing and warning rows first


def test_gate_report_shows_the_images_of_failing_cases(tables_dir):
    import json

    from brdfdiff.gate.config import GateConfig
    from brdfdiff.gate.pairing import single_pair
    from brdfdiff.gate.runner import run_gate
    from brdfdiff.gate.thresholds import Rules

    rules = Rules(fail_above={"delta_e2000": 0.5})
    pair = single_pair(json.dumps(GGX_A), json.dumps(GGX_B), "too far",
                       {"surfaces": ("sphere",), "resolution": SMALL, "rules": rules})
    report = run_gate(GateConfig(pairs=(pair,)), want_images=True, tables_dir=str(tables_dir))
    assert report.status == "fail"
    page = parse(report._repr_html_())
    pics = images_by_caption(page)
    assert set(pics) == {"too far sphere: reference", "too far sphere: test",
                         "too far sphere: delta_e2000 map"}
    assert pics["too far sphere: reference"].size == (160, 120)
    assert "delta_e2000 = " in page.plain  # the failed check's message


# -------------------------------------------------------------------------------- tables
def test_table_and_stack_displays(store):
    table = brdfdiff.load_table("surface2", SMALL, tables=store)
    page = parse(table._repr_html_())
    attrs = dict(r for r in page.rows if len(r) == 2)
    assert attrs["name"] == "surface2" and attrs["size"] == "160×120"
    assert attrs["coverage_4d"].startswith(f"{100 * table.attrs['coverage_4d']:.1f} %")
    assert attrs["coverage_iso"].startswith(f"{100 * table.attrs['coverage_iso']:.1f} %")
    assert attrs["dark_fraction"] == f"{table.attrs['dark_fraction']:.4g}"
    lit = int(np.count_nonzero(table.data["mask"] == 1))
    assert f"{lit:,} lit" in attrs["pixels"]
    assert attrs["content digest"] == table.digest
    pics = images_by_caption(page)
    assert pics["surface2: onion-slice coverage"].size == (338, 338)  # 169 cells, twice
    assert pics["surface2: isotropic coverage"].size == (338, 104)
    mask = np.asarray(pics["surface2: mask"])
    assert mask.shape == (120, 160, 3)
    # the mask picture has the lit colour exactly at the lit pixels
    assert (np.all(mask == (242, 209, 107), axis=2) == (table.data["mask"] == 1)).all()
    # the onion picture is dark grey exactly at the unseen cells (as many as the coverage says)
    onion = np.asarray(pics["surface2: onion-slice coverage"])[::2, ::2]
    unseen = np.all(onion == (40, 40, 40), axis=2)
    assert unseen.sum() == round((1 - table.attrs["coverage_4d"]) * 13 ** 4)

    stack = brdfdiff.load_table("surface2-stack2", SMALL, tables=store)
    page = parse(stack._repr_html_())
    assert "StackTable" in page.plain
    views = [r for r in page.rows if len(r) == 5 and r[0] in ("0", "1")]
    assert [r[1] for r in views] == [f"{100 * v.attrs['coverage_4d']:.1f} %"
                                     for v in stack.views]
    pics = images_by_caption(page)
    assert pics["surface2-stack2: mask"].size == (160, 240)
    assert len(pics) == 3


# -------------------------------------------------------------------------------- BRDFs
def _luminance(im: Image.Image) -> np.ndarray:
    a = np.asarray(im, np.float64)
    return a @ np.array([0.2126, 0.7152, 0.0722])


@pytest.mark.parametrize("spec", [GGX_A, LAMBERT], ids=["ggx", "lambert"])
def test_brdf_display_has_a_sphere_and_the_plane_of_incidence(spec):
    brdf = brdfdiff.parse_brdf(spec)
    page = parse(brdf._repr_html_())
    attrs = dict(r for r in page.rows if len(r) == 2)
    assert attrs["model"] == spec["model"]
    assert attrs["isotropic"] == "yes (parameters)"
    pics = images_by_caption(page)
    sphere = pics[f"{brdf.name}: sphere"]
    plane = pics[f"{brdf.name}: plane of incidence"]
    assert sphere.size == (256, 256) and plane.size == (384, 256)
    y = _luminance(sphere)
    c = (np.arange(256) + 0.5) / 128 - 1
    inside = (c[None, :] ** 2 + c[:, None] ** 2) < 0.95
    # lit from the upper left: the brightest pixel there, the lower right dark
    row, col = np.unravel_index(np.argmax(np.where(inside, y, -1)), y.shape)
    assert row < 128 and col < 128
    assert y[200, 200] < 0.2 * y[row, col]
    assert np.ptp(_luminance(plane)) > 100  # curves drawn


def test_brdf_display_of_a_broken_user_brdf_says_why():
    broken = UserBRDF(lambda ti, pi, to, po: np.zeros(len(ti)), "broken", isotropic=False)
    page = parse(broken._repr_html_())
    assert page.images == []
    assert "No picture: evaluate failed" in page.plain and "expected" in page.plain


def test_brdf_display_of_a_brdf_failing_only_at_grazing_angles_says_why():
    # finite at the probe direction, non-finite past theta_o 1.4 rad: the sphere and the
    # plane of incidence meet the bad values; the display says so instead of raising
    def grazing(ti, pi, to, po):
        out = np.full((len(ti), 3), 0.1)
        out[to > 1.4] = np.inf
        return out

    page = parse(UserBRDF(grazing, "grazing", isotropic=False)._repr_html_())
    assert "No picture (grazing: sphere)" in page.plain or \
        "No picture (grazing: plane of incidence)" in page.plain
    assert "non-finite" in page.plain


def test_numbers_are_formatted_like_the_cli():
    assert [nbdisplay._num(v) for v in (0.0, -0.0, 1.0, 0.99999994, math.inf, math.nan,
                                        1234.5678, None)] == \
        ["0", "0", "1", "1", "inf", "nan", "1235", "–"]


def test_map_thumbnails_keep_the_full_maps_colour_range():
    # one hot pixel: block-averaging halves its value; the thumbnail's colours still follow
    # the full map's range (as the full-size PNG's do), not the averaged copy's
    from brdfdiff.maps import map_heatmap

    m = np.ones((64, 64), np.float32)
    m[10, 10] = 10.0
    thumb = _thumb_map("delta_e2000", m, 32)
    reduced = m.reshape(32, 2, 32, 2).mean(axis=(1, 3))
    assert reduced.max() < 10.0
    np.testing.assert_array_equal(thumb, map_heatmap("delta_e2000", reduced, data_range=(1, 10)))
    own = map_heatmap("delta_e2000", reduced)  # what it drew before: its own maximum on top
    assert not np.array_equal(thumb[5, 5], own[5, 5])
