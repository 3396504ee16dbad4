"""Rich displays in Jupyter: the ``_repr_html_`` of brdfdiff's results, reports, tables and BRDFs.

Evaluating a :class:`~brdfdiff.results.CompareResult` (or one of its
:class:`~brdfdiff.results.SurfaceResult`), the report of :func:`brdfdiff.check` /
:func:`brdfdiff.testing.assert_brdf_close` (:class:`~brdfdiff.gate.runner.GateReport`), a
direction table or view stack (:func:`brdfdiff.load_table`), a BRDF
(:func:`brdfdiff.load_brdf`) or a :class:`~brdfdiff.batch.BatchResult` as the last expression
of a notebook cell shows it as HTML.  One module per displayed object:

* :mod:`brdfdiff.notebook.results`: a comparison: per surface, the metrics with the direction
  that is better, the share of the BRDF difference the surface sees (with the CLI's and the
  gate's warning below one half), thumbnails of both renders, of the difference maps the
  result holds and of the blind-spot picture;
* :mod:`brdfdiff.notebook.gate`: a gate report: its verdict table (pair, surface, metric,
  value, limit, rule, status) and the images of failing cases when the run kept them;
* :mod:`brdfdiff.notebook.tables`: a table or a stack: its attributes and coverage figures
  (the unfolded onion-slice cells of HFM16 Fig. 10 and the isotropic cells) and its mask;
* a BRDF: its description and two previews (a sphere under a point light, the
  incidence-plane curves) are beside the BRDFs, :func:`brdfdiff.brdf.preview.brdf_html`;
* :mod:`brdfdiff.notebook.batch`: a batch: one row per test and surface, and each metric
  plotted across the tests.

Pure rendering: every function only builds strings (HTML with inline PNG images as base64
``data:`` URIs, :func:`brdfdiff.imageio.encode_png`); nothing is read or written.

Size
----
One display is at most :attr:`HtmlBudget.max_bytes` bytes of HTML (default 1 MB), so a
notebook stays small: thumbnails are first drawn with the longest side
:attr:`HtmlBudget.thumbnail_side`, then shrunk (down to
:attr:`HtmlBudget.min_thumbnail_side`), then images are left out, least useful first, and
the display says so (:mod:`brdfdiff.notebook.html`).  The text is never cut, except the rows
of a gate report's verdict table or a batch's table beyond :attr:`HtmlBudget.max_rows`
(failing and warning rows are kept first).  Change the limits for the process with
:func:`set_display`, or for a block with :func:`display_options`::

    import brdfdiff.notebook
    brdfdiff.notebook.set_display(max_bytes=4_000_000, thumbnail_side=480)
    with brdfdiff.notebook.display_options(max_bytes=200_000):
        display(result)

This package's own names are those options (:mod:`brdfdiff.notebook.html`); it imports none
of the displays, so that importing one of them loads only what it draws.
"""

from .html import HtmlBudget, display_options, set_display

__all__ = ["HtmlBudget", "set_display", "display_options"]
