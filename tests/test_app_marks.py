"""Every test is marked with its context, so `pytest -m app_<context>` runs one area
(tests/conftest.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.conftest import APPS, APPS_OF_FILE, apps_of

ROOT = Path(__file__).resolve().parents[1]
CROSS_CUTTING = (
    "tests/web/api",
    "tests/web/ui",
    "tests/web/security",
    "tests/browser",
    "tests/services",
)


def test_a_test_under_an_app_folder_is_marked_with_that_app():
    assert apps_of(ROOT / "tests/web/testing/benchruns/test_curves.py") == {"testing"}
    assert apps_of(ROOT / "tests/web/insight/stats/test_pages.py") == {"insight"}
    assert apps_of(ROOT / "tests/analysis/test_spectral.py") == {"analysis"}


def test_a_cross_cutting_test_is_marked_by_its_file_name_or_its_own_marks():
    assert apps_of(ROOT / "tests/web/api/test_bench_runs_api.py") == {"testing"}
    assert apps_of(ROOT / "tests/web/ui/test_run_page.py") == {"testing"}
    assert apps_of(ROOT / "tests/web/ui/test_profile_pages.py") == {"lab"}
    assert apps_of(ROOT / "tests/browser/test_registry_flow.py") == {"registry"}
    # every web app for a role matrix; explicit marks add to the file's apps
    assert apps_of(ROOT / "tests/web/api/test_roles_matrix.py") == set(APPS) - {"analysis"}
    assert apps_of(ROOT / "tests/web/ui/test_polish.py", ("insight",)) == {"core", "insight"}
    # a new file not in the table: the words of its name, else core
    assert apps_of(ROOT / "tests/web/ui/test_certificate_banner.py") == {"certification"}
    assert apps_of(ROOT / "tests/web/ui/test_something_new.py") == {"core"}


@pytest.mark.parametrize("folder", CROSS_CUTTING)
def test_every_cross_cutting_test_file_is_named_in_the_table(folder):
    files = sorted(p.stem for p in (ROOT / folder).glob("test_*.py"))
    assert files, folder
    assert [f for f in files if f not in APPS_OF_FILE] == []


def test_every_app_has_its_marker(pytestconfig):
    markers = "\n".join(pytestconfig.getini("markers"))
    for app in APPS:
        assert f"app_{app}:" in markers
