"""Every third-party module the production code imports is named in ``requirements.txt``.

``make run`` and the production image install ``requirements.txt`` (the lock) alone, while the
tests run with the dev requirements too, which pull in more (``requests`` arrives through
schemathesis): a production import satisfied only by a dev or a transitive package passes
every test and crashes the worker on a fresh machine (issue 17). Read by AST from every module
of ``analysis/`` and ``dynerr_web/`` (imports inside functions too; ``if TYPE_CHECKING:`` blocks
are not run, so they are left out), each import name mapped to its distribution through
``importlib.metadata.packages_distributions()``. CI also imports every module in a venv built
from ``requirements.txt`` alone (``.ci/smoke_make_run.py``).
"""

from __future__ import annotations

import ast
import re
import sys
from importlib.metadata import packages_distributions
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]
PRODUCTION = ("analysis", "dynerr_web")
FIRST_PARTY = set(PRODUCTION)


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _runtime_imports(tree: ast.AST) -> set[str]:
    """Top-level names of the absolute imports a module runs (not under TYPE_CHECKING)."""
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def production_imports() -> dict[str, list[str]]:
    """Third-party import name -> the production files importing it."""
    out: dict[str, list[str]] = {}
    for top in PRODUCTION:
        for path in sorted((ROOT / top).rglob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
            for name in _runtime_imports(tree):
                if name in FIRST_PARTY or name in sys.stdlib_module_names:
                    continue
                out.setdefault(name, []).append(str(path.relative_to(ROOT)))
    return out


def required_distributions(path: Path = ROOT / "requirements.txt") -> set[str]:
    names = set()
    for line in path.read_text().splitlines():
        line = line.split("#")[0].strip()
        if line and not line.startswith("-"):
            names.add(canonicalize_name(Requirement(line).name))
    return names


def uncovered(
    imports: dict[str, list[str]], required: set[str], dists: dict[str, list[str]]
) -> list[str]:
    bad = []
    for name, files in sorted(imports.items()):
        provided = {canonicalize_name(d) for d in dists.get(name, [])}
        if not provided:
            bad.append(f"{name} (imported by {files[0]}) is installed by no distribution")
        elif not provided & required:
            bad.append(
                f"{name} (imported by {', '.join(files[:3])}) comes from "
                f"{', '.join(sorted(provided))}, which requirements.txt does not name"
            )
    return bad


def test_every_production_import_is_named_in_requirements_txt():
    imports = production_imports()
    # The scan sees the imports it must (a scan that finds nothing would pass vacuously).
    assert {"django", "numpy", "scipy", "celery", "pyhanko", "urllib3"} <= set(imports)
    assert uncovered(imports, required_distributions(), packages_distributions()) == []


def test_the_check_fails_for_an_import_that_only_a_dev_or_transitive_package_brings():
    # What issue 17 found: requests imported, installed (through schemathesis), not required.
    tree = ast.parse("import numpy\nfrom requests.adapters import HTTPAdapter\n")
    imports = {name: ["x.py"] for name in _runtime_imports(tree)}
    bad = uncovered(imports, {"numpy"}, packages_distributions())
    assert len(bad) == 1 and re.match(r"requests .* comes from requests, which", bad[0])


def test_imports_inside_functions_count_and_type_checking_ones_do_not():
    tree = ast.parse(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    import pandas\nelse:\n    import yaml\n"
        "def f():\n    import cryptography.x509\n    from . import sibling\n"
    )
    assert _runtime_imports(tree) == {"typing", "yaml", "cryptography"}
