"""Missing measurements: pixels whose lookup hits a missing MERL bin are left out, not filled.

Real files written by our own writer (:func:`brdfdiff.brdf.write_merl`), then some bins set
negative (MERL's "missing" marker): the grazing bins the lit pixels of surface2 hit, as a
measurement that misses grazing angles.  The expected counts and maxima are computed here from
the bins the lit pixels look up and from the result's own arrays.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdfdiff.brdf import parse_material, read_merl, read_utia, write_merl, write_utia
from brdfdiff.brdf.measured.merl import _merl_bins
from brdfdiff.cli import main
from brdfdiff.cli.compare import format_table
from brdfdiff.engine import compare, missing_pixels
from brdfdiff.gate.checks import evaluate_missing
from brdfdiff.imageio import read_exr, read_png
from brdfdiff.maps import NO_DATA_RGB, write_maps
from brdfdiff.metrics import MetricContext, compute_metrics
from brdfdiff.reference_cache import ReferenceCache
from brdfdiff.shading import shade
from brdfdiff.table_store import TableStore

ISO = {"lobes": [{"model": "lambert", "params": {"albedo": [0.3, 0.2, 0.1]}},
                 {"model": "ggx", "params": {"alpha_x": 0.15, "alpha_y": 0.15, "f0": 0.04}}]}
SURFACE, SIZE = "surface2", (160, 120)
METRICS = ["rmse", "psnr", "delta_e2000", "ssim", "c_ssim", "flip"]


@pytest.fixture(scope="module")
def store():
    return TableStore()


@pytest.fixture(scope="module")
def st(store):
    return store.shading(SURFACE, SIZE)


def _raw(path):
    data = path.read_bytes()
    return data[:12], np.frombuffer(data, "<f8", offset=12).reshape(3, 90, 90, 180).copy()


def _write_raw(path, header, raw):
    path.write_bytes(header + raw.astype("<f8").tobytes())
    return path


def _lit_bins(st, n_phi_d=180):
    """The table row each lit pixel looks up (the reader's own bin arithmetic)."""
    n = st.index.size
    bins = np.empty(n, np.int32)
    _merl_bins(st.theta_i, st.phi_i, st.theta_v, st.phi_v, 0, n, n_phi_d, bins)
    return bins


@pytest.fixture(scope="module")
def files(tmp_path_factory, st):
    """``full``: no missing bin; ``holes``: the bins of the grazing lit pixels (theta_v > 80
    deg) set missing (-1), as the other bins the writer stores below the horizon are."""
    d = tmp_path_factory.mktemp("merl")
    write_merl(d / "written.binary", parse_material(ISO))
    header, raw = _raw(d / "written.binary")
    full = np.where(raw < 0, 0.0, raw)
    bins = _lit_bins(st)
    grazing = np.unique(bins[(st.theta_v > np.radians(80.0)) & (bins >= 0)])
    holes = full.reshape(3, -1).copy()
    holes[:, grazing] = -1.0
    # one channel only on a few more bins: a bin is missing when any channel is
    ordinary = np.unique(bins[(st.theta_v < np.radians(30.0)) & (bins >= 0)])[:5]
    holes[1, ordinary] = -1.0
    return {"full": _write_raw(d / "full.binary", header, full),
            "holes": _write_raw(d / "holes.binary", header, holes.reshape(raw.shape)),
            "dir": d}


def _expected_missing(path, st):
    """The lit pixels whose bin has a negative channel in the file: flat image indices."""
    _, raw = _raw(path)
    missing_bin = (raw.reshape(3, -1) < 0).any(axis=0)
    bins = _lit_bins(st)
    hit = (bins >= 0) & missing_bin[np.maximum(bins, 0)]
    return np.sort(st.index[hit])


def test_missing_samples_marks_the_lookups_of_missing_bins(files, st):
    b = read_merl(files["holes"])
    hit = b.missing_samples(st.theta_i, st.phi_i, st.theta_v, st.phi_v)
    assert hit.dtype == bool and hit.shape == st.theta_i.shape
    assert np.array_equal(np.sort(st.index[hit]), _expected_missing(files["holes"], st))
    # the values themselves are today's: 0 in a missing channel of the bin
    f = b.evaluate(st.theta_i, st.phi_i, st.theta_v, st.phi_v)
    assert np.all((f[hit] == 0.0).any(axis=1))
    assert read_merl(files["full"]).missing_samples(st.theta_i, st.phi_i, st.theta_v,
                                                   st.phi_v) is None


def test_missing_bins_are_left_out_and_the_maximum_comes_from_measured_pixels(files, st,
                                                                               store):
    expected = _expected_missing(files["holes"], st)
    assert expected.size > 20  # the grazing pixels, and the few ordinary ones
    test = parse_material(ISO)
    r = compare(read_merl(files["holes"]), test, surfaces=[SURFACE], resolution=SIZE,
                metrics=METRICS, maps=["delta_e2000", "abs_diff"], store=store,
                reference_cache=ReferenceCache(0))
    s = r.surfaces[SURFACE]
    assert s.missing_pixels == expected.size
    assert np.array_equal(np.flatnonzero(s.missing_mask), expected)
    valid = ~s.missing_mask
    de = s.maps["delta_e2000"]
    assert np.isfinite(s.metrics["delta_e2000_max"])
    assert s.metrics["delta_e2000_max"] == float(de[valid].max())
    assert s.metrics["delta_e2000"] == pytest.approx(float(de[valid].mean(dtype=np.float64)),
                                                     rel=1e-12)
    # both renders are 0 there, so the pixel-wise maps read 0 (as background pixels)
    assert np.all(s.reference_linear[s.missing_mask] == 0)
    assert np.all(s.test_linear[s.missing_mask] == 0)
    assert np.all(de[s.missing_mask] == 0) and np.all(s.maps["abs_diff"][s.missing_mask] == 0)
    rmse = np.sqrt(np.mean(np.square(s.reference_linear[valid] - s.test_linear[valid],
                                     dtype=np.float64)))
    assert s.metrics["rmse"] == pytest.approx(rmse, rel=1e-9)
    # reported: the result, its JSON and the reproducibility record
    assert r.to_json()["surfaces"][SURFACE]["missing_pixels"] == expected.size
    rec = r.reproducibility["metrics"][SURFACE]["missing_data"]
    assert (rec["pixels"], rec["reference_pixels"], rec["test_pixels"]) == (
        expected.size, expected.size, 0)
    assert "left out" in rec["rule"]
    # read as 0 instead (the same file with the holes filled by 0), the maximum is theirs
    header, raw = _raw(files["holes"])
    zero = _write_raw(files["dir"] / "zero.binary", header, np.where(raw < 0, 0.0, raw))
    z = compare(read_merl(zero), test, surfaces=[SURFACE], resolution=SIZE, metrics=METRICS,
                store=store).surfaces[SURFACE]
    assert z.missing_pixels == 0
    assert z.metrics["delta_e2000_max"] > 5 * s.metrics["delta_e2000_max"]


def test_missing_bins_of_the_test_are_left_out_of_both_images(files, st, store):
    expected = _expected_missing(files["holes"], st)
    ref = parse_material(ISO)
    for region in ("image", "lit"):
        r = compare(ref, read_merl(files["holes"]), surfaces=[SURFACE], resolution=SIZE,
                    metrics=METRICS, maps=["delta_e2000"], region=region, store=store)
        s = r.surfaces[SURFACE]
        assert s.missing_pixels == expected.size
        rec = r.reproducibility["metrics"][SURFACE]["missing_data"]
        assert (rec["reference_pixels"], rec["test_pixels"]) == (0, expected.size)
        assert np.all(s.reference_linear[s.missing_mask] == 0)
        assert np.all(s.test_linear[s.missing_mask] == 0)
        counted = ~s.missing_mask if region == "image" else st.lit_mask & ~s.missing_mask
        assert s.metrics["delta_e2000_max"] == float(s.maps["delta_e2000"][counted].max())
    # the reference cache keeps the analytic reference untouched
    again = compare(ref, parse_material(ISO), surfaces=[SURFACE], resolution=SIZE,
                    metrics=["delta_e2000"], store=store).surfaces[SURFACE]
    assert again.missing_pixels == 0 and again.metrics["delta_e2000_max"] == 0.0


def test_a_file_without_missing_bins_gives_todays_result(files, st, store):
    ref, test = read_merl(files["full"]), parse_material(ISO)
    for region in ("image", "lit"):
        r = compare(ref, test, surfaces=[SURFACE], resolution=SIZE, metrics=METRICS,
                    maps=["delta_e2000"], region=region, store=store,
                    reference_cache=ReferenceCache(0))
        s = r.surfaces[SURFACE]
        assert s.missing_pixels == 0 and s.missing_mask is None
        assert r.to_json()["surfaces"][SURFACE]["missing_pixels"] == 0
        assert r.reproducibility["metrics"][SURFACE]["missing_data"]["pixels"] == 0
        # today's pipeline: the two renders and the lit mask, nothing left out
        ctx = MetricContext(shade(ref, st), shade(test, st), st.lit_mask, region)
        today = compute_metrics(ctx, METRICS)["values"]
        assert s.metrics == today
        assert np.array_equal(s.reference_linear, shade(ref, st))
        assert missing_pixels(ref, st) is None


def test_formats_without_missing_data_never_leave_pixels_out(tmp_path, st):
    write_utia(tmp_path / "a.bin", parse_material(ISO))
    utia = read_utia(tmp_path / "a.bin")
    assert not hasattr(utia, "missing_samples")
    assert missing_pixels(utia, st) is None
    assert missing_pixels(parse_material(ISO), st) is None


def test_cli_compare_says_how_many_pixels_were_left_out(files, store, tmp_path):
    r = compare(read_merl(files["holes"]), parse_material(ISO), surfaces=[SURFACE],
                resolution=SIZE, metrics=["delta_e2000"], store=store)
    n = r.surfaces[SURFACE].missing_pixels
    text = format_table(r)
    assert f"{SURFACE}: {n} pixels left out of every metric and map" in text
    assert f"REF {n}, TEST 0 pixels" in text
    full = compare(read_merl(files["full"]), parse_material(ISO), surfaces=[SURFACE],
                   resolution=SIZE, metrics=["delta_e2000"], store=store)
    assert "left out" not in format_table(full)


def test_written_maps_mark_the_pixels_without_data(files, store, tmp_path):
    s = compare(read_merl(files["holes"]), parse_material(ISO), surfaces=[SURFACE],
                resolution=SIZE, metrics=["delta_e2000"], maps=["delta_e2000"],
                store=store).surfaces[SURFACE]
    write_maps(tmp_path, s.reference_linear, s.test_linear, s.reference_display,
               s.test_display, s.maps, no_data=s.missing_mask)
    exr = read_exr(tmp_path / "delta_e2000.exr")
    exr = exr[..., 0] if exr.ndim == 3 else exr
    assert np.array_equal(np.isnan(exr), s.missing_mask)
    h, w = s.missing_mask.shape
    png = read_png(tmp_path / "delta_e2000.png")[:h, :w, :3]
    assert np.all(png[s.missing_mask] == NO_DATA_RGB)


def test_gate_warns_with_the_number_of_pixels_left_out(files, tmp_path, capsys):
    spec = tmp_path / "iso.json"
    spec.write_text(json.dumps(ISO))
    ref_args = [str(files["holes"]), f"@{spec}", "--surface", SURFACE, "--resolution",
                f"{SIZE[0]}x{SIZE[1]}", "--json", str(tmp_path / "gate.json")]
    rc = main(["check", *ref_args, "--fail-above", "delta_e2000_max=5",
               "--pixel-hardfail", "5"])
    assert rc == 0, capsys.readouterr()
    doc = json.loads((tmp_path / "gate.json").read_text())
    text = json.dumps(doc)
    assert '"rule": "missing_data"' in text
    assert "pixels without a measurement (reference" in text
    # the same file with its holes read as 0: the missing pixels would set the maximum
    header, raw = _raw(files["holes"])
    zero = _write_raw(tmp_path / "zero.binary", header, np.where(raw < 0, 0.0, raw))
    ref_args[0] = str(zero)
    assert main(["check", *ref_args, "--fail-above", "delta_e2000_max=5"]) == 1
    assert "pixels without a measurement" not in (tmp_path / "gate.json").read_text()


def test_evaluate_missing_warns_only_above_zero():
    assert evaluate_missing(0) == []
    (c,) = evaluate_missing(3, {"reference_pixels": 3, "test_pixels": 0})
    assert (c.rule, c.severity, c.passed, c.value) == ("missing_data", "warn", False, 3.0)
    assert "3 pixels without a measurement (reference 3, test 0)" in c.message
