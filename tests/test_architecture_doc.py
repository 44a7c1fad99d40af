"""docs/ARCHITECTURE.md stays a map (≤ 200 lines) whose five recipes name files that exist,
and the places of the statistic and condition recipes are counted against the code: a figure
is one ``figure_api`` per URL, one ``_…_from`` per figure, one condition per ``CHECKS`` entry."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAP = ROOT / "docs" / "ARCHITECTURE.md"
#: The places each recipe names today (issue: a statistic and a condition each in ≤ 3 places
#: is the goal; these are the measured counts, lowered when a recipe gets shorter).
RECIPE_PLACES = {
    "A dashboard statistic": 11,
    "A spectral estimator": 8,
    "A log format (reader)": 5,
    "A certification condition": 6,
    "A worker job": 9,
}
_PATH = re.compile(r"`((?:dynerr_web|analysis|templates|static|tests|locale|docs)/[^`\s]*)`")


def _recipes() -> dict[str, list[str]]:
    text = MAP.read_text(encoding="utf-8")
    part = text.split("## Recipes", 1)[1]
    out: dict[str, list[str]] = {}
    for block in re.split(r"\n### \d+\. ", part)[1:]:
        title, _, body = block.partition("\n")
        out[title.strip()] = re.findall(r"^\d+\. (.+)$", body, flags=re.M)
    return out


def test_the_map_is_short_and_holds_the_five_recipes():
    assert len(MAP.read_text(encoding="utf-8").splitlines()) <= 200
    assert list(_recipes()) == list(RECIPE_PLACES)


def test_each_recipe_counts_its_places():
    got = {title: len(items) for title, items in _recipes().items()}
    assert got == RECIPE_PLACES


def test_every_file_a_recipe_names_exists():
    text = MAP.read_text(encoding="utf-8").split("## Recipes", 1)[1]
    missing = []
    for path in _PATH.findall(text):
        path = path.rstrip(".,;:")
        if "<" in path or "NNNN" in path:  # a new file's pattern
            path = path[: path.index("<" if "<" in path else "NNNN")].rsplit("/", 1)[0]
        if not (ROOT / path).exists():
            missing.append(path)
    assert not missing, missing


def _calls(path: Path, name: str) -> int:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return sum(
        isinstance(n, ast.Call) and getattr(n.func, "id", None) == name for n in ast.walk(tree)
    )


def test_a_figure_is_one_figure_api_call_one_url_and_one_builder():
    api = ROOT / "dynerr_web/insight/stats/api.py"
    urls = (ROOT / "dynerr_web/insight/stats/api_urls.py").read_text(encoding="utf-8")
    figures = _calls(api, "figure_api")
    # the batch and device detail views are pages of their own, not dashboard figures
    assert figures == len(re.findall(r"api\.\w+API\.as_view\(\)", urls)) - 2
    builders = [
        n.name
        for n in ast.parse(
            (ROOT / "dynerr_web/insight/stats/selectors/figures.py").read_text()
        ).body
        if isinstance(n, ast.FunctionDef) and re.fullmatch(r"_\w+_from", n.name)
    ]
    assert len(builders) >= figures


def test_a_condition_is_one_check_in_checks():
    src = (ROOT / "dynerr_web/certification/conditions.py").read_text(encoding="utf-8")
    tree = ast.parse(src)
    checks = next(
        n.value
        for n in tree.body
        if isinstance(n, ast.AnnAssign) and getattr(n.target, "id", None) == "CHECKS"
    )
    assert isinstance(checks, ast.Tuple | ast.List)
    named = {getattr(c.args[0], "value", None) for c in checks.elts if isinstance(c, ast.Call)}
    assert len(named) == len(checks.elts)  # each check named once
