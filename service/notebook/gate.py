"""The rich display of a gate report (:class:`~brdfdiff.gate.runner.GateReport`, the report of
:func:`brdfdiff.check` and :func:`brdfdiff.testing.assert_brdf_close`): its verdict, the table
of every check (pair, surface, metric, value, limit, rule, status; failing and warning rows
kept first beyond :attr:`~brdfdiff.notebook.html.HtmlBudget.max_rows`) and the images of
the failing cases the run kept."""

from __future__ import annotations

from .html import (
    _NOTE,
    HtmlBudget,
    _e,
    _gallery,
    _kv_table,
    _num,
    _Picture,
    _render,
    _wrap,
    options,
)
from .results import _thumb_display, _thumb_map

__all__ = ["gate_html"]


def _check_status(check) -> str:
    return "pass" if check.passed else check.severity


def gate_html(report, opts: HtmlBudget | None = None) -> str:
    """The rich display of a :class:`~brdfdiff.gate.runner.GateReport`: its verdict, the table
    of every check (pair, surface, metric, value, limit, rule, status) and the images of the
    failing cases the run kept (``want_images``)."""
    opts = opts or options
    c = report.counts()
    status = report.status
    head = [f'<div><b>brdfdiff check</b>: <span class="{_e(status)}">{_e(status.upper())}</span>'
            f" · {c['total']} case(s): {c['pass']} passed, {c['warn']} warned, {c['fail']} "
            f"failed in {report.seconds:.1f} s ({report.workers} worker(s)) · exit code "
            f"{report.exit_code}" + (" (no_fail)" if report.no_fail and c["fail"] else "")
            + "</div>"]
    pairs = [(p.pair.name, f"<code>{_e(p.pair.reference_label)}</code> vs "
                           f"<code>{_e(p.pair.test_label)}</code>") for p in report.pairs]
    head.append(_kv_table(pairs))
    head.append(_NOTE)
    rows = []  # (keep first?, html)
    for p, s in report.cases():
        if not s.checks:
            rows.append((s.status != "pass",
                         f"<tr><td>{_e(p.pair.name)}</td><td>{_e(s.surface)}</td>"
                         f'<td colspan="4" class="note">no rule</td>'
                         f'<td class="{_e(s.status)}">{_e(s.status)}</td></tr>'))
        for chk in s.checks:
            st = _check_status(chk)
            rows.append((st != "pass",
                         f'<tr title="{_e(chk.message)}"><td>{_e(p.pair.name)}</td>'
                         f"<td>{_e(s.surface)}</td><td>{_e(chk.metric)}</td>"
                         f'<td class="num">{_e(_num(chk.value))}</td>'
                         f'<td class="num">{_e(_num(chk.threshold))}</td>'
                         f'<td>{_e(chk.rule)}</td><td class="{_e(st)}">{_e(st)}</td></tr>'))
    keep = set()
    for want in (True, False):  # failing and warning rows first, then passing ones
        for i, (bad, _) in enumerate(rows):
            if bad == want and len(keep) < opts.max_rows:
                keep.add(i)
    table = ("<table><thead><tr><th>pair</th><th>surface</th><th>metric</th><th>value</th>"
             "<th>limit</th><th>rule</th><th>status</th></tr></thead><tbody>"
             + "".join(r for i, (_, r) in enumerate(rows) if i in keep) + "</tbody></table>")
    body = [table]
    if len(keep) < len(rows):
        body.append(f'<p class="note">{len(rows) - len(keep)} of {len(rows)} rows not shown '
                    f"(passing rows first; brdfdiff.notebook.set_display(max_rows=...)).</p>")
    for p, s in report.cases():
        im = s.images
        if s.status != "fail" or not im:
            continue
        body.append(f"<h4>{_e(p.pair.name)}: {_e(s.surface)} (fail)</h4>")
        body.append("<ul>" + "".join(f"<li>{_e(x.message)}</li>" for x in s.failures)
                    + "</ul>")
        label = f"{p.pair.name} {s.surface}"
        pics = [_Picture(f"{label}: reference",
                         lambda side, a=im["reference_display"]: _thumb_display(a, side), 3),
                _Picture(f"{label}: test",
                         lambda side, a=im["test_display"]: _thumb_display(a, side), 3)]
        for name, values in im.get("maps", {}).items():
            pics.append(_Picture(f"{label}: {name} map",
                                 lambda side, n=name, v=values: _thumb_map(n, v, side), 1))
        body += _gallery(pics)
    return _render(_wrap(head + body), opts)
