"""Many tests against one reference, as one table: :class:`BatchResult`.

:func:`brdfdiff.compare_batch` (the Python form of ``POST /v1/compare/batch``) and
``brdfdiff compare REF TEST1 TEST2 ...`` return or print it: one row per test and surface,
with the surface's metrics and the ``visible_fraction`` of its blind-spot report.  The
individual :class:`~brdfdiff.results.CompareResult` of each test stay in
:attr:`BatchResult.results`, in the order of the tests.

The table leaves as records (:meth:`BatchResult.to_records`), CSV (:meth:`BatchResult.to_csv`,
the :mod:`csv` module) or a pandas ``DataFrame`` (:meth:`BatchResult.to_pandas`, when pandas
is installed: brdfdiff does not depend on it).  In a notebook it displays as a table with a
thumbnail of each test's render and a plot of each metric across the tests
(:func:`brdfdiff.notebook.batch.batch_html`); its ``repr`` is at most 10 lines.  No engine:
the results are computed by :func:`brdfdiff.engine.compare_many`.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Sequence
from pathlib import Path

from .errors import InvalidInput
from .infra.atomic import atomic_path
from .notebook.batch import batch_html
from .notebook.html import brdf_label
from .reprs import ShortRepr, block, clip, num, surface_line

__all__ = ["BatchResult", "KEY_COLUMNS"]

#: The columns of every record before the metrics (``visible_fraction`` comes after them).
KEY_COLUMNS = ("test", "index", "surface")


class BatchResult(ShortRepr):
    """The results of one reference compared with several tests, as one table.

    Parameters
    ----------
    results : sequence of CompareResult
        One per test, in order (:func:`brdfdiff.engine.compare_many`).
    labels : sequence of str, optional
        A name per test (default: each test BRDF's label,
        :func:`brdfdiff.notebook.html.brdf_label` of ``result.test``).

    Attributes
    ----------
    results : list of CompareResult
        ``results[i]`` is the full result of test ``i`` (its images, maps, blind-spot reports
        and reproducibility record).
    labels : list of str
        The name of each test, as the ``test`` column shows it.
    reference : dict
        The reference's description (``results[0].reference``).
    metrics : list of str
        The metric columns: every metric of any result, in the order first met.

    Notes
    -----
    A row is one (test, surface) pair: ``test`` (its label), ``index`` (its position, from 0),
    ``surface`` (the surface name the result records), each metric (None where that surface
    has no such value) and ``visible_fraction`` (None without a blind-spot report, or when the
    report has none: identical BRDFs).
    """

    def __init__(self, results: Sequence, labels: Sequence[str] | None = None):
        self.results = list(results)
        if labels is None:
            labels = [brdf_label(r.test) for r in self.results]
        elif isinstance(labels, str) or len(labels) != len(self.results):
            count = "a string" if isinstance(labels, str) else f"{len(labels)} labels"
            raise InvalidInput(f"labels: expected one label per test ({len(self.results)}), "
                               f"got {count}")
        self.labels = [str(v) for v in labels]
        self.reference = self.results[0].reference if self.results else {}
        names: list[str] = []
        for r in self.results:
            for s in r.surfaces.values():
                names += [k for k in s.metrics if k not in names]
        self.metrics = names

    # ------------------------------------------------------------------------------ table
    def __len__(self) -> int:
        """The number of tests."""
        return len(self.results)

    @property
    def columns(self) -> list[str]:
        """The record keys, in order: test, index, surface, the metrics, visible_fraction."""
        return [*KEY_COLUMNS, *self.metrics, "visible_fraction"]

    def to_records(self) -> list[dict]:
        """One dict per test and surface (tests in order, then each result's surfaces).

        Returns
        -------
        list of dict
            Keys :attr:`columns`: ``test`` (str), ``index`` (int), ``surface`` (str), each
            metric (float, or None where the surface lacks it), ``visible_fraction`` (float
            or None).  The values are the individual results' own, not rounded.
        """
        rows = []
        for index, (label, result) in enumerate(zip(self.labels, self.results, strict=True)):
            for name, s in result.surfaces.items():
                row = {"test": label, "index": index, "surface": name}
                for m in self.metrics:
                    v = s.metrics.get(m)
                    row[m] = None if v is None else float(v)
                b = s.blind_spot
                vf = None if b is None else getattr(b, "visible_fraction", None)
                row["visible_fraction"] = None if vf is None else float(vf)
                rows.append(row)
        return rows

    def to_csv(self, path_or_buffer=None) -> str | None:
        """The records as CSV (header :attr:`columns`; the :mod:`csv` module's quoting).

        Parameters
        ----------
        path_or_buffer : str, os.PathLike or text file, optional
            A path: written atomically (a temporary name beside it, then a rename; the
            directory must exist).  A file object open for text: written to it.  None: the
            text is returned.

        Returns
        -------
        str or None
            The CSV text when ``path_or_buffer`` is None, else None.

        Notes
        -----
        Lines end in ``\\n``.  Floats are written exactly (``repr``: ``float(cell)`` gives the
        value back); a missing value (None) is an empty cell; non-finite values are ``inf``,
        ``-inf``, ``nan``.
        """
        if path_or_buffer is None:
            out = io.StringIO()
            self._write_csv(out)
            return out.getvalue()
        if isinstance(path_or_buffer, str | os.PathLike):
            final = Path(path_or_buffer)
            if not (final.parent if str(final.parent) else Path(".")).is_dir():
                raise InvalidInput(f"path_or_buffer: directory {final.parent} does not exist")
            with atomic_path(final) as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
                self._write_csv(f)
            return None
        if not callable(getattr(path_or_buffer, "write", None)):
            raise TypeError(f"path_or_buffer: expected a path or a text file, got "
                            f"{type(path_or_buffer).__name__}")
        self._write_csv(path_or_buffer)
        return None

    def _write_csv(self, f) -> None:
        writer = csv.DictWriter(f, fieldnames=self.columns, lineterminator="\n")
        writer.writeheader()
        writer.writerows({k: ("" if v is None else v) for k, v in row.items()}
                         for row in self.to_records())

    def to_pandas(self):
        """The records as a ``pandas.DataFrame`` (columns :attr:`columns`; None as NaN).

        Raises
        ------
        ImportError
            When pandas is not installed (brdfdiff does not depend on it; :meth:`to_records`
            and :meth:`to_csv` need nothing more).
        """
        try:
            import pandas as pd  # optional: brdfdiff does not depend on pandas
        except ImportError as exc:
            raise ImportError("BatchResult.to_pandas needs pandas, which is not installed "
                              "(pip install pandas); to_records() and to_csv() work "
                              "without it") from exc
        return pd.DataFrame.from_records(self.to_records(), columns=self.columns)

    def to_text(self, first: int = 0, label_width: int = 40) -> str:
        """The table as aligned text: ``#``, test, surface, the metrics, visible_fraction.

        Parameters
        ----------
        first : int
            The number of the first test in the ``#`` column (``brdfdiff compare`` counts
            from 1, as its ``== TEST k`` headers).
        label_width : int
            Longest test label shown (longer ones are cut with ``…``).

        Returns
        -------
        str
            Columns are separated by at least two spaces and no cell holds two spaces in a
            row; numbers have 4 significant digits (:func:`brdfdiff.reprs.num`).
        """
        head = ["#", "test", "surface", *self.metrics, "visible_fraction"]
        rows = [[str(r["index"] + first), " ".join(clip(r["test"], label_width).split()),
                 r["surface"], *(num(r[m]) for m in self.metrics), num(r["visible_fraction"])]
                for r in self.to_records()]
        widths = [max(len(c) for c in col) for col in zip(head, *rows, strict=True)]
        text_cols = {1, 2}

        def line(cells):
            return "  ".join(c.ljust(w) if k in text_cols else c.rjust(w)
                             for k, (c, w) in enumerate(zip(cells, widths, strict=True)))

        out = [line(head), "-" * sum(widths + [2 * (len(widths) - 1)])]
        return "\n".join([*out, *(line(r).rstrip() for r in rows)])

    # ----------------------------------------------------------------------------- display
    def __repr__(self) -> str:
        """The short form (at most 10 lines): the reference, then one row per test and
        surface with its headline metrics and visible_fraction."""
        n = len(self.results)
        surfaces = sorted({s for r in self.results for s in r.surfaces})
        rows = [f"reference  {brdf_label(self.reference)}"]
        width = min(max((len(label) for label in self.labels), default=0), 24)
        digits = len(str(max(n - 1, 0)))
        for k, (label, result) in enumerate(zip(self.labels, self.results, strict=True)):
            for name, s in result.surfaces.items():
                head = f"{k:>{digits}}  {clip(label, 24).ljust(width)}  {name}"
                rows.append(surface_line(head, s.metrics, s.blind_spot))
        return block(f"BatchResult: {n} test{'s' if n != 1 else ''} x {len(surfaces)} "
                     f"surface{'s' if len(surfaces) != 1 else ''}", rows,
                     "more rows (.to_records(), .to_csv(), .results[i])")

    def _repr_html_(self) -> str:
        """Jupyter's rich display (:func:`brdfdiff.notebook.batch.batch_html`)."""
        return batch_html(self)
