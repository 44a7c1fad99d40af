"""The app graph stays layered: no two apps import each other, and no module imports another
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
    ("dynerr_web/benchruns/apps.py", "_reinstall_guard", "dynerr_web.rawfiles.models"),
    ("dynerr_web/certificates/apps.py", "_certificate_heads", "dynerr_web.core.audit"),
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
    assert {"core", "devices", "benchruns", "home"} <= _apps()
    assert "core" in app_edges()["benchruns"]
    assert "benchruns" in app_edges()["home"]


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
