"""The table format, the contract between the offline stage that writes direction tables and
the engine that reads them, with the shipped recipes and the format documents.

Modules: :mod:`~brdfdiff.tables.direction_table` (``Recipe``, ``DirectionTable``: a table in
memory), :mod:`~brdfdiff.tables.naming` (the file name ``NAME@WxH.h5``, recipe digests, why a
file may not serve), :mod:`~brdfdiff.tables.schema` (one table's HDF5 file) and
:mod:`~brdfdiff.tables.stackfile` (view stacks).  Package data: the recipes
(``recipes/*.json``, ``recipes/stacks/*.json``, read by :mod:`brdfdiff.precompute.recipes`) and
``FORMAT.md``, ``BRDF_FORMAT.md``.  Built tables are never written here (they go to
:func:`brdfdiff.infra.userdirs.tables_dir`).  This package re-exports nothing.
"""
