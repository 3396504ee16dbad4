"""The table store: direction tables by name and size, read from disk or built from the
shipped recipes on first use, and kept in memory with their shading form.

:class:`TableStore` is what every front end hands the engine (:mod:`brdfdiff.engine`); one
store per process is :func:`default_store`.  File naming is
:mod:`brdfdiff.tables.naming`'s, the HDF5 layout ``tables/FORMAT.md``'s.
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path

from brdfdiff.errors import InvalidInput, NotFound
from brdfdiff.infra.kernels import ensure_kernels
from brdfdiff.infra.userdirs import tables_dir
from brdfdiff.precompute.build_file import build_to_file
from brdfdiff.precompute.recipes import shipped_recipes, shipped_stacks
from brdfdiff.precompute.render import RENDERER_VERSION
from brdfdiff.tables.naming import mismatch, table_file_name
from brdfdiff.tables.schema import LoadedTable, TableError, read_table
from brdfdiff.tables.stackfile import StackTable, read_stack_table
from brdfdiff.validation import MAX_SIDE

from .shading import ShadingTable

_log = logging.getLogger("brdfdiff.tables")

__all__ = ["TableStore", "StackTable", "default_store"]


class TableStore:
    """Direction tables by name and size, built from the recipes when missing.

    Parameters
    ----------
    directory : path, optional
        Where built tables live (default :func:`brdfdiff.infra.userdirs.tables_dir`: the
        user cache or ``$BRDFDIFF_TABLES``).  The table ``NAME`` at ``W`` x ``H`` is the file
        ``NAME@WxH.h5`` (:mod:`brdfdiff.tables.naming`).
    build_missing : bool
        Build (and write) a table that is not on disk, or whose file does not match (another
        size, renderer version or recipe: reported with a warning, then replaced); otherwise
        raise :class:`~brdfdiff.errors.NotFound` saying why.
    log : callable, optional
        Called with a progress line when a table is built.
    """

    def __init__(self, directory=None, build_missing: bool = True, log=None):
        self.directory = Path(directory) if directory else tables_dir()
        self.build_missing = build_missing
        self.log = log
        self._recipes = shipped_recipes()
        self._stacks = shipped_stacks()
        self._lock = threading.Lock()
        self._building: dict[tuple[str, int, int], threading.Lock] = {}  # one per table
        self._tables: dict[tuple[str, int, int], LoadedTable | StackTable] = {}
        self._shading: dict[tuple[str, int, int], ShadingTable] = {}
        self._view_shading: dict[tuple[str, int, int], list[ShadingTable]] = {}
        self._in_memory: dict[str, tuple[int, int]] = {}  # added tables without a recipe

    def names(self) -> list[str]:
        """Names of every table the store can provide from recipes: one per recipe, then the
        stacks."""
        return list(self._recipes) + list(self._stacks)

    def servable_names(self) -> list[str]:
        """:meth:`names` and the tables :meth:`add`-ed under a name of their own."""
        return self.names() + list(self._in_memory)

    def is_stack(self, name: str) -> bool:
        return name in self._stacks

    def recipe(self, name: str):
        """The recipe ``name``: a :class:`~brdfdiff.tables.direction_table.Recipe` or a
        :class:`StackRecipe`."""
        if name in self._recipes:
            return self._recipes[name]
        if name in self._stacks:
            return self._stacks[name]
        raise NotFound(f"unknown surface {name!r}; available: {', '.join(self.names())}",
                       kind="surface")

    def default_size(self, name: str) -> tuple[int, int]:
        if name in self._in_memory and name not in self._recipes:
            return self._in_memory[name]
        r = self.recipe(name)
        return r.width, r.height

    def path(self, name: str, size: tuple[int, int] | None = None) -> Path:
        """File of the table ``name`` at ``size`` (W, H; default the recipe's):
        ``NAME@WxH.h5`` (:func:`brdfdiff.tables.naming.table_file_name`, the one
        naming rule); names come only from the recipes."""
        r = self.recipe(name)
        w, h = size or (r.width, r.height)
        return self.directory / table_file_name(r.name, w, h)

    def add(self, name: str, table, size: tuple[int, int] | None = None) -> None:
        """Serve ``table`` (a :class:`~brdfdiff.tables.schema.LoadedTable`, in memory) as
        ``name`` at ``size`` (default: the table's own), instead of reading or building it.

        ``name`` may be a recipe's (the table then stands in for that recipe's at that size:
        tests) or a name of its own, served at that one size and never read or built (the
        warm-up's ``"synthetic"`` table); :meth:`servable_names` lists both.
        """
        size = size or (table.width, table.height)
        if name not in self._recipes and name not in self._stacks:
            with self._lock:  # a name of its own holds one table, at one size
                old = self._in_memory.get(name)
                if old is not None:
                    for held in (self._tables, self._shading, self._view_shading):
                        held.pop((name, *old), None)
                self._in_memory[name] = (int(size[0]), int(size[1]))
        key = self._key(name, size)
        with self._lock:
            self._tables[key] = table
            self._shading.pop(key, None)
            self._view_shading.pop(key, None)

    def _key(self, name, size):
        if name in self._in_memory and name not in self._recipes and name not in self._stacks:
            own = self._in_memory[name]
            if size is not None and tuple(size) != own:
                raise NotFound(f"table {name} is held at {own[0]}x{own[1]} only, not "
                               f"{size[0]}x{size[1]}", kind="surface")
            return (name, *own)
        r = self.recipe(name)
        w, h = size or (r.width, r.height)
        if not (0 < w <= MAX_SIDE and 0 < h <= MAX_SIDE):
            raise InvalidInput(f"resolution {w}x{h} outside 1..{MAX_SIDE}")
        return (r.name, int(w), int(h))

    def get(self, name: str, size: tuple[int, int] | None = None,
            stop=None) -> LoadedTable | StackTable:
        """The table ``name`` at ``size``, reading or building it once: a
        :class:`~brdfdiff.tables.schema.LoadedTable` for a surface recipe, a
        :class:`~brdfdiff.tables.stackfile.StackTable` (its views) for a stack.

        A build holds only that table's lock: lookups of other tables (and the service's
        requests on them) go on while a stack is built in the background.  ``stop`` (a
        :class:`threading.Event`) is checked between the views of a stack build: once set,
        :class:`brdfdiff.errors.BuildStopped` is raised and nothing is written.
        """
        key = self._key(name, size)
        with self._lock:
            table = self._tables.get(key)
            if table is not None:
                return table
            build_lock = self._building.setdefault(key, threading.Lock())
        with build_lock:
            with self._lock:
                table = self._tables.get(key)
            if table is None:
                table = self._load_or_build(*key, stop=stop)
                with self._lock:
                    self._tables[key] = table
            return table

    def peek(self, name: str, size: tuple[int, int] | None = None
             ) -> tuple[str, LoadedTable | StackTable | None]:
        """The table ``name`` at ``size`` if it can be had at once, and its state; never
        waits for a build and never builds.

        A table held in memory is returned as it is.  A table on disk whose build lock is
        free is read (a read, not a build: a few milliseconds) and kept, as :meth:`get` would.
        Nothing else is done: a table being built (its lock is held, by :meth:`get` in
        another thread) is reported as such, and a missing one is left to whoever builds it.

        Returns
        -------
        (state, table) : (str, LoadedTable or StackTable or None)
            ``state`` is ``"ready"`` (``table`` is given), ``"building"`` (another thread
            holds the table's lock: it is being read or built), ``"pending"`` (not on disk,
            or its file does not match: the next :meth:`get` builds it) or ``"missing"`` (not
            on disk and this store may not build).  ``table`` is None unless ready.
        """
        key = self._key(name, size)
        with self._lock:
            table = self._tables.get(key)
            if table is not None:
                return "ready", table
            build_lock = self._building.setdefault(key, threading.Lock())
        if not build_lock.acquire(blocking=False):
            return "building", None
        try:
            with self._lock:
                table = self._tables.get(key)
            if table is not None:
                return "ready", table
            if name in self._in_memory and name not in self._recipes \
                    and name not in self._stacks:
                return "missing", None  # a table of its own that was never added
            table, reasons = self.check_file(name, key[1:])
            if table is None or reasons:
                return ("pending" if self.build_missing else "missing"), None
            with self._lock:
                self._tables[key] = table
            return "ready", table
        finally:
            build_lock.release()

    def shading(self, name: str, size: tuple[int, int] | None = None) -> ShadingTable:
        """Lit pixels of the table, ready to shade (a stack: its views stacked vertically)."""
        key = self._key(name, size)
        return self._shading_of(key, self.get(name, size))

    def _shading_of(self, key, table) -> ShadingTable:
        with self._lock:
            st = self._shading.get(key)
            if st is None:
                st = ShadingTable.from_arrays(table.data, name=table.name, digest=table.digest)
                self._shading[key] = st
            return st

    def table_and_views(self, name: str, size: tuple[int, int] | None = None
                        ) -> tuple[LoadedTable | StackTable, list[ShadingTable]]:
        """The table ``name`` at ``size`` (:meth:`get`) and one :class:`ShadingTable` per
        view (``[shading(name)]`` for a single table), in one lookup: what the engine needs
        of a surface."""
        key = self._key(name, size)
        table = self.get(name, size)
        if not self.is_stack(name):
            return table, [self._shading_of(key, table)]
        with self._lock:
            views = self._view_shading.get(key)
            if views is None:
                views = [ShadingTable.from_table(v) for v in table.views]
                self._view_shading[key] = views
            return table, views

    def view_shadings(self, name: str, size: tuple[int, int] | None = None) -> list[ShadingTable]:
        """One :class:`ShadingTable` per view: ``[shading(name)]`` for a single table."""
        return self.table_and_views(name, size)[1]

    def check_file(self, name: str, size: tuple[int, int] | None = None):
        """Read the file of ``name`` at ``size`` and say whether it may serve.

        Returns
        -------
        (table, reasons) : (LoadedTable or StackTable or None, list of str)
            ``table`` is None when there is no file or it cannot be read (``reasons`` then
            says why, or is empty for no file).  A table read with reasons does not serve:
            another size, renderer version or recipe (:func:`~brdfdiff.tables.naming.
            mismatch`).  A store that may not build accepts a table of another renderer
            version (it has nothing better).
        """
        w, h = size or self.default_size(name)
        path = self.path(name, (w, h))
        if not path.is_file():
            return None, []
        try:
            table = self._read(name, path)
        except (TableError, KeyError, OSError) as exc:
            return None, [f"it cannot be read ({exc})"]
        current = RENDERER_VERSION if self.build_missing else None
        return table, mismatch(table, self.recipe(name).with_size(w, h), current)

    def _load_or_build(self, name: str, w: int, h: int, stop=None) -> LoadedTable | StackTable:
        path = self.path(name, (w, h))
        table, reasons = self.check_file(name, (w, h))
        if table is not None and not reasons:
            return table
        what = "stack" if self.is_stack(name) else "table"
        if reasons:
            note = f"{path}: not used, {'; '.join(reasons)}"
            if not self.build_missing:
                raise NotFound(f"{what} {name} {w}x{h}: {note}")
            _log.warning("%s; rebuilding it (the file is replaced)", note)
            if self.log:
                self.log(f"replacing {path}: {'; '.join(reasons)}")
        elif not self.build_missing:
            raise NotFound(f"{what} {name} {w}x{h} is not built ({path})")
        recipe = self.recipe(name).with_size(w, h)
        ensure_kernels("tables", stop=stop)  # on a machine without prebuilt kernels: said
        _log.info("building %s %s %dx%d (first use; written to %s)", what, name, w, h, path)
        t0 = time.perf_counter()
        self.directory.mkdir(parents=True, exist_ok=True)
        done = build_to_file(recipe, path, stop=stop)
        if not self.log:  # else the store's own line below says it
            _log.info("built %s %s %dx%d in %.2f s", what, name, w, h,
                      time.perf_counter() - t0)
        if self.log:
            views = f" ({done['views']} views)" if self.is_stack(name) else ""
            self.log(f"built {what} {name}{views} {w}x{h} in "
                     f"{time.perf_counter() - t0:.2f} s -> {path}")
        return self._read(name, path)

    def _read(self, name: str, path: Path) -> LoadedTable | StackTable:
        return read_stack_table(path, name) if self.is_stack(name) else read_table(path)


_DEFAULT_STORE: TableStore | None = None
_STORE_LOCK = threading.Lock()


def default_store() -> TableStore:
    """The process-wide store the API uses when given none (tables in the user cache)."""
    global _DEFAULT_STORE
    with _STORE_LOCK:
        if _DEFAULT_STORE is None:
            _DEFAULT_STORE = TableStore()
        return _DEFAULT_STORE
