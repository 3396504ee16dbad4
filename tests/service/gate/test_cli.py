"""`brdfdiff check` end to end: real files, real `python -m brdfdiff.cli check` subprocesses."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import xmlschema

XSD = Path(__file__).with_name("junit.xsd")
RES = "160x120"
#: The gate of the compression scenario: what a CI job for a BRDF codec would enforce.
GATE = ["--resolution", RES, "--surface", "surface2", "--surface", "surface3",
        "--fail-above", "delta_e2000=1.0,delta_e2000_p95=3", "--fail-below", "ssim=0.99",
        "--pixel-fail", "3", "--pixel-fail-percent", "2", "--pixel-hardfail", "20", "--quiet"]


def _one_line_error(r, *needles):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr
    assert lines[0].startswith("brdfdiff: error: ")
    for n in needles:
        assert n in lines[0], lines[0]
    return lines[0]


# ------------------------------------------------------------------------ compression scenario
def test_mild_compression_passes(run, materials, tmp_path):
    junit = tmp_path / "gate.xml"
    r = run("check", materials["ref"], materials["mild"], *GATE, "--junit", junit)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "FAIL" not in r.stdout
    # every surface passes its thresholds; a surface that sees under half of the BRDF
    # difference warns (the default blind-spot rule), which does not fail the gate
    verdicts = [ln.split()[0] for ln in r.stdout.splitlines() if ln[:4] in ("PASS", "WARN")]
    assert len(verdicts) == 2
    assert ("WARN" in verdicts) == ("visible_fraction" in r.stdout)
    xmlschema.XMLSchema(XSD).validate(junit)


def test_strong_compression_fails_with_reports(run, materials, tmp_path):
    out = {k: tmp_path / f for k, f in
           (("junit", "gate.xml"), ("json", "gate.json"), ("summary", "summary.md"))}
    r = run("check", materials["ref"], materials["strong"], *GATE, "--junit", out["junit"],
            "--json", out["json"], "--summary", out["summary"], "--html", tmp_path / "html",
            "--maps", tmp_path / "maps")
    assert r.returncode == 1, r.stdout + r.stderr
    assert "delta_e2000 = " in r.stdout and "(fail_above)" in r.stdout
    assert "pixel_hardfail" in r.stdout
    # JUnit: valid against the Jenkins/Ant schema, one failing testcase per surface
    schema = xmlschema.XMLSchema(XSD)
    schema.validate(out["junit"])
    doc = schema.to_dict(out["junit"])
    cases = doc["testsuite"][0]["testcase"]
    assert [c["@name"] for c in cases] == ["surface2", "surface3"]
    for c in cases:
        msg = c["failure"][0]["@message"]
        assert "delta_e2000 = " in msg and "> 1 (fail_above)" in msg and "ssim = " in msg
    # JSON: the compare result shape with its reproducibility record
    rep = json.loads(out["json"].read_text())
    assert rep["status"] == "fail" and rep["exit_code"] == 1
    pair = rep["pairs"][0]
    assert set(pair["result"]) == {"reference", "test", "surfaces", "reproducibility"}
    assert pair["result"]["reproducibility"]["tables"]["surface2"]["width"] == 160
    assert pair["surfaces"]["surface2"]["pixel"]["percent_over"] > 2
    # Markdown, HTML (three PNGs per failing case) and maps
    assert "❌ fail" in out["summary"].read_text()
    html = (tmp_path / "html" / "index.html").read_text()
    pngs = sorted(p.name for p in (tmp_path / "html").glob("*.png"))
    assert len(pngs) == 6 and all(n in html for n in pngs)
    maps = sorted(p.name for p in (tmp_path / "maps").iterdir())
    assert len(maps) == 2 * 12  # ref, test, 4 maps; EXR + PNG; 2 surfaces
    assert all(n.startswith("001-") for n in maps)
    assert any(n.endswith("-surface3_delta_e2000.exr") for n in maps)
    assert not list(tmp_path.rglob("*.tmp*"))


def test_no_fail_reports_but_exits_0(run, materials):
    r = run("check", materials["ref"], materials["strong"], *GATE, "--no-fail")
    assert r.returncode == 0
    assert "FAIL" in r.stdout and "--no-fail" in r.stdout


def test_warnings_exit_0(run, materials):
    r = run("check", materials["ref"], materials["mild"], "--resolution", RES, "--quiet",
            "--warn-above", "delta_e2000_max=0.5", "--warn-below", "psnr=100")
    assert r.returncode == 0, r.stderr
    assert "WARN" in r.stdout and "warn_below" in r.stdout


# ------------------------------------------------------------------------------- config file
def _config(materials, tmp_path, extra="") -> Path:
    d = materials["dir"]
    cfg = tmp_path / "brdfdiff.toml"
    cfg.write_text(f"""
[defaults]
resolution = "{RES}"
[defaults.fail_above]
delta_e2000 = 1.0

[[pair]]
name = "aniso"
reference = "{d}/ref/*.bin"
test = "{d}/compressed/*_mild.bin"
surfaces = ["surface2", "surface3"]
[pair.fail_below]
ssim = 0.99

[[pair]]
name = "strong"
reference = "{d / 'ref' / 'aniso.bin'}"
test = "{d / 'compressed' / 'aniso_strong.bin'}"
surfaces = ["surface2"]
{extra}
""")
    return cfg


def test_config_parallel_deterministic_order(run, materials, tmp_path):
    cfg = _config(materials, tmp_path)
    js = tmp_path / "r.json"
    r = run("check", "--config", cfg, "--workers", "2", "--quiet", "--json", js)
    assert r.returncode == 1, r.stdout + r.stderr
    lines = [ln.split()[:3] for ln in r.stdout.splitlines()
             if ln[:4] in ("PASS", "WARN", "FAIL")]
    assert [ln[1:] for ln in lines] == [["aniso[aniso]", "surface2"], ["aniso[aniso]", "surface3"],
                                        ["strong", "surface2"]]
    assert [ln[0] for ln in lines][2] == "FAIL" and "FAIL" not in [ln[0] for ln in lines][:2]
    rep = json.loads(js.read_text())
    assert rep["workers"] == 2 and [p["name"] for p in rep["pairs"]] == ["aniso[aniso]", "strong"]


# ---------------------------------------------------------------------------------- baseline
def test_baseline_detects_regression(run, materials, tmp_path):
    base = tmp_path / "baseline.json"
    common = ["--name", "aniso", "--resolution", RES, "--surface", "surface2", "--quiet",
              "--baseline", base]
    r = run("check", materials["ref"], materials["mild"], *common, "--update-baseline")
    assert r.returncode == 0, r.stderr
    stored = json.loads(base.read_text())
    assert stored["format"] == "brdfdiff-baseline"
    assert stored["pairs"]["aniso"]["surfaces"]["surface2"]["delta_e2000"] > 0
    r = run("check", materials["ref"], materials["mild"], *common)
    assert r.returncode == 0, r.stdout + r.stderr
    # the codec got worse: same pair name, strongly compressed file
    r = run("check", materials["ref"], materials["strong"], *common, "--junit",
            tmp_path / "j.xml")
    assert r.returncode == 1
    assert "regressed from baseline" in r.stdout
    assert "delta_e2000 = " in r.stdout and "ssim = " in r.stdout  # both directions caught
    xmlschema.XMLSchema(XSD).validate(tmp_path / "j.xml")
    # a huge tolerance accepts it
    r = run("check", materials["ref"], materials["strong"], *common,
            "--baseline-tolerance", "1000", "--baseline-epsilon", "100")
    assert r.returncode == 0, r.stdout


# ------------------------------------------------------------------------------- bad input: 2
@pytest.fixture(scope="module")
def bad_files(materials, tmp_path_factory):
    d = tmp_path_factory.mktemp("bad")
    data = materials["ref"].read_bytes()
    (d / "truncated.bin").write_bytes(data[: len(data) // 2])
    (d / "notes.txt").write_text("this is not a BRDF\n")
    (d / "syntax.toml").write_text("[[pair]\nreference = 'a'\n")
    (d / "nokey.toml").write_text(f"[[pair]]\nreference = '{materials['ref']}'\n")
    (d / "badkey.toml").write_text(f"[[pair]]\nreference = '{materials['ref']}'\n"
                                   f"test = '{materials['mild']}'\nfail_abvoe = {{}}\n")
    (d / "badmetric.toml").write_text(f"[[pair]]\nreference = '{materials['ref']}'\n"
                                      f"test = '{materials['mild']}'\n"
                                      "[pair.fail_above]\ndelta_e3000 = 1.0\n")
    (d / "badbase.json").write_text("{\"format\": \"something else\"}")
    return d


@pytest.mark.parametrize("case", [
    "missing", "truncated", "wrong_format", "unknown_metric", "threshold_syntax",
    "threshold_value", "config_syntax", "config_missing_key", "config_unknown_key",
    "config_unknown_metric", "config_missing", "bad_baseline", "unknown_surface", "no_pair",
])
def test_bad_input_exits_2(run, materials, bad_files, case):
    ref, mild = materials["ref"], materials["mild"]
    b = bad_files
    args, needles = {
        "missing": ([ref, b / "nope.bin"], ["nope.bin", "no such file"]),
        "truncated": ([ref, b / "truncated.bin"], ["truncated.bin", "truncated"]),
        "wrong_format": ([b / "notes.txt", mild], ["notes.txt", "unrecognised BRDF format"]),
        "unknown_metric": ([ref, mild, "--fail-above", "delta_e3000=1"],
                           ["--fail-above", "unknown metric 'delta_e3000'"]),
        "threshold_syntax": ([ref, mild, "--fail-below", "ssim"],
                             ["--fail-below", "METRIC=VALUE"]),
        "threshold_value": ([ref, mild, "--fail-above", "delta_e2000=low"],
                            ["delta_e2000", "expected a number"]),
        "config_syntax": (["--config", b / "syntax.toml"], ["syntax.toml", "invalid TOML"]),
        "config_missing_key": (["--config", b / "nokey.toml"], ["nokey.toml", "'test'"]),
        "config_unknown_key": (["--config", b / "badkey.toml"], ["badkey.toml", "fail_abvoe"]),
        "config_unknown_metric": (["--config", b / "badmetric.toml"],
                                  ["badmetric.toml", "delta_e3000"]),
        "config_missing": (["--config", b / "absent.toml"], ["absent.toml", "cannot read"]),
        "bad_baseline": ([ref, mild, "--baseline", b / "badbase.json"],
                         ["badbase.json", "not a brdfdiff baseline"]),
        "unknown_surface": ([ref, mild, "--surface", "teapot"], ["teapot", "unknown surface"]),
        "no_pair": ([], ["REF and TEST"]),
    }[case]
    r = run("check", *args, "--resolution", RES, "--quiet")
    _one_line_error(r, *needles)


def test_usage_error_exits_2(run, materials):
    r = run("check", materials["ref"], materials["mild"], "--workers", "0")
    _one_line_error(r, "--workers")


# ------------------------------------------------------------------------------ blind spots
def test_visible_fraction_rules(run, materials):
    """visible_fraction is a rule value like any metric; below 0.5 it warns by default; a pair
    that does not differ counts as fully visible."""
    base = ["--resolution", RES, "--surface", "surface2", "--quiet"]
    strict = run("check", materials["ref"], materials["mild"], *base,
                 "--fail-below", "visible_fraction=0.999")
    assert strict.returncode == 1 and "visible_fraction" in strict.stdout, strict.stdout
    default = run("check", materials["ref"], materials["mild"], *base)
    assert default.returncode == 0
    off = run("check", materials["ref"], materials["mild"], *base,
              "--warn-below", "visible_fraction=0")
    assert off.returncode == 0 and "WARN" not in off.stdout
    same = run("check", materials["ref"], materials["ref"], *base,
               "--fail-below", "visible_fraction=0.999")
    assert same.returncode == 0, same.stdout
    bad = run("check", materials["ref"], materials["mild"], *base,
              "--fail-below", "visible_fractoin=0.5")
    _one_line_error(bad, "visible_fractoin")


def test_blind_spot_domain_of_the_pair(run, tmp_path):
    """An isotropic pair is gated on the isotropic domain by default (the default warning and
    the visible_fraction rules read that report); --blind-spot-domain and the config key
    choose; a bad value in the config is one line naming the key."""
    a = '{"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2, "f0": 1.0}}'
    b = '{"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3, "f0": 1.0}}'
    base = ["--resolution", RES, "--surface", "surface2", "--quiet"]
    reports = {}
    for domain in ("auto", "4d"):
        out = tmp_path / f"{domain}.json"
        r = run("check", a, b, *base, "--blind-spot-domain", domain, "--json", out)
        assert r.returncode == 0, r.stdout + r.stderr
        pair = json.loads(out.read_text())["pairs"][0]
        reports[domain] = pair["result"]["surfaces"]["surface2"]["blind_spot"]
    assert reports["auto"]["domain"] == "isotropic" and reports["4d"]["domain"] == "4d"
    assert reports["auto"]["visible_fraction"] > 0.5 > reports["4d"]["visible_fraction"]
    # the rules read the pair's own report
    r = run("check", a, b, *base, "--fail-below", "visible_fraction=0.5")
    assert r.returncode == 0, r.stdout
    r = run("check", a, b, *base, "--blind-spot-domain", "4d",
            "--fail-below", "visible_fraction=0.5")
    assert r.returncode == 1 and "visible_fraction" in r.stdout, r.stdout
    cfg = tmp_path / "brdfdiff.toml"
    cfg.write_text(f"[[pair]]\nname = \"p\"\nreference = '{a}'\ntest = '{b}'\n"
                   f"resolution = \"{RES}\"\nsurfaces = [\"surface2\"]\n"
                   f"blind_spot_domain = \"4d\"\n")
    r = run("check", "--config", cfg, "--json", tmp_path / "cfg.json", "--quiet")
    assert r.returncode == 0, r.stdout + r.stderr
    doc = json.loads((tmp_path / "cfg.json").read_text())["pairs"][0]
    assert doc["result"]["surfaces"]["surface2"]["blind_spot"]["domain"] == "4d"
    cfg.write_text(cfg.read_text().replace('"4d"', '"5d"'))
    _one_line_error(run("check", "--config", cfg), "blind_spot_domain")
