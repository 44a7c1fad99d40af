"""Shared fixtures. Settings switch to DYNERR_ENV=test by themselves under pytest."""

import ctypes
import os
from pathlib import Path

import pytest

# ---- One BLAS thread per test process --------------------------------------------------------
#: ``make test`` runs one pytest-xdist worker per core; OpenBLAS starts a thread per core in each
#: of them, and on a busy machine its threads spin waiting for a core: a 1500 × 136 complex
#: matrix-vector product took 30 ms instead of 0.5 ms (the Monte Carlo of the uncertainty
#: budget spent half its time there). The workers, and the Celery workers and servers the tests
#: start, inherit the variables (they start after this file is read); this process has loaded
#: numpy already, so its OpenBLAS libraries are told directly. The numbers do not change: each
#: output element is computed by one thread, in the same order, whatever the thread count.
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
for _name in BLAS_THREAD_VARIABLES:
    os.environ.setdefault(_name, "1")


def _limit_loaded_openblas(n: int) -> list[str]:
    """Call ``*openblas_set_num_threads*`` of every OpenBLAS this process has loaded (numpy's
    and scipy's own copies); the paths of those told."""
    told = []
    try:
        maps = Path("/proc/self/maps").read_text().splitlines()
    except OSError:  # not Linux: the variables above still reach the workers
        return told
    paths = sorted({line.split()[-1] for line in maps if "openblas" in line.rsplit("/", 1)[-1]})
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for symbol in (
            "scipy_openblas_set_num_threads64_",
            "scipy_openblas_set_num_threads",
            "openblas_set_num_threads64_",
            "openblas_set_num_threads",
        ):
            setter = getattr(lib, symbol, None)
            if setter is not None:
                setter(ctypes.c_int(n))
                told.append(path)
                break
    return told


if os.environ["OPENBLAS_NUM_THREADS"] == "1":
    _limit_loaded_openblas(1)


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


# ---- Tests marked with their context: `pytest -m app_testing` runs one area ---------------------
_ROOT = Path(__file__).resolve().parents[1]
#: The apps (every dynerr_web package with an AppConfig) and the numerics library.
APPS = (*sorted(p.parent.name for p in (_ROOT / "dynerr_web").glob("*/apps.py")), "analysis")
_WEB_APPS = tuple(a for a in APPS if a != "analysis")

#: Apps of the test files that are not under tests/web/<app>/ (api, ui, security, browser,
#: services), by file name; "*" is every web app (role matrices, the schema, every page).
#: A file not named here is marked by the keywords of its name (_KEYWORDS), else app_core;
#: ``pytestmark = pytest.mark.app("testing", ...)`` in a file adds apps of its own.
APPS_OF_FILE: dict[str, tuple[str, ...]] = {
    # tests/web/api
    "test_api_docs": ("core",),
    "test_bench_runs_api": ("testing",),
    "test_error_codes_api": ("core", "testing"),
    "test_list_filters": ("testing", "lab", "registry", "certification"),
    "test_roles_matrix": ("*",),
    "test_schemathesis": ("*",),
    "test_sea_trials_and_series_api": ("testing",),
    "test_api_lows": ("testing", "registry"),
    "test_backend_killed": ("core", "testing"),
    "test_raw_file_links": ("testing", "rawfiles"),
    "test_service_unavailable": ("core",),
    "test_upload_parameters": ("testing",),
    "test_upload_options": ("testing",),
    # tests/web/ui
    "test_lists": ("testing", "lab", "registry"),
    "test_page_access_by_role": ("*",),
    "test_polish": ("core",),
    "test_profile_pages": ("lab",),
    "test_query_counts": ("*",),
    "test_run_page": ("testing",),
    "test_run_page_motion_check": ("testing",),
    "test_run_upload": ("testing",),
    "test_russian_notes": ("core",),
    "test_russian_translation": ("core",),
    # tests/web/security
    "test_audit_secrets": ("core",),
    "test_exports_and_commands": ("core", "insight"),
    "test_integrity": ("testing", "certification"),
    "test_raw_files": ("testing", "rawfiles"),
    "test_readers_cannot_write": ("*",),
    "test_upload_limits": ("testing",),
    "test_content_mac": ("testing", "rawfiles", "certification"),
    # tests/browser
    "test_accessibility": ("*",),
    "test_certificate_flow": ("certification",),
    "test_content_security_policy": ("core",),
    "test_dead_ends": ("*",),
    "test_impact_review_flow": ("lab",),
    "test_page_layout": ("core",),
    "test_registry_flow": ("registry",),
    "test_upload_flow": ("testing",),
    "test_live_run": ("testing",),
    "test_calibration_file_download": ("lab",),
    "test_certificate_page_records": ("certification",),
    "test_column_picker_flow": ("testing",),
    "test_lead_menu_and_russian_labels": ("core", "insight"),
    "test_one_bench_log_two_devices": ("testing",),
    "test_sea_trial_hand_off": ("testing",),
    "test_one_interval": ("testing", "certification"),
    "test_phone_runs_table": ("testing",),
    "test_plots_without_webgl": ("insight", "testing"),
    "test_plots_load_when_near_view": ("insight", "testing"),
    "test_stated_risks_flow": ("certification",),
    # tests/services
    "test_fault_recovery": ("testing",),
    "test_idempotency_race": ("testing",),
    "test_production_stack": ("core",),
    "test_tamper_evidence": ("core", "testing", "certification"),
    "test_worker_end_to_end": ("testing",),
    "test_capture_reconciler_only": ("core",),
    "test_capture_upgrade": ("core",),
    "test_contexts_upgrade": ("*",),
}
#: Words in a test file's name that name its app (for files APPS_OF_FILE does not list).
_KEYWORDS = (
    ("bench_run", "testing"),
    ("run_", "testing"),
    ("upload", "testing"),
    ("series", "testing"),
    ("raw_file", "rawfiles"),
    ("certificate", "certification"),
    ("tolerance", "certification"),
    ("sea_trial", "testing"),
    ("profile", "lab"),
    ("program", "lab"),
    ("device", "registry"),
    ("registry", "registry"),
    ("customer", "registry"),
    ("bench", "lab"),
    ("standard", "lab"),
    ("impact", "lab"),
    ("stat", "insight"),
    ("dashboard", "insight"),
    ("webhook", "insight"),
    ("notification", "insight"),
    ("home", "insight"),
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
SERIAL_FILES = ("web/core/test_settings.py", "web/insight/notifications/test_webhook_ssrf.py")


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
