"""The HFM16 sensitivity experiment (brdfdiff.experiments): small end-to-end runs at 160x120."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from brdfdiff.experiments import sensitivity as sx
from brdfdiff.table_store import TableStore

REPO = Path(__file__).resolve().parents[2]
SMALL = ["--resolution", "160x120", "--surfaces", "sphere", "surface2",
         "--materials", "plastic,fabric_satin", "--filters", "smoothing,flattening",
         "--levels", "2", "--metrics", "rmse,psnr,delta_e2000", "ssim", "ms_ssim", "c_ssim"]


def _cli(args, tables):
    env = dict(os.environ, BRDFDIFF_TABLES=str(tables))
    return subprocess.run([sys.executable, "-m", "brdfdiff.cli", "experiment", "sensitivity",
                           *args], cwd=REPO, env=env, capture_output=True, text=True,
                          timeout=300)


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    return tmp_path_factory.mktemp("tables")


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory, tables):
    out = tmp_path_factory.mktemp("sens")
    proc = _cli(["--out", str(out), *SMALL, "--workers", "2"], tables)
    assert proc.returncode == 0, proc.stderr
    return out, proc


def _values(rows, material, filt, surface, metric):
    return {lv: v for m, _, f, lv, s, mm, v in rows
            if m == material and f == filt and s == surface and mm == metric}


def test_cli_writes_csv_plot_summary(cli_run):
    out, proc = cli_run
    for name in ("sensitivity.csv", "sensitivity.png", "summary.json", "summary.md"):
        assert (out / name).is_file(), name
    assert (out / "sensitivity.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = sx.read_csv(out / "sensitivity.csv")
    # plastic: smoothing (3 levels); fabric_satin: smoothing + flattening -> 9 tasks
    cases = {(m, f, lv) for m, _, f, lv, *_ in rows}
    assert len(cases) == 9
    assert not any(m == "plastic" and f == "flattening" for m, _, f, *_ in rows)
    assert {r[4] for r in rows} == {"sphere", "surface2"}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["resolution"] == [160, 120]
    assert "ms_ssim" in summary["skipped_metrics"]  # 160x120 is below MS-SSIM's 176 px
    ratios = summary["sensitivity"]
    assert summary["metrics"] == ["rmse", "psnr", "delta_e2000", "ssim", "c_ssim"]
    assert set(ratios) == set(summary["metrics"])
    for rec in ratios.values():
        assert rec["ratio"]["sphere"] == pytest.approx(1.0)
        assert rec["ratio"]["surface2"] > 0
    assert "| metric | surface2 |" in (out / "summary.md").read_text()
    assert "surface2" in proc.stdout


def test_level_zero_is_identity(cli_run):
    out, _ = cli_run
    rows = sx.read_csv(out / "sensitivity.csv")
    zero = [r for r in rows if r[3] == 0.0]
    assert len({(r[0], r[2], r[4]) for r in zero}) == 6  # 3 (material, filter) x 2 surfaces
    for m, _, f, _, s, metric, v in zero:
        if metric in ("delta_e2000", "rmse"):
            assert v == 0.0, (m, f, s, metric)
        elif metric in ("ssim",):
            assert v == pytest.approx(1.0, abs=1e-12), (m, f, s, metric)
        elif metric == "psnr":
            assert math.isinf(v) and v > 0
    for m, _, _, lv, _, metric, v in rows:
        if lv > 0 and metric == "delta_e2000":
            assert v > 0, m


def test_flattening_response_grows_in_process_and_matches_cli(cli_run, tables):
    """workers=1 in-process run: monotone in the level, identical to the 2-worker CLI run."""
    store = TableStore(directory=tables)
    res = sx.run_experiment(surfaces=["sphere", "surface2"],
                            metrics=["rmse", "delta_e2000", "ssim", "c_ssim"],
                            materials=["fabric_satin"], filters=["flattening"], n_levels=3,
                            resolution=(160, 120), workers=1, store=store)
    rows = res["rows"]
    for s in ("sphere", "surface2"):
        for metric, sign in (("rmse", 1), ("delta_e2000", 1), ("ssim", -1), ("c_ssim", 1)):
            vals = _values(rows, "fabric_satin", "flattening", s, metric)
            levels = sorted(vals)
            assert levels == [0.0, 0.2, 0.4, 0.6]
            diffs = [sign * (vals[b] - vals[a]) for a, b in zip(levels, levels[1:], strict=False)]
            assert all(d > 0 for d in diffs), (s, metric, vals)
    cli_rows = sx.read_csv(cli_run[0] / "sensitivity.csv")
    for s in ("sphere", "surface2"):
        for metric in ("rmse", "delta_e2000", "ssim", "c_ssim"):
            a = _values(rows, "fabric_satin", "flattening", s, metric)
            b = _values(cli_rows, "fabric_satin", "flattening", s, metric)
            for lv in b:
                assert a[lv] == b[lv], (s, metric, lv)  # deterministic across worker counts


def test_tasks_and_ratio_definition():
    tasks = sx.make_tasks()
    assert len(tasks) == 6 * 2 * 6 + 3 * 6  # flattening only on the 3 anisotropic materials
    assert sum(1 for t in tasks if t.filter == "flattening") == 18
    assert sum(1 for k, _ in sx.MATERIALS.values() if k == "anisotropic") == 3
    assert sx.identity_value("ssim") == 1.0 and sx.identity_value("delta_e2000") == 0.0
    assert sx.response("psnr", float("inf")) == 0.0
    assert sx.response("psnr", 20.0) == pytest.approx(0.01)
    assert sx.response("ssim", 0.9) == pytest.approx(0.1)
    rows = []
    for lv, d in ((0.0, 0.0), (4.0, 1.0), (8.0, 3.0)):
        rows += [("a", "isotropic", "smoothing", lv, "sphere", "delta_e2000", d),
                 ("a", "isotropic", "smoothing", lv, "surface2", "delta_e2000", 2 * d),
                 ("a", "isotropic", "smoothing", lv, "sphere", "ssim", 1 - d / 10),
                 ("a", "isotropic", "smoothing", lv, "surface2", "ssim", 1 - 3 * d / 10)]
    out = sx.sensitivity_ratios(rows, ["delta_e2000", "ssim"], ["sphere", "surface2"])
    assert out["delta_e2000"]["ratio"]["surface2"] == pytest.approx(2.0)
    assert out["ssim"]["ratio"]["surface2"] == pytest.approx(3.0)
    assert out["delta_e2000"]["mean_response"]["sphere"] == pytest.approx(2.0)
    assert out["delta_e2000"]["n"] == 2


@pytest.mark.parametrize("args", [["--materials", "nosuch"], ["--surfaces", "nosuch"]])
def test_bad_arguments_exit_2(tmp_path, tables, args):
    proc = _cli(["--out", str(tmp_path / "o"), "--resolution", "160x120", *args], tables)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "error" in proc.stderr


def test_bad_names_raise_value_error():
    with pytest.raises(ValueError, match="levels"):
        sx.make_tasks(n_levels=0)
    with pytest.raises(ValueError, match="filter"):
        sx.make_tasks(filters=["blur"])
    with pytest.raises(ValueError, match="metric"):
        sx.available_metrics(["nosuch"])
    metrics, skipped = sx.available_metrics(["ssim", "ms_ssim"], (160, 120))
    assert metrics == ["ssim"] and "ms_ssim" in skipped


def test_visible_fraction_of_every_pair_and_its_median(cli_run):
    """Each pair carries the blind-spot report's visible_fraction (undefined, NaN, for the
    identical level-0 pairs); the summary gives its median over the degraded pairs."""
    out, _ = cli_run
    rows = sx.read_csv(out / "sensitivity.csv")
    vf = [r for r in rows if r[5] == sx.VISIBLE_FRACTION]
    assert all(math.isnan(r[6]) for r in vf if r[3] == 0.0)
    degraded = {s: sorted(r[6] for r in vf if r[3] > 0 and r[4] == s)
                for s in ("sphere", "surface2")}
    summary = json.loads((out / "summary.json").read_text())["visible_fraction"]
    for s, values in degraded.items():
        assert len(values) == 6 and all(0.0 <= v <= 1.0 for v in values)
        assert summary[s]["n"] == 6
        assert summary[s]["median"] == pytest.approx((values[2] + values[3]) / 2)
    assert "median visible_fraction" in (out / "summary.md").read_text()


def test_isotropic_pairs_are_counted_on_their_own_domain(cli_run):
    """plastic (isotropic, tabulated in the UTIA layout) stays isotropic by content under
    azimuthal smoothing, so its pairs are counted on the isotropic domain; fabric_satin is
    anisotropic and stays on 4D.  The summary splits the medians by material kind."""
    out, _ = cli_run
    rows = sx.read_csv(out / "sensitivity.csv")
    flags = {(m, f, lv, s): v for m, _, f, lv, s, mm, v in rows if mm == sx.ISOTROPIC_DOMAIN}
    assert flags and set(flags.values()) <= {0.0, 1.0}
    assert all(v == 1.0 for (m, *_), v in flags.items() if m == "plastic")
    assert all(v == 0.0 for (m, *_), v in flags.items() if m == "fabric_satin")
    summary = json.loads((out / "summary.json").read_text())["visible_fraction"]
    for s in ("sphere", "surface2"):
        degraded_plastic = sum(1 for (m, f, lv, ss) in flags if m == "plastic" and lv > 0
                               and ss == s)
        assert summary[s]["isotropic_domain"] == degraded_plastic > 0
        assert set(summary[s]["by_kind"]) == {"isotropic", "anisotropic"}
        by_domain = summary[s]["by_domain"]
        assert by_domain["isotropic"]["n"] == degraded_plastic
        assert by_domain["isotropic"]["n"] + by_domain["4d"]["n"] == summary[s]["n"]
    assert "pairs on the isotropic domain" in (out / "summary.md").read_text()
