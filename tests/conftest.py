"""Shared fixtures. Settings switch to DYNERR_ENV=test by themselves under pytest."""

import os
from pathlib import Path

import pytest


def _real_data_dir() -> Path:
    env = os.environ.get("DYNERR_REAL_DATA")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "real"


@pytest.fixture(scope="session")
def real_data() -> Path:
    """Folder of the real third-party logs (read in place, never copied)."""
    path = _real_data_dir()
    if not path.is_dir():
        pytest.skip(f"real data folder {path} is absent (set DYNERR_REAL_DATA)")
    return path.resolve()


@pytest.fixture(autouse=True)
def _default_language():
    """A test must not leave Russian active, or its counters in the cache, for the next one."""
    yield
    from django.core.cache import cache
    from django.utils import translation

    translation.deactivate()
    cache.clear()  # throttle and login-failure counters belong to one test


# ---- Tests marked with their app: `pytest -m app_benchruns` runs one area ---------------------
_ROOT = Path(__file__).resolve().parents[1]
#: The apps (every dynerr_web package with an AppConfig) and the numerics library.
APPS = (*sorted(p.parent.name for p in (_ROOT / "dynerr_web").glob("*/apps.py")), "analysis")
_WEB_APPS = tuple(a for a in APPS if a != "analysis")

#: Apps of the test files that are not under tests/web/<app>/ (api, ui, security, browser,
#: services), by file name; "*" is every web app (role matrices, the schema, every page).
#: A file not named here is marked by the keywords of its name (_KEYWORDS), else app_core;
#: ``pytestmark = pytest.mark.app("benchruns", ...)`` in a file adds apps of its own.
APPS_OF_FILE: dict[str, tuple[str, ...]] = {
    # tests/web/api
    "test_api_docs": ("core",),
    "test_bench_runs_api": ("benchruns",),
    "test_error_codes_api": ("core", "benchruns"),
    "test_list_filters": ("benchruns", "seastates", "devices", "certificates", "references"),
    "test_roles_matrix": ("*",),
    "test_schemathesis": ("*",),
    "test_sea_trials_and_series_api": ("references", "benchruns"),
    "test_api_lows": ("references", "customers", "devices"),
    "test_backend_killed": ("core", "benchruns"),
    "test_raw_file_links": ("benchruns", "references", "rawfiles"),
    "test_service_unavailable": ("core",),
    "test_upload_parameters": ("benchruns",),
    # tests/web/ui
    "test_lists": ("benchruns", "benches", "devices", "seastates", "references"),
    "test_page_access_by_role": ("*",),
    "test_polish": ("core",),
    "test_profile_pages": ("seastates",),
    "test_query_counts": ("*",),
    "test_run_page": ("benchruns",),
    "test_run_page_motion_check": ("benchruns",),
    "test_run_upload": ("benchruns",),
    "test_russian_notes": ("core",),
    "test_russian_translation": ("core",),
    # tests/web/security
    "test_audit_secrets": ("core",),
    "test_exports_and_commands": ("core", "stats"),
    "test_integrity": ("benchruns", "certificates"),
    "test_raw_files": ("benchruns", "rawfiles"),
    "test_readers_cannot_write": ("*",),
    "test_upload_limits": ("benchruns",),
    "test_content_mac": ("benchruns", "rawfiles", "certificates"),
    # tests/browser
    "test_accessibility": ("*",),
    "test_certificate_flow": ("certificates",),
    "test_content_security_policy": ("core",),
    "test_dead_ends": ("*",),
    "test_impact_review_flow": ("standards",),
    "test_page_layout": ("core",),
    "test_registry_flow": ("devices",),
    "test_upload_flow": ("benchruns",),
    "test_calibration_file_download": ("standards",),
    "test_certificate_page_records": ("certificates",),
    "test_column_picker_flow": ("benchruns",),
    "test_lead_menu_and_russian_labels": ("core", "stats"),
    "test_one_bench_log_two_devices": ("benchruns", "references"),
    "test_sea_trial_hand_off": ("benchruns", "references"),
    "test_one_interval": ("benchruns", "certificates"),
    "test_phone_runs_table": ("benchruns",),
    "test_plots_without_webgl": ("stats", "benchruns"),
    "test_plots_load_when_near_view": ("stats", "benchruns"),
    "test_stated_risks_flow": ("certificates",),
    # tests/services
    "test_fault_recovery": ("benchruns",),
    "test_idempotency_race": ("benchruns",),
    "test_production_stack": ("core",),
    "test_tamper_evidence": ("core", "benchruns", "certificates"),
    "test_worker_end_to_end": ("benchruns",),
    "test_capture_reconciler_only": ("core",),
    "test_capture_upgrade": ("core",),
}
#: Words in a test file's name that name its app (for files APPS_OF_FILE does not list).
_KEYWORDS = (
    ("bench_run", "benchruns"),
    ("run_", "benchruns"),
    ("upload", "benchruns"),
    ("series", "benchruns"),
    ("raw_file", "rawfiles"),
    ("certificate", "certificates"),
    ("tolerance", "certificates"),
    ("sea_trial", "references"),
    ("profile", "seastates"),
    ("program", "seastates"),
    ("device", "devices"),
    ("registry", "devices"),
    ("customer", "devices"),
    ("bench", "benches"),
    ("standard", "standards"),
    ("impact", "standards"),
    ("stat", "stats"),
    ("dashboard", "stats"),
    ("webhook", "notifications"),
    ("notification", "notifications"),
    ("home", "home"),
)


def pytest_configure(config):
    config.addinivalue_line("markers", "app(*names): the apps a test exercises beyond its folder")
    for app in APPS:
        config.addinivalue_line("markers", f"app_{app}: tests of {app} (pytest -m app_{app})")


def apps_of(path: Path, explicit: tuple[str, ...] = ()) -> set[str]:
    """The apps a test file exercises: its folder, else its file name; plus `explicit`."""
    parts = path.resolve().relative_to(_ROOT).parts
    found = set(explicit)
    if parts[:2] == ("tests", "analysis"):
        found.add("analysis")
    elif parts[:2] == ("tests", "web") and len(parts) > 3 and parts[2] in _WEB_APPS:
        found.add(parts[2])
    else:
        stem = path.stem
        named = APPS_OF_FILE.get(stem) or tuple(a for word, a in _KEYWORDS if word in stem)
        found.update(named or ("core",))
    if "*" in found:
        found.update(_WEB_APPS)
    return found & set(APPS)  # an app named before it exists (rawfiles, home) is left out


#: Test folders that start processes and servers of their own (a Celery worker, redis-server,
#: gunicorn, Chromium against a live server) or share a Redis database: under pytest-xdist
#: (``make test`` runs ``-n auto --dist loadgroup``) they run one after another on one worker,
#: the rest of the suite spread over the others.
SERIAL_FOLDERS = ("services", "browser")
#: Files whose subprocesses share one fixed DYNERR_VAR_DIR (settings checks under production
#: settings): in the same group, so two never write it at once.
SERIAL_FILES = ("web/core/test_settings.py", "web/notifications/test_webhook_ssrf.py")


def pytest_collection_modifyitems(config, items):
    for item in items:
        explicit = tuple(name for mark in item.iter_markers("app") for name in mark.args)
        for app in sorted(apps_of(Path(str(item.fspath)), explicit)):
            item.add_marker(f"app_{app}")
        path = Path(str(item.fspath))
        here = Path(__file__).parent
        parts = path.relative_to(here).parts if path.is_relative_to(here) else ()
        serial = bool(parts) and (parts[0] in SERIAL_FOLDERS or "/".join(parts) in SERIAL_FILES)
        if serial or item.get_closest_marker("serial"):
            item.add_marker(pytest.mark.xdist_group("stack"))
