"""The context graph stays layered: no two contexts import each other, and no module imports another
``dynerr_web`` module inside a function except ``AppConfig.ready()`` (where a registry is
filled). Read from the source by AST, so the check needs no Django and sees every file.

No two apps import each other (the allow-list is empty); the function-level imports allowed
are the three that cannot be at the top, each with its reason. A new entry means a new cycle
or a lazy import that hides one. ``lint-imports`` (pyproject.toml) checks the layer order itself.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "dynerr_web"

# Two-way app pairs still allowed, as sorted (a, b).
ALLOWED_TWO_WAY_PAIRS: set[tuple[str, str]] = set()

# Function-level imports of dynerr_web modules still allowed: (file, function, module).
ALLOWED_FUNCTION_IMPORTS: set[tuple[str, str, str]] = {
    # The Celery app module is imported before Django's apps are ready (the worker's
    # startup), so the sweep it runs at worker start imports core.jobs lazily.
    ("dynerr_web/celery.py", "sweep_stale_work", "dynerr_web.core"),
    # Handlers that AppConfig.ready() connects (post_migrate, the certificate's audit heads):
    # apps.py is imported before the models are, so what they need is imported when called.
    ("dynerr_web/testing/apps.py", "_reinstall_guard", "dynerr_web.rawfiles.models"),
    ("dynerr_web/certification/apps.py", "_certificate_heads", "dynerr_web.core.audit"),
}


def _apps() -> set[str]:
    return {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}


def _sources():
    for path in sorted(PACKAGE.rglob("*.py")):
        if "migrations" in path.parts:
            continue
        yield path, ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def _imported_modules(node: ast.Import | ast.ImportFrom) -> list[str]:
    """The absolute modules an import statement names (relative imports stay in their app)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    return [node.module] if node.level == 0 and node.module else []


def app_edges() -> dict[str, set[str]]:
    """``{app: {apps it imports}}`` over every module of ``dynerr_web`` (any nesting)."""
    apps = _apps()
    edges: dict[str, set[str]] = defaultdict(set)
    for path, tree in _sources():
        parts = path.relative_to(PACKAGE).parts
        if len(parts) < 2 or parts[0] not in apps:
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                for module in _imported_modules(node):
                    bits = module.split(".")
                    if (
                        bits[0] == "dynerr_web"
                        and len(bits) > 1
                        and bits[1] in apps
                        and bits[1] != parts[0]
                    ):
                        edges[parts[0]].add(bits[1])
    return edges


def two_way_pairs() -> set[tuple[str, str]]:
    edges = app_edges()
    return {
        tuple(sorted((a, b)))
        for a, targets in edges.items()
        for b in targets
        if a in edges.get(b, set())
    }


class _FunctionImports(ast.NodeVisitor):
    """``(qualified function name, module)`` of each absolute ``dynerr_web`` import made
    inside a function, except in an ``AppConfig``'s ``ready`` method."""

    def __init__(self) -> None:
        self.scope: list[tuple[str, str]] = []  # ("class"|"def", name)
        self.found: list[tuple[str, str]] = []
        self.app_configs: set[str] = set()

    def visit_ClassDef(self, node: ast.ClassDef) -> None:
        bases = {getattr(b, "id", getattr(b, "attr", "")) for b in node.bases}
        if "AppConfig" in bases:
            self.app_configs.add(node.name)
        self.scope.append(("class", node.name))
        self.generic_visit(node)
        self.scope.pop()

    def visit_FunctionDef(self, node: ast.FunctionDef | ast.AsyncFunctionDef) -> None:
        self.scope.append(("def", node.name))
        self.generic_visit(node)
        self.scope.pop()

    visit_AsyncFunctionDef = visit_FunctionDef

    def _in_ready(self) -> bool:
        return (
            len(self.scope) >= 2
            and self.scope[-1] == ("def", "ready")
            and self.scope[-2][0] == "class"
            and self.scope[-2][1] in self.app_configs
        )

    def _visit_import(self, node: ast.Import | ast.ImportFrom) -> None:
        if not any(kind == "def" for kind, _ in self.scope) or self._in_ready():
            return
        name = ".".join(n for _, n in self.scope)
        for module in _imported_modules(node):
            if module.split(".")[0] == "dynerr_web":
                self.found.append((name, module))

    visit_Import = _visit_import
    visit_ImportFrom = _visit_import


def function_level_imports() -> set[tuple[str, str, str]]:
    out = set()
    for path, tree in _sources():
        visitor = _FunctionImports()
        visitor.visit(tree)
        rel = path.relative_to(ROOT).as_posix()
        out |= {(rel, fn, module) for fn, module in visitor.found}
    return out


def test_the_measure_sees_the_app_graph():
    # The AST reading itself: the apps are found and a known downward edge is seen, so an
    # empty result below cannot come from a walk that read nothing.
    assert {"core", "registry", "testing", "insight"} <= _apps()
    assert "core" in app_edges()["testing"]
    assert "testing" in app_edges()["insight"]


def test_no_two_apps_import_each_other_beyond_the_allow_list():
    new = two_way_pairs() - ALLOWED_TWO_WAY_PAIRS
    assert not new, f"apps importing each other (break the upward edge): {sorted(new)}"


def test_the_allowed_two_way_pairs_still_exist():
    # An entry whose cycle is gone is taken off the list, so the list only shrinks.
    gone = ALLOWED_TWO_WAY_PAIRS - two_way_pairs()
    assert not gone, f"take these off ALLOWED_TWO_WAY_PAIRS: {sorted(gone)}"


def test_function_level_imports_only_in_app_config_ready():
    new = function_level_imports() - ALLOWED_FUNCTION_IMPORTS
    assert not new, (
        "imports of dynerr_web inside functions (import at the top; a cycle "
        f"means an upward edge to break, or a registry filled in ready()): "
        f"{sorted(new)}"
    )


def test_the_allowed_function_level_imports_still_exist():
    gone = ALLOWED_FUNCTION_IMPORTS - function_level_imports()
    assert not gone, f"take these off ALLOWED_FUNCTION_IMPORTS: {sorted(gone)}"


def test_a_ready_import_is_not_counted_but_one_elsewhere_is():
    source = (
        "from django.apps import AppConfig\n"
        "class C(AppConfig):\n"
        "    def ready(self):\n"
        "        from dynerr_web.core import pages\n"
        "    def other(self):\n"
        "        from dynerr_web.core import jobs\n"
        "def f():\n"
        "    import dynerr_web.core.roles\n"
        "    from . import models\n"
    )
    visitor = _FunctionImports()
    visitor.visit(ast.parse(source))
    assert visitor.found == [("C.other", "dynerr_web.core"), ("f", "dynerr_web.core.roles")]


# ---- modules: no circle, no file over 1 000 lines -------------------------------------------

#: The size above which a production module is split by concern (a package whose
#: ``__init__`` re-exports the public names, as ``certificates/services/`` is).
MAX_MODULE_LINES = 1000


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _targets(module: str, is_package: bool, node: ast.Import | ast.ImportFrom, known) -> set:
    """The ``dynerr_web`` modules an import statement loads, relative imports resolved.

    ``from . import statement`` names the submodule, not the package being initialised."""
    if isinstance(node, ast.Import):
        return {a.name for a in node.names} & known
    if node.module == "__future__":
        return set()
    if node.level:
        base = module.split(".") if is_package else module.split(".")[:-1]
        base = base[: len(base) - (node.level - 1)]
        source = ".".join([*base, node.module] if node.module else base)
    else:
        source = node.module or ""
    subs = {f"{source}.{a.name}" for a in node.names} & known
    whole = {source} if len(subs) < len(node.names) else set()
    return (subs | whole) & known


def module_graph() -> dict[str, set[str]]:
    """``{module: {dynerr_web modules it imports}}``, imports inside functions included
    (except in ``AppConfig.ready()``, which runs once every module is loaded)."""
    sources = {_module_name(path): (path, tree) for path, tree in _sources()}
    known = set(sources)
    graph: dict[str, set[str]] = {m: set() for m in known}
    for module, (path, tree) in sources.items():
        ready_imports = set()
        for cls in ast.walk(tree):
            if isinstance(cls, ast.ClassDef) and "AppConfig" in {
                getattr(b, "id", getattr(b, "attr", "")) for b in cls.bases
            }:
                for fn in cls.body:
                    if isinstance(fn, ast.FunctionDef) and fn.name == "ready":
                        ready_imports |= {id(n) for n in ast.walk(fn)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom) and id(node) not in ready_imports:
                graph[module] |= _targets(module, path.name == "__init__.py", node, known)
        graph[module].discard(module)
    return graph


def module_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            w = next(children, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def test_the_cycle_finder_sees_a_circle_and_a_lazy_one():
    assert module_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert module_cycles({"a": {"b"}, "b": set()}) == []
    # the circle that was: selectors imported services inside a function
    tree = ast.parse("def f():\n    from .services import _decide\n")
    node = next(n for n in ast.walk(tree) if isinstance(n, ast.ImportFrom))
    known = {"dynerr_web.certification.services", "dynerr_web.certification.selectors"}
    assert _targets("dynerr_web.certification.selectors", False, node, known) == {
        "dynerr_web.certification.services"
    }


def test_no_module_circle_in_dynerr_web():
    graph = module_graph()
    assert "dynerr_web.certification.models" in graph["dynerr_web.certification.selectors"]
    assert not module_cycles(graph), module_cycles(graph)


def test_no_production_module_over_the_size_limit():
    long = {
        path.relative_to(ROOT).as_posix(): n
        for path, _tree in _sources()
        if (n := len(path.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES
    }
    assert not long, f"split these by concern (≤ {MAX_MODULE_LINES} lines): {long}"
