"""A lost database connection or a full / read-only media storage answers 503 with a code
(JSON on the API, the lab's page in a browser), never a 500, and keeps nothing (issue 19,
items 4 and 5). The failures are injected where they happen: the row's save (the database
closing the connection) and the storage's write (the kernel's errno)."""

from __future__ import annotations

import errno

import pytest
from django.conf import settings
from django.core.files.storage import FileSystemStorage
from django.db import InterfaceError, OperationalError
from django.urls import reverse

from dynerr_web.rawfiles.models import RawFile
from dynerr_web.testing.benchruns.models import BenchRun
from tests.web import factories as F
from tests.web.conftest import media_files

pytestmark = pytest.mark.django_db

DB_DOWN = [
    OperationalError("server closed the connection unexpectedly"),
    InterfaceError("connection already closed"),
]
DISK = [
    OSError(errno.ENOSPC, "No space left on device"),
    OSError(errno.EROFS, "Read-only file system"),
    PermissionError(errno.EACCES, "Permission denied"),
]


def _inject(monkeypatch, exc):
    def fail(*args, **kwargs):
        raise exc

    if isinstance(exc, (OperationalError, InterfaceError)):
        monkeypatch.setattr(RawFile, "save", fail)
    else:
        monkeypatch.setattr(FileSystemStorage, "_save", fail)


def _expected_code(exc) -> str:
    return "storage_unavailable" if isinstance(exc, OSError) else "database_unavailable"


def _fresh_log(world):
    # The world's run log with one more newline: other bytes, so not the stored file again.
    return F.uploaded("fresh.csv", F.simulated_csv(world["sim"]).read() + b"\n")


def _api_upload(client, world):
    return client.post(
        "/api/v1/bench-runs/",
        {
            "device": world["device"].serial,
            "bench": world["bench"].code,
            "program": world["program"].code,
            "method": "spectral",
            "log": _fresh_log(world),
        },
        format="multipart",
    )


@pytest.mark.parametrize("exc", DB_DOWN + DISK, ids=lambda e: type(e).__name__ + str(e.args[0]))
def test_an_api_upload_answers_503_with_a_code_and_keeps_nothing(
    world, clients, monkeypatch, media_root, exc
):
    runs, raws = BenchRun.objects.count(), RawFile.objects.count()
    files = media_files(media_root)
    _inject(monkeypatch, exc)
    resp = _api_upload(clients["qa_operator"], world)
    assert resp.status_code == 503, resp.content
    body = resp.json()
    assert body["code"] == _expected_code(exc) and body["detail"]
    assert resp["Retry-After"] == "30"
    assert (BenchRun.objects.count(), RawFile.objects.count()) == (runs, raws)
    assert media_files(media_root) == files


@pytest.mark.parametrize("exc", DB_DOWN[:1] + DISK[:2], ids=lambda e: type(e).__name__)
def test_the_upload_page_answers_the_labs_503_page(world, client, monkeypatch, media_root, exc):
    from dynerr_web.core import roles

    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    _inject(monkeypatch, exc)
    resp = client.post(
        reverse("benchruns:run_new"),
        {
            "device": world["device"].pk,
            "bench": world["bench"].pk,
            "program": world["program"].pk,
            "estimator": "blackman-tukey",
            "heading": "auto",
            "log": _fresh_log(world),
        },
    )
    assert resp.status_code == 503, getattr(resp, "context", {}) and resp.context["form"].errors
    html = resp.content.decode()
    assert f'data-error-code="{_expected_code(exc)}"' in html
    assert "nothing was saved" in html and 'class="skip-link"' in html


def test_an_api_read_with_the_database_gone_answers_503_json(world, clients, monkeypatch):
    def fail(*args, **kwargs):
        raise OperationalError("terminating connection due to administrator command")

    from django.db.models.query import QuerySet

    monkeypatch.setattr(QuerySet, "_fetch_all", fail)
    resp = clients["auditor"].get("/api/v1/devices/")
    assert resp.status_code == 503
    assert resp.json()["code"] == "database_unavailable"


def test_another_os_error_is_still_a_500():
    # Only outages are 503: a bug (e.g. a missing directory) must not hide as "try again".
    from dynerr_web.core.unavailable import unavailable

    assert unavailable(FileNotFoundError(errno.ENOENT, "x")) is None
    assert unavailable(ValueError("x")) is None


def test_persistent_connections_are_health_checked():
    assert settings.DATABASES["default"]["CONN_HEALTH_CHECKS"] is True
