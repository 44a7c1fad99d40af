"""Fixtures of the web tests: a private media folder per test, role users, the real data."""

from __future__ import annotations

from pathlib import Path

import pytest

from dynerr_web.core import roles


@pytest.fixture(autouse=True, scope="session")
def _static_root_exists():
    """WhiteNoise warns on every request when STATIC_ROOT is missing (before collectstatic)."""
    from django.conf import settings

    Path(settings.STATIC_ROOT).mkdir(parents=True, exist_ok=True)


@pytest.fixture(autouse=True)
def _private_media(settings, tmp_path):
    """Each test stores its raw files in its own folder, so 'nothing left behind' is checkable."""
    # FileSystemStorage drops its cached location when MEDIA_ROOT changes (setting_changed).
    settings.MEDIA_ROOT = tmp_path / "media"
    settings.MEDIA_ROOT.mkdir()
    yield settings.MEDIA_ROOT


def media_files(root: Path) -> list[Path]:
    """Stored files; a raw file's parsed cache (``parsed-*.npz`` beside it) is part of it and
    not counted, an orphan cache (its raw file gone) is."""
    files = [p for p in Path(root).rglob("*") if p.is_file()]
    raw_dirs = {p.parent for p in files if not _is_parsed_cache(p)}
    return [p for p in files if not (_is_parsed_cache(p) and p.parent in raw_dirs)]


def parsed_caches(root: Path) -> list[Path]:
    """The parsed-record caches (:mod:`dynerr_web.rawfiles.parsecache`) under `root`."""
    return [p for p in Path(root).rglob("parsed-*.npz") if p.is_file()]


def _is_parsed_cache(p: Path) -> bool:
    return p.name.startswith("parsed-") and p.suffix == ".npz"


@pytest.fixture
def media_root(_private_media) -> Path:
    return _private_media


@pytest.fixture
def user_factory(db):
    from tests.web.factories import make_user

    return make_user


@pytest.fixture
def role_users(db) -> dict:
    """One user per role, keyed by role name."""
    from tests.web.factories import make_user

    return {r: make_user(role=r, username=f"u-{r}") for r in roles.ALL_ROLES}
