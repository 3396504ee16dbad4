"""The shipped table recipes (``recipes/*.json``, ``recipes/stacks/*.json``) and the format
documents (``FORMAT.md``, ``BRDF_FORMAT.md``), installed as package data of ``brdfdiff.tables``.

Nothing here is code: :mod:`brdfdiff.precompute.recipes` reads these files.  Built tables are
never written here (they go to :func:`brdfdiff.infra.userdirs.tables_dir`).
"""
