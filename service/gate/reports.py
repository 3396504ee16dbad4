"""Gate reports: console text, JSON, JUnit XML, Markdown summary, HTML page, difference maps.

Every file is written atomically (temporary file in the destination directory, then
:func:`os.replace`).  All reports list cases in the same order: pair order, then surface order.
"""

from __future__ import annotations

import html
import math
import platform
import re
import socket
import time
import xml.etree.ElementTree as ET
from pathlib import Path

from brdfdiff.engine import version
from brdfdiff.errors import InvalidInput
from brdfdiff.imageio import atomic_path, write_png
from brdfdiff.infra.atomic import write_json_atomic
from brdfdiff.json_safe import json_safe
from brdfdiff.maps import heatmap_rgb, write_maps

__all__ = ["format_text", "report_json", "write_json", "junit_xml", "write_junit",
           "markdown_summary", "write_summary", "write_html", "write_failing_maps", "slug"]

_MARK = {"pass": "PASS", "warn": "WARN", "fail": "FAIL"}
_ICON = {"pass": "✅ pass", "warn": "⚠️ warn", "fail": "❌ fail"}


def _fmt(v) -> str:
    if v is None:
        return "-"
    v = float(v)
    return f"{v:.4g}" if math.isfinite(v) else str(v)


def _write_text(path, text: str) -> Path:
    path = Path(path)
    if not path.parent.is_dir():
        raise InvalidInput(f"{path}: directory {path.parent} does not exist")
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    return path


def safe_name(text: str, limit: int = 60, empty: str = "pair") -> str:
    """``text`` as a file-name part: runs of other characters than ``A-Za-z0-9._-`` become
    ``_``, no leading or trailing dot or underscore, at most ``limit`` characters."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("._")[:limit] or empty


def slug(index: int, name: str, surface: str = "") -> str:
    """A safe, unique file-name stem for a pair (and surface): ``003-wood_q8-surface2``."""
    return f"{index + 1:03d}-{safe_name(name)}" + (f"-{surface}" if surface else "")


def _columns(report) -> list[str]:
    """Metric columns of the tables: those the rules use, else the first three computed."""
    cols: list[str] = []
    for p, _ in report.cases():
        r = p.pair.rules
        for kind in ("fail_above", "fail_below", "warn_above", "warn_below"):
            for k in getattr(r, kind):
                if k not in cols:
                    cols.append(k)
    if not cols:
        for _, s in report.cases():
            cols = list(s.metrics)[:3]
            break
    return cols


# --------------------------------------------------------------------------------------- text
def format_text(report) -> str:
    """Console report: one line per pair and surface, failing checks indented below it."""
    lines = []
    for p, s in report.cases():
        vals = "  ".join(f"{k} {_fmt(s.metrics.get(k))}" for k in _columns(report))
        if s.pixel.get("percent_over") is not None:
            vals += f"  >{_fmt(s.pixel['pixel_fail'])}: {s.pixel['percent_over']:.3g} %"
        lines.append(f"{_MARK[s.status]}  {p.pair.name}  {s.surface}  {vals}")
        for c in s.failures:
            lines.append(f"      fail: {c.message}")
        for c in s.warnings:
            lines.append(f"      warn: {c.message}")
    c = report.counts()
    tail = (f"{c['total']} case(s): {c['pass']} passed, {c['warn']} warned, {c['fail']} failed "
            f"in {report.seconds:.1f} s ({report.workers} worker(s))")
    if report.no_fail and c["fail"]:
        tail += "; --no-fail: exit 0"
    lines.append(tail)
    if report.baseline_written:
        lines.append(f"baseline -> {report.baseline_written}")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------- JSON
def _safe(obj):
    return json_safe(obj)  # the one convention (strings for inf, nan)


def report_json(report) -> dict:
    """The JSON report: verdicts plus each pair's ``brdfdiff compare`` JSON (``result``), which
    carries the reproducibility record."""
    pairs = []
    for p in report.pairs:
        pairs.append({
            "name": p.pair.name,
            "reference": p.pair.reference_label,
            "test": p.pair.test_label,
            "status": p.status,
            "rules": p.pair.rules.as_dict(),
            "seconds": round(p.seconds, 3),
            "surfaces": {s.surface: {"status": s.status,
                                     "checks": [c.as_dict() for c in s.checks],
                                     **({"pixel": s.pixel} if s.pixel else {})}
                         for s in p.surfaces},
            "result": p.result,
        })
    bs = report.config.baseline
    return _safe({
        "format": "brdfdiff-check",
        "version": 1,
        "brdfdiff": version(),
        "status": report.status,
        "exit_code": report.exit_code,
        "no_fail": report.no_fail,
        "counts": report.counts(),
        "seconds": round(report.seconds, 3),
        "workers": report.workers,
        "config": report.config.source,
        "baseline": None if bs.file is None else {
            "file": str(bs.file), "tolerance": bs.tolerance, "epsilon": bs.epsilon,
            "updated": report.baseline_written is not None},
        "pairs": pairs,
    })


def write_json(path, report) -> Path:
    """Write :func:`report_json` atomically (strict JSON)."""
    return write_json_atomic(path, report_json(report))


# -------------------------------------------------------------------------------------- JUnit
def junit_xml(report) -> bytes:
    """JUnit XML (Jenkins/Ant format): one ``<testcase>`` per pair and surface.

    ``classname`` is the pair name, ``name`` the surface.  A failing case has one ``<failure>``
    whose ``message`` lists the failed checks (metric, value, threshold) and whose text has one
    line per check; warnings and passed checks go to ``<system-out>``.
    """
    c = report.counts()
    suites = ET.Element("testsuites", name="brdfdiff check", tests=str(c["total"]),
                        failures=str(c["fail"]), errors="0", time=f"{report.seconds:.3f}")
    suite = ET.SubElement(
        suites, "testsuite", name="brdfdiff check", tests=str(c["total"]),
        failures=str(c["fail"]), errors="0", skipped="0", time=f"{report.seconds:.3f}",
        timestamp=time.strftime("%Y-%m-%dT%H:%M:%S"), hostname=socket.gethostname() or "localhost",
    )
    props = ET.SubElement(suite, "properties")

    for k, v in (("brdfdiff", version()), ("python", platform.python_version()),
                 ("config", report.config.source), ("workers", str(report.workers))):
        ET.SubElement(props, "property", name=k, value=v)
    for p, s in report.cases():
        case = ET.SubElement(suite, "testcase", classname=p.pair.name, name=s.surface,
                             time=f"{p.seconds / max(1, len(p.surfaces)):.3f}")
        fails = s.failures
        if fails:
            f = ET.SubElement(case, "failure", type=fails[0].rule,
                              message="; ".join(x.message for x in fails))
            f.text = "\n".join(f"{x.rule}: {x.metric} value {_fmt(x.value)} threshold "
                               f"{_fmt(x.threshold)}: {x.message}" for x in fails)
        out = [f"reference: {p.pair.reference_label}", f"test: {p.pair.test_label}"]
        out += [f"{k} = {_fmt(v)}" for k, v in s.metrics.items()]
        out += [f"WARN {x.message}" for x in s.warnings]
        out += [f"ok {x.message}" for x in s.checks if x.passed]
        ET.SubElement(case, "system-out").text = "\n".join(out)
    ET.indent(suites)
    return ET.tostring(suites, encoding="utf-8", xml_declaration=True) + b"\n"


def write_junit(path, report) -> Path:
    """Write :func:`junit_xml` atomically."""
    path = Path(path)
    if not path.parent.is_dir():
        raise InvalidInput(f"{path}: directory {path.parent} does not exist")
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(junit_xml(report))
    return path


# ----------------------------------------------------------------------------------- Markdown
def _md(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def markdown_summary(report) -> str:
    """A Markdown summary for CI job pages (``$GITHUB_STEP_SUMMARY``, GitLab artifacts)."""
    c = report.counts()
    cols = _columns(report)
    lines = [f"## brdfdiff check: {report.status.upper()}", "",
             f"{c['total']} case(s): {c['pass']} passed, {c['warn']} warned, {c['fail']} failed "
             f"({report.seconds:.1f} s, {report.workers} worker(s))"
             + (" — `--no-fail`: not failing the job" if report.no_fail and c["fail"] else ""),
             "", "| status | pair | surface | " + " | ".join(cols) + " | notes |",
             "|---|---|---|" + "---:|" * len(cols) + "---|"]
    for p, s in report.cases():
        notes = "; ".join(x.message for x in s.failures + s.warnings)
        cells = " | ".join(_fmt(s.metrics.get(k)) for k in cols)
        lines.append(f"| {_ICON[s.status]} | {_md(p.pair.name)} | {s.surface} | {cells} | "
                     f"{_md(notes)} |")
    return "\n".join(lines) + "\n"


def write_summary(path, report) -> Path:
    """Write :func:`markdown_summary` atomically."""
    return _write_text(path, markdown_summary(report))


# --------------------------------------------------------------------------------------- HTML
_CSS = """body{font-family:system-ui,sans-serif;margin:2em;color:#222}
table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.3em .6em;text-align:left}
.pass{color:#1a7f37}.warn{color:#9a6700}.fail{color:#cf222e;font-weight:bold}
figure{display:inline-block;margin:.5em}figcaption{text-align:center}
img{image-rendering:pixelated;border:1px solid #ccc}section{margin-top:2em}"""


def write_html(out_dir, report) -> Path:
    """An HTML report: a table of every case, then reference, compressed and ΔE2000 map of each
    failing case (PNG files beside ``index.html``).

    Parameters
    ----------
    out_dir : path
        Directory (created); ``index.html`` is written last.
    report : GateReport
        Run with ``want_images=True`` (else failing cases show no images).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    e = html.escape
    cols = _columns(report)
    rows = []
    for p, s in report.cases():
        cells = "".join(f"<td>{_fmt(s.metrics.get(k))}</td>" for k in cols)
        rows.append(f"<tr><td class='{s.status}'>{s.status.upper()}</td><td>{e(p.pair.name)}"
                    f"</td><td>{e(s.surface)}</td>{cells}</tr>")
    sections = []
    for p, s in report.cases():
        if s.status != "fail":
            continue
        stem = slug(p.index, p.pair.name, s.surface)
        figs = []
        if s.images:
            im = s.images
            de = im["maps"]["delta_e2000"]
            files = [(f"{stem}_ref.png", im["reference_display"], "reference"),
                     (f"{stem}_test.png", im["test_display"], "compressed"),
                     (f"{stem}_delta_e2000.png", heatmap_rgb(de, 0.0, None, "inferno", "dE2000"),
                      "ΔE2000 map")]
            for fname, img, caption in files:
                write_png(out / fname, img)
                figs.append(f"<figure><img src='{e(fname)}' alt='{e(caption)}'>"
                            f"<figcaption>{e(caption)}</figcaption></figure>")
        checks = "".join(f"<li>{e(c.message)}</li>" for c in s.failures)
        sections.append(
            f"<section><h2>{e(p.pair.name)} — {e(s.surface)}</h2>"
            f"<p>reference <code>{e(p.pair.reference_label)}</code>, compressed "
            f"<code>{e(p.pair.test_label)}</code></p><ul>{checks}</ul>{''.join(figs)}</section>")
    c = report.counts()
    head = "".join(f"<th>{e(k)}</th>" for k in cols)
    doc = (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
           f"<title>brdfdiff check: {report.status}</title><style>{_CSS}</style></head><body>"
           f"<h1>brdfdiff check: <span class='{report.status}'>{report.status.upper()}</span></h1>"
           f"<p>{c['total']} case(s): {c['pass']} passed, {c['warn']} warned, {c['fail']} failed"
           f"</p><table><tr><th>status</th><th>pair</th><th>surface</th>{head}</tr>"
           f"{''.join(rows)}</table>{''.join(sections)}</body></html>\n")
    return _write_text(out / "index.html", doc)


def write_failing_maps(out_dir, report) -> list[Path]:
    """Difference maps (EXR + PNG) and both renders of every failing case.

    Files are ``NNN-PAIR-SURFACE_{ref,test,delta_e2000,ssim,flip,abs_diff}.{exr,png}``
    (:func:`brdfdiff.maps.write_maps`).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for p, s in report.cases():
        if s.status == "fail" and s.images:
            im = s.images
            written += write_maps(out, im["reference_linear"], im["test_linear"],
                                  im["reference_display"], im["test_display"], im["maps"],
                                  prefix=slug(p.index, p.pair.name, s.surface) + "_")
    return written
