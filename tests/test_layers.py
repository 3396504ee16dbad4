"""The package is built in floors (docs/architecture.md): a module imports only from its own
floor or below, the import graph has no cycle, and an internal import inside a function says
why it is there.

The graph is read from the source with :mod:`ast`, so it holds every import: at module level,
inside functions and methods, and under ``if`` (``TYPE_CHECKING`` blocks excepted: they never
run).  Importing ``a.b.c`` from outside the package ``a.b`` also runs ``a/b/__init__.py``, so
such an import is an edge to the package too.  ``brdfdiff/__init__.py`` imports nothing at
module level (its names load on first use), so it is not such an edge.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {"service": "brdfdiff", "precompute": "brdfdiff.precompute", "tables": "brdfdiff.tables"}

#: The floors, bottom first: module-name prefixes (the longest matching prefix decides).
FLOORS = [
    ("infrastructure", ["brdfdiff.infra", "brdfdiff.errors", "brdfdiff.json_safe",
                        "brdfdiff.lru", "brdfdiff.progress", "brdfdiff.reprs",
                        "brdfdiff.reproducibility"]),
    ("validation", ["brdfdiff.validation"]),
    ("geometry and colour", ["brdfdiff.precompute", "brdfdiff.precompute.surfaces",
                             "brdfdiff.precompute.scene", "brdfdiff.precompute.bounds",
                             "brdfdiff.precompute.tracing", "brdfdiff.precompute.frames",
                             "brdfdiff.precompute.render", "brdfdiff.precompute.coverage",
                             "brdfdiff.display", "brdfdiff.lut", "brdfdiff.imageio",
                             "brdfdiff.notebook", "brdfdiff.notebook.html"]),
    ("table format", ["brdfdiff.tables", "brdfdiff.notebook.tables"]),
    ("BRDFs", ["brdfdiff.brdf"]),
    ("shading, metrics and the blind spot", ["brdfdiff.shading", "brdfdiff.metrics",
                                             "brdfdiff.maps", "brdfdiff.blindspot"]),
    ("offline stage", ["brdfdiff.precompute.build", "brdfdiff.precompute.build_file",
                       "brdfdiff.precompute.anneal", "brdfdiff.precompute.optimize",
                       "brdfdiff.precompute.recipes",
                       "brdfdiff.precompute.plot"]),
    ("engine", ["brdfdiff.request", "brdfdiff.table_store",
                "brdfdiff.reference_cache", "brdfdiff.results", "brdfdiff.surface_choice",
                "brdfdiff.engine", "brdfdiff.warmup", "brdfdiff.batch",
                "brdfdiff.notebook.results", "brdfdiff.notebook.batch"]),
    ("front ends", ["brdfdiff", "brdfdiff.api", "brdfdiff.cli", "brdfdiff.http",
                    "brdfdiff.gate", "brdfdiff.notebook.gate", "brdfdiff.testing",
                    "brdfdiff.pytest_plugin", "brdfdiff.experiments",
                    "brdfdiff.precompute.prebuild"]),
]


def _modules() -> dict[str, tuple[Path, bool]]:
    found = {}
    for folder, package in FOLDERS.items():
        for path in (ROOT / folder).rglob("*.py"):
            parts = list(path.relative_to(ROOT / folder).with_suffix("").parts)
            is_package = parts[-1] == "__init__"
            if is_package:
                parts = parts[:-1]
            found[".".join([package, *parts])] = (path, is_package)
    return found


MODULES = _modules()


def floor_of(module: str) -> int:
    """Index in :data:`FLOORS` of the longest prefix of ``module``."""
    best, best_len = None, -1
    for index, (_, prefixes) in enumerate(FLOORS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best_len:
                best, best_len = index, len(prefix)
    if best is None:
        raise AssertionError(f"{module} is on no floor: add it to FLOORS and the architecture")
    return best


def _owner(name: str) -> str | None:
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


class Import:
    def __init__(self, source, target, line, in_function, reason):
        self.source, self.target, self.line = source, target, line
        self.in_function, self.reason = in_function, reason

    def __repr__(self):
        return f"{self.source}:{self.line} -> {self.target}"


def _imports() -> list[Import]:
    found = []
    for module, (path, is_package) in MODULES.items():
        text = path.read_text()
        lines = text.splitlines()
        tree = ast.parse(text)
        package = module if is_package else module.rpartition(".")[0]
        parent = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")
                    base = base[:len(base) - node.level + 1]
                    origin = ".".join(base + ([node.module] if node.module else []))
                else:
                    origin = node.module or ""
                # ``from pkg import sub`` needs the module pkg.sub; a name that is not a
                # module is an attribute of pkg itself (its __init__)
                subs = [f"{origin}.{alias.name}" for alias in node.names]
                names = subs + ([origin] if any(s not in MODULES for s in subs) else [])
            else:
                continue
            in_function, type_checking, up = False, False, node
            while up in parent:
                up = parent[up]
                in_function |= isinstance(up, ast.FunctionDef | ast.AsyncFunctionDef)
                type_checking |= isinstance(up, ast.If) and "TYPE_CHECKING" in ast.unparse(up.test)
            if type_checking:
                continue
            first = lines[node.lineno - 1]
            above = lines[node.lineno - 2].strip() if node.lineno > 1 else ""
            reason = ("#" in first) or above.startswith("#")
            targets = set()
            for name in names:
                owner = _owner(name) if name.startswith("brdfdiff") else None
                if owner is None or owner == module or owner == "brdfdiff":  # lazy root
                    continue
                targets.add(owner)
                # a package's __init__ runs when a module inside it is imported from outside
                pkg = owner.rpartition(".")[0]
                while pkg and pkg != "brdfdiff" and not module.startswith(pkg + "."):
                    if module != pkg:
                        targets.add(pkg)
                    pkg = pkg.rpartition(".")[0]
            found += [Import(module, t, node.lineno, in_function, reason) for t in targets]
    return found


IMPORTS = _imports()


def test_every_module_is_on_a_floor():
    for module in MODULES:
        floor_of(module)


def test_no_import_from_a_higher_floor():
    upward = [f"{i!r} (floor {FLOORS[floor_of(i.source)][0]!r} imports "
              f"{FLOORS[floor_of(i.target)][0]!r})"
              for i in IMPORTS if floor_of(i.target) > floor_of(i.source)]
    assert not upward, "imports from a higher floor:\n" + "\n".join(upward)


def test_import_graph_has_no_cycle():
    graph: dict[str, set[str]] = {m: set() for m in MODULES}
    for i in IMPORTS:
        graph[i.source].add(i.target)
    # Tarjan's strongly connected components, iteratively
    index, low, stack, on_stack, cycles, counter = {}, {}, [], set(), [], [0]

    def visit(root):
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter[0]
                    counter[0] += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        cycles.append(sorted(component))

    for module in sorted(graph):
        if module not in index:
            visit(module)
    assert not cycles, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)


def test_imports_inside_functions_say_why():
    silent = [repr(i) for i in IMPORTS if i.in_function and not i.reason]
    assert not silent, ("internal imports inside functions without a reason (a comment on the "
                        "line or the line above):\n" + "\n".join(sorted(set(silent))))


@pytest.mark.parametrize("module", ["brdfdiff.engine", "brdfdiff.metrics"])
def test_the_checker_sees_function_level_imports(module):
    # the reader itself: a known module's imports are found (a reader that found none would
    # pass the tests above vacuously)
    assert any(i.source == module for i in IMPORTS)
