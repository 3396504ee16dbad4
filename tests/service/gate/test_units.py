"""Gate internals without rendering: config parsing, glob pairing, rules, baseline, executor."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from brdfdiff.gate.baseline import baseline_entry, load_baseline, write_baseline
from brdfdiff.gate.checks import evaluate_baseline, evaluate_metrics, evaluate_pixels, status_of
from brdfdiff.gate.config import load_config
from brdfdiff.gate.executor import ProcessExecutor, SerialExecutor, make_executor
from brdfdiff.gate.pairing import single_pair
from brdfdiff.gate.thresholds import Rules, parse_threshold
from brdfdiff.metrics.directions import base_metric, direction


# --------------------------------------------------------------------------------- thresholds
def test_parse_threshold():
    assert parse_threshold("delta_e2000=1.5") == {"delta_e2000": 1.5}
    assert parse_threshold("delta_e2000_p95=3, ssim=0.9") == {"delta_e2000_p95": 3.0,
                                                               "ssim": 0.9}
    for bad in ("delta_e2000", "=1", "ssim=", "ssim=x", "ssim=nan", "foo=1"):
        with pytest.raises(ValueError):
            parse_threshold(bad, "--fail-above")


def test_base_metric_and_direction():
    assert base_metric("delta_e2000_p95") == "delta_e2000"
    assert direction("delta_e2000_max") == "lower"
    assert direction("ssim") == "higher" and direction("psnr") == "higher"
    with pytest.raises(ValueError, match="unknown metric 'ssim_p95'"):
        base_metric("ssim_p95")


def test_rules_merge():
    a = Rules(fail_above={"delta_e2000": 1.0, "rmse": 0.1}, pixel_fail=2.0)
    b = Rules(fail_above={"delta_e2000": 0.5}, pixel_hardfail=10.0)
    m = a.merged(b)
    assert m.fail_above == {"delta_e2000": 0.5, "rmse": 0.1}
    assert (m.pixel_fail, m.pixel_hardfail) == (2.0, 10.0)
    assert m.metrics_needed() == ["delta_e2000", "rmse"]


# ------------------------------------------------------------------------------ config, globs
def _touch(path):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"")
    return path


def test_glob_pairing_by_wildcard_key(tmp_path):
    for n in ("wood", "metal", "cloth"):
        _touch(tmp_path / "ref" / f"{n}.bin")
        _touch(tmp_path / "out" / f"{n}_q8.bin")
    (tmp_path / "g.toml").write_text("""
[defaults]
surfaces = ["surface2", "surface3"]
[defaults.fail_above]
delta_e2000 = 1.0
[[pair]]
name = "codec"
reference = "ref/*.bin"
test = "out/*_q8.bin"
[pair.fail_above]
delta_e2000 = 0.5
""")
    cfg = load_config(tmp_path / "g.toml")
    assert [p.name for p in cfg.pairs] == ["codec[cloth]", "codec[metal]", "codec[wood]"]
    p = cfg.pairs[0]
    assert p.reference_label == "ref/cloth.bin" and p.test_label == "out/cloth_q8.bin"
    assert p.reference == str(tmp_path / "ref" / "cloth.bin")
    assert p.surfaces == ("surface2", "surface3") and p.rules.fail_above == {"delta_e2000": 0.5}


def test_glob_one_side(tmp_path):
    _touch(tmp_path / "ref.bin")
    for n in ("a", "b"):
        _touch(tmp_path / "v" / f"{n}.bin")
    (tmp_path / "g.toml").write_text('[[pair]]\nreference = "ref.bin"\ntest = "v/*.bin"\n')
    names = [p.name for p in load_config(tmp_path / "g.toml").pairs]
    assert names == ["ref.bin vs v/a.bin", "ref.bin vs v/b.bin"]


def test_glob_unpaired_file_is_an_error(tmp_path):
    _touch(tmp_path / "ref" / "a.bin")
    _touch(tmp_path / "ref" / "b.bin")
    _touch(tmp_path / "out" / "a.bin")
    (tmp_path / "g.toml").write_text('[[pair]]\nreference = "ref/*.bin"\ntest = "out/*.bin"\n')
    with pytest.raises(ValueError, match=r"g.toml: pair 1: no test file pairs with reference "
                                         r"ref/b.bin"):
        load_config(tmp_path / "g.toml")
    (tmp_path / "h.toml").write_text('[[pair]]\nreference = "x/*.bin"\ntest = "out/*.bin"\n')
    with pytest.raises(ValueError, match="matches no files"):
        load_config(tmp_path / "h.toml")


@pytest.mark.parametrize("body, message", [
    ("", "no \\[\\[pair\\]\\] tables"),
    ("[[pair]]\nreference = 'a'\ntest = 'b'\nsurfaces = ['teapot']\n", "unknown surface"),
    ("[[pair]]\nreference = 'a'\ntest = 'b'\npixel_fail_percent = 120\n", "out of range"),
    ("[[pair]]\nreference = 'a'\ntest = 'b'\nresolution = 'big'\n", "resolution"),
    ("[[pair]]\nreference = 'a'\ntest = 'b'\n[pair.fail_above]\nssim = 'high'\n",
     "expected a number"),
    ("[[pair]]\nreference = 'a'\ntest = 'b'\n[[pair]]\nreference = 'a'\ntest = 'b'\n",
     "duplicate pair name"),
    ("[baseline]\nfile = 'b.json'\ntolerence = 0.1\n[[pair]]\nreference = 'a'\ntest = 'b'\n",
     "tolerence"),
    ("workers = 3\n", "unknown top-level key 'workers'"),
])
def test_bad_config(tmp_path, body, message):
    (tmp_path / "c.toml").write_text(body)
    with pytest.raises(ValueError, match=message):
        load_config(tmp_path / "c.toml")


def test_cli_overrides_apply_to_every_pair(tmp_path):
    (tmp_path / "c.toml").write_text("[[pair]]\nreference = 'a'\ntest = 'b'\n"
                                     "[pair.fail_above]\ndelta_e2000 = 2\nrmse = 1\n")
    cfg = load_config(tmp_path / "c.toml", {"resolution": (80, 60),
                                            "rules": Rules(fail_above={"delta_e2000": 1})})
    p = cfg.pairs[0]
    assert p.resolution == (80, 60) and p.rules.fail_above == {"delta_e2000": 1, "rmse": 1}
    inline = single_pair('{"model": "lambert"}', "x.bin")
    assert inline.name.startswith("spec:") and inline.test == "x.bin"


# ---------------------------------------------------------------------------------------- rules
def test_evaluate_metrics():
    rules = Rules(fail_above={"delta_e2000": 1.0}, fail_below={"ssim": 0.98},
                  warn_above={"delta_e2000_p95": 2.0}, warn_below={"psnr": 40})
    checks = evaluate_metrics({"delta_e2000": 0.5, "delta_e2000_p95": 2.5, "ssim": 0.99,
                               "psnr": float("inf")}, rules)
    assert [(c.rule, c.passed) for c in checks] == [
        ("fail_above", True), ("fail_below", True), ("warn_above", False), ("warn_below", True)]
    assert status_of(checks) == "warn"
    nan = evaluate_metrics({"delta_e2000": float("nan")}, Rules(fail_above={"delta_e2000": 9}))
    assert status_of(nan) == "fail"
    absent = evaluate_metrics({}, Rules(fail_below={"vdp": 9}), {"vdp": "cvvdp not installed"})
    assert not absent[0].passed and "cvvdp not installed" in absent[0].message


def test_evaluate_pixels_counts_lit_pixels_only():
    de = np.zeros((10, 10), np.float32)
    lit = np.zeros((10, 10), bool)
    lit[:5] = True  # 50 lit pixels
    de[0, :2] = 3.0  # 2 lit pixels over 2.0 = 4 %
    de[9, :] = 99.0  # unlit: ignored
    checks, stats = evaluate_pixels(de, lit, Rules(pixel_fail=2.0, pixel_fail_percent=5.0,
                                                   pixel_hardfail=3.0))
    assert stats["pixels_over"] == 2 and stats["percent_over"] == pytest.approx(4.0)
    assert [c.passed for c in checks] == [True, True]
    checks, _ = evaluate_pixels(de, lit, Rules(pixel_fail=2.0, pixel_fail_percent=3.0,
                                               pixel_hardfail=2.5))
    assert [c.passed for c in checks] == [False, False]
    checks, _ = evaluate_pixels(de, lit, Rules(pixel_fail=2.0))  # default: no pixel may exceed
    assert not checks[0].passed


def test_baseline_is_direction_aware():
    stored = {"delta_e2000": 1.0, "delta_e2000_p95": 2.0, "ssim": 0.95, "psnr": float("inf")}

    def failed(values, tol=0.02, eps=1e-6):
        return sorted(c.metric for c in evaluate_baseline(values, stored, tol, eps)
                      if not c.passed)

    same = dict(stored)
    assert failed(same) == []
    better = {"delta_e2000": 0.5, "delta_e2000_p95": 1.0, "ssim": 0.99, "psnr": float("inf")}
    assert failed(better) == []
    assert failed({**same, "delta_e2000": 1.019}) == []  # within 2 %
    assert failed({**same, "delta_e2000": 1.03, "delta_e2000_p95": 2.1}) == [
        "delta_e2000", "delta_e2000_p95"]
    assert failed({**same, "ssim": 0.9}) == ["ssim"]
    assert failed({**same, "ssim": 0.9}, tol=0.1) == []
    assert failed({**same, "psnr": 60.0}) == ["psnr"]  # inf baseline: anything finite is worse
    missing = evaluate_baseline(same, None, 0.02, 1e-6)
    assert status_of(missing) == "warn"


def test_baseline_round_trip(tmp_path):
    pair = single_pair("a.bin", "b.bin", "p")
    path = write_baseline(tmp_path / "b.json", {"p": baseline_entry(
        pair, {"surface2": {"psnr": float("inf"), "ssim": 0.9}})}, {"old": {"surfaces": {}}})
    doc = json.loads(path.read_text())
    assert set(doc["pairs"]) == {"old", "p"} and doc["pairs"]["p"]["surfaces"]["surface2"][
        "psnr"] == "inf"
    loaded = load_baseline(path)
    assert math.isinf(loaded["p"]["surfaces"]["surface2"]["psnr"])
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ValueError, match="bad.json: invalid baseline JSON at line 1"):
        load_baseline(tmp_path / "bad.json")
    with pytest.raises(ValueError, match="baseline file not found"):
        load_baseline(tmp_path / "none.json")


# ------------------------------------------------------------------------------------ executor
def _square(x):
    return x * x


def _boom(x):
    if x == 3:
        raise ValueError("task 3 failed")
    return x


def test_executors_keep_task_order():
    tasks = list(range(7))
    done = []
    assert SerialExecutor().map(_square, tasks, lambda: done.append(1)) == [t * t for t in tasks]
    assert len(done) == 7
    ex = ProcessExecutor(2)
    done.clear()
    assert ex.map(_square, tasks, lambda: done.append(1)) == [t * t for t in tasks]
    assert len(done) == 7
    with pytest.raises(ValueError, match="task 3 failed"):
        ex.map(_boom, tasks)
    assert isinstance(make_executor(1, 10), SerialExecutor)
    assert isinstance(make_executor(4, 1), SerialExecutor)
    assert make_executor(2, 10).workers == 2


def test_documented_example_config_parses(tmp_path):
    from pathlib import Path

    example = Path(__file__).parents[3] / "docs" / "brdfdiff.toml.example"
    (tmp_path / "brdfdiff.toml").write_text(example.read_text())
    for n in ("brushed", "satin", "wood"):
        _touch(tmp_path / "materials" / "reference" / f"{n}.bin")
        _touch(tmp_path / "materials" / "compressed" / f"{n}_q8.bin")
    _touch(tmp_path / "materials" / "compressed" / "satin_q16.bin")
    cfg = load_config(tmp_path / "brdfdiff.toml")
    assert [p.name for p in cfg.pairs] == ["codec-q8[brushed]", "codec-q8[satin]",
                                           "codec-q8[wood]", "hero-material", "ggx-fit"]
    hero = cfg.pairs[3]
    assert hero.rules.fail_above == {"delta_e2000": 0.6, "delta_e2000_p95": 3.0}
    assert hero.rules.pixel_hardfail == 25.0 and hero.resolution == (320, 240)
    assert cfg.baseline.file == tmp_path / "brdfdiff-baseline.json"
