"""Fixtures of the security tests: one of everything a route can name, and a signing key."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
from django.core.cache import cache

from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from tests.web import factories as F
from tests.web.certification.factories import make_issued, make_key
from tests.web.ui.conftest import make_series, make_trial


@pytest.fixture(scope="session")
def signing_key(tmp_path_factory):
    return make_key(tmp_path_factory.mktemp("signing"))


@pytest.fixture
def signing(settings, signing_key):
    settings.CERT_SIGNING_P12 = str(signing_key)
    settings.CERT_SIGNING_P12_PASSWORD = "demo"
    cache.clear()  # the verification page's throttle


@pytest.fixture
def everything(db, signing, django_capture_on_commit_callbacks) -> SimpleNamespace:
    """A finished run with an issued certificate, a queued run, a series, a sea trial, a
    program and a tolerance: every id a route takes."""
    qa = F.make_user(role=roles.QA_OPERATOR)
    program = F.make_program(user=qa)
    device = F.make_device(batch=F.make_batch())
    with django_capture_on_commit_callbacks(execute=True):
        series = make_series(device=device, bench=program.bench, operator=qa)
        trial = make_trial(device=device, program=program, profile=program.profile, user=qa)
    run, _sim = F.make_run(program=program, device=device, operator=qa)
    cert = make_issued()  # its own tolerance first, then the finished run it certifies
    done = cert.run
    return SimpleNamespace(
        qa=qa,
        program=program,
        profile=program.profile,
        bench=program.bench,
        device=device,
        model=device.device_model,
        type=device.device_model.device_type,
        batch=device.batch,
        run=run,
        done=done,
        raw=done.raw_files.get(),
        series=series,
        trial=trial,
        cert=cert,
        tolerance=cert.tolerance,
        audit=AuditEntry.objects.order_by("-seq").first(),
    )
