"""Fixtures of the certificate tests: a session signing key, role users, a finished run."""

from __future__ import annotations

import pytest
from django.core.cache import cache

from dynerr_web.core import roles
from tests.web import factories as F

from .factories import make_done_run, make_key


@pytest.fixture(scope="session")
def signing_key(tmp_path_factory):
    """One self-signed demo key for the session (RSA key generation is the slow part)."""
    return make_key(tmp_path_factory.mktemp("signing"))


@pytest.fixture(autouse=True)
def _signing_settings(settings, signing_key):
    settings.CERT_SIGNING_P12 = str(signing_key)
    settings.CERT_SIGNING_P12_PASSWORD = "demo"
    settings.SITE_URL = "https://lab.example"
    cache.clear()  # the verification page's throttle counts per test


@pytest.fixture
def operator(db):
    return F.make_user(role=roles.QA_OPERATOR, first_name="Olga", last_name="Operator")


@pytest.fixture
def lead(db):
    return F.make_user(role=roles.QA_LEAD, first_name="Lev", last_name="Lead")


@pytest.fixture
def auditor(db):
    return F.make_user(role=roles.AUDITOR)


@pytest.fixture
def done_run(db):
    return make_done_run()
