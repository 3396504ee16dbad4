"""Short plain-text forms (``repr()`` and IPython's ``text/plain``, :mod:`brdfdiff.reprs`) of
results, tables, gate reports and BRDFs: at most 10 lines, under 1,000 characters, and the
headline figures equal to the object's own values.  Built from real compares on 64 x 48
tables, built once for the module."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from IPython.lib.pretty import pretty

import brdfdiff
from brdfdiff.api import UserBRDF
from brdfdiff.brdf import load_brdf, parse_material, write_grid
from brdfdiff.brdf.models import GGX, MODELS, Lambert
from brdfdiff.notebook.html import brdf_label
from brdfdiff.reprs import num
from brdfdiff.table_store import TableStore

RES = (64, 48)
GGX_A = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}
GGX_B = {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}}


@pytest.fixture(scope="module")
def store(tmp_path_factory) -> TableStore:
    return TableStore(tmp_path_factory.mktemp("repr-tables"))


@pytest.fixture(scope="module")
def result(store):
    """GGX 0.2 against 0.3 on surface2 and a two-view stack, with FLIP."""
    return brdfdiff.compare(GGX_A, GGX_B, surfaces=["surface2", "surface2-stack2"],
                            metrics=["delta_e2000", "ssim", "flip", "psnr"],
                            resolution=RES, tables=store)


def short_forms(obj) -> list[str]:
    """``repr(obj)`` and IPython's pretty form, each checked to be short."""
    forms = [repr(obj), pretty(obj)]
    for text in forms:
        lines = text.splitlines()
        assert 1 <= len(lines) <= 10, text
        assert len(text) < 1000, text
        assert "array(" not in text and "\n\n" not in text, text
    assert forms[0] == forms[1]  # IPython shows the same short form
    return forms


# ------------------------------------------------------------------------------- results
def test_compare_result_names_the_pair_and_each_surfaces_headline_metrics(result):
    for text in short_forms(result):
        lines = text.splitlines()
        assert lines[0] == "CompareResult: 2 surfaces"
        assert f"reference  {brdf_label(result.reference)}" in text
        assert f"test       {brdf_label(result.test)}" in text
        for name, s in result.surfaces.items():
            (line,) = [ln for ln in lines if ln.split()[0] == name]
            m = s.metrics
            for key in ("delta_e2000", "ssim", "flip"):
                assert f"{key} {m[key]:.4g}" in line, (key, line)
            assert f"visible_fraction {s.blind_spot.visible_fraction:.4g}" in line
            t = s.table
            assert f"{t['width']}x{t['height']}" in line
        assert "64x48 x2  " in next(ln for ln in lines if "surface2-stack2" in ln)


def test_compare_result_with_many_surfaces_stays_at_ten_lines(result):
    s = result.surfaces["surface2"]
    many = replace(result, surfaces={f"copy{k}": s for k in range(14)})
    (text, _) = short_forms(many)
    lines = text.splitlines()
    assert len(lines) == 10 and lines[0] == "CompareResult: 14 surfaces"
    assert "… 8 more surfaces" in lines[-1]  # 2 label lines + 6 surfaces shown
    assert f"delta_e2000 {s.metrics['delta_e2000']:.4g}" in lines[3]


def test_compare_result_without_blind_spot_or_flip(store):
    r = brdfdiff.compare(GGX_A, GGX_B, surfaces=["surface2"], resolution=RES, tables=store,
                         blind_spot=False)
    (text, _) = short_forms(r)
    m = r.surfaces["surface2"].metrics
    assert f"delta_e2000 {m['delta_e2000']:.4g}  ssim {m['ssim']:.4g}" in text
    assert "visible_fraction" not in text and "flip" not in text


def test_surface_result_lists_its_metrics_and_blind_spot(result):
    s = result.surfaces["surface2"]
    for text in short_forms(s):
        assert text.splitlines()[0] == (f"SurfaceResult surface2: 64x48, "
                                        f"{s.table['lit_pixels']:,} lit pixels")
        for k, v in s.metrics.items():
            assert f"{k} {num(v)}" in text
        assert f"visible_fraction {s.blind_spot.visible_fraction:.4g}" in text
        assert f"domain_error {s.blind_spot.domain_error:.4g}" in text
    stack = result.surfaces["surface2-stack2"]
    (text, _) = short_forms(stack)
    assert text.startswith("SurfaceResult surface2-stack2: 64x48, 2 views, ")


# -------------------------------------------------------------------------------- tables
def test_table_names_size_surface_coverage_and_lit_pixels(store):
    table = brdfdiff.load_table("surface2", RES, tables=store)
    assert len(repr(table.attrs)) > 1000  # what the dataclass repr dumped (with the arrays)
    lit = int(np.count_nonzero(table.data["mask"] == 1))
    for text in short_forms(table):
        assert text.splitlines()[0] == (f"LoadedTable surface2: 64x48, surface "
                                        f"{table.attrs['surface']}, {lit:,} lit pixels")
        assert f"coverage_4d {100 * table.attrs['coverage_4d']:.1f} %" in text
        assert f"coverage_iso {100 * table.attrs['coverage_iso']:.1f} %" in text
        assert str(table.path) in text and table.digest[:16] in text


def test_stack_names_views_union_and_each_views_coverage(store):
    stack = brdfdiff.load_table("surface2-stack2", RES, tables=store)
    lits = [int(np.count_nonzero(v.data["mask"] == 1)) for v in stack.views]
    for text in short_forms(stack):
        lines = text.splitlines()
        assert lines[0] == (f"StackTable surface2-stack2: 2 views of 64x48, surface surface2, "
                            f"{sum(lits):,} lit pixels")
        assert f"coverage_4d {100 * stack.attrs['coverage_4d']:.1f} %" in lines[1]
        for k, v in enumerate(stack.views):
            assert (f"  view {k}: coverage_4d {100 * v.attrs['coverage_4d']:.1f} %  coverage_iso "
                    f"{100 * v.attrs['coverage_iso']:.1f} %  {lits[k]:,} lit pixels") in lines


# ---------------------------------------------------------------------------- gate report
def test_gate_report_gives_status_exit_code_and_pair_counts(store):
    from brdfdiff.gate.config import GateConfig
    from brdfdiff.gate.pairing import single_pair
    from brdfdiff.gate.runner import run_gate
    from brdfdiff.gate.thresholds import Rules

    rules = Rules(fail_above={"delta_e2000": 0.5})
    opts = {"surfaces": ("surface2",), "resolution": RES, "rules": rules}
    pairs = (single_pair(json.dumps(GGX_A), json.dumps(GGX_A), "same", opts),
             single_pair(json.dumps(GGX_A), json.dumps(GGX_B), "too far", opts))
    report = run_gate(GateConfig(pairs=pairs), want_images=True,
                      tables_dir=str(store.directory))
    assert report.status == "fail" and report.exit_code == 1
    for text in short_forms(report):
        lines = text.splitlines()
        assert lines[0].startswith("GateReport FAIL, exit code 1: 2 pair(s): 1 passed, "
                                   "0 warned, 1 failed; 2 case(s) in ")
        far = report.pairs[1].surfaces[0]
        (check,) = far.failures
        assert lines[1] == f"  FAIL  too far  surface2: {check.message}"
        assert f"{far.metrics['delta_e2000']:.4g}" in lines[1]
        same = report.pairs[0].surfaces[0].metrics
        assert lines[2].startswith("  pass  same  surface2 delta_e2000 "
                                   f"{num(same['delta_e2000'])}")
    # many pairs: still ten lines, the failing first
    many = replace(report, pairs=[report.pairs[0]] * 20 + [report.pairs[1]])
    (text, _) = short_forms(many)
    lines = text.splitlines()
    assert "21 pair(s): 20 passed, 0 warned, 1 failed" in lines[0]
    assert lines[1].startswith("  FAIL  too far") and lines[-1] == "  … 13 more pairs"
    # a pair outcome no longer dumps its images
    assert "reference_display" not in repr(report.pairs[1].surfaces[0])


# ---------------------------------------------------------------------------------- BRDFs
@pytest.mark.parametrize("model", sorted(MODELS))
def test_analytic_brdf_shows_model_and_parameters(model):
    brdf = MODELS[model]()
    for text in short_forms(brdf):
        assert text.startswith(f"<{type(brdf).__name__} {model}(")
        for k, v in brdf.params.items():
            shown = f"[{', '.join(f'{x:g}' for x in v)}]" if isinstance(v, tuple) else f"{v:g}"
            assert f"{k}={shown}" in text, (k, text)


def test_lobe_sum_user_and_measured_brdfs(tmp_path):
    ggx = GGX(alpha_x=0.2, alpha_y=0.35)
    (text, _) = short_forms(ggx)
    assert text == "<GGX ggx(alpha_x=0.2, alpha_y=0.35, f0=[0.04, 0.04, 0.04])>"

    mat = parse_material({"lobes": [{"model": "lambert", "params": {"albedo": 0.5}}, GGX_A]})
    (text, _) = short_forms(mat)
    lines = text.splitlines()
    assert lines == ["<LobeSum lambert+ggx: 2 lobes>",
                     "  <Lambert lambert(albedo=[0.5, 0.5, 0.5])>",
                     "  <GGX ggx(alpha_x=0.2, alpha_y=0.2, f0=[0.04, 0.04, 0.04])>"]

    def decoder(theta_i, phi_i, theta_o, phi_o):
        return np.full((len(theta_i), 3), 0.1)

    user = UserBRDF(decoder, "decoder", "test")
    (text, _) = short_forms(user)
    assert text == (f"<UserBRDF decoder: test, function {__name__}."
                    "test_lobe_sum_user_and_measured_brdfs.<locals>.decoder>")
    assert user._isotropy is None  # the repr ran no rotation test

    path = tmp_path / "tabulated.h5"
    write_grid(path, Lambert(albedo=[0.5, 0.4, 0.3]), theta_i=np.linspace(0, np.pi / 2, 4),
               theta_v=np.linspace(0, np.pi / 2, 4), phi_i=np.arange(4) * np.pi / 2,
               phi_v=np.arange(4) * np.pi / 2)
    grid = load_brdf(str(path))
    (text, _) = short_forms(grid)
    assert text.startswith(f"<{type(grid).__name__} {grid.format} file tabulated.h5, ")
    assert f"{grid.size_bytes:,} bytes" in text and grid.sha256[:12] in text


def test_a_brdf_without_describe_shows_its_name():
    from brdfdiff.brdf import BRDF

    class Custom(BRDF):
        name = "custom"

        def evaluate(self, theta_i, phi_i, theta_o, phi_o):
            return np.zeros((len(theta_i), 3), np.float32)

    (text, _) = short_forms(Custom())
    assert text == "<Custom 'custom'>"
