"""The web's PostgreSQL backend killed in the middle of an upload (issue 19 item 4), for real.

Not an injected exception: another connection runs ``pg_terminate_backend()`` on the
backend serving the request, at the moment the upload writes its first row or its run, and
the request carries on into the dead connection as it would in production. The answer is
503 with a code (JSON on the API, the lab's page in HTML), never a 500; nothing is kept (no
run, no raw file row, no stored file); and the next request on the same thread works
(``CONN_HEALTH_CHECKS``).

PostgreSQL only; with ``DYNERR_REQUIRE_SERVICES=1`` (CI) anything else fails.
"""

from __future__ import annotations

import os

import psycopg
import pytest
from django.db import connection
from django.urls import reverse

from dynerr_web.core import roles
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.testing.benchruns.models import BenchRun
from tests.web import factories as F
from tests.web.conftest import media_files

pytestmark = pytest.mark.django_db(transaction=True)

HOOKS = {
    "raw file row": RawFile,
    "run row": BenchRun,
}


@pytest.fixture
def pg():
    if connection.vendor != "postgresql":
        msg = f"DATABASE_URL is not PostgreSQL (engine {connection.vendor})"
        if os.environ.get("DYNERR_REQUIRE_SERVICES") == "1":
            pytest.fail(f"DYNERR_REQUIRE_SERVICES=1 but {msg}")
        pytest.skip(msg)


def _dsn() -> str:
    s = connection.settings_dict
    parts = [f"dbname={s['NAME']}", f"user={s['USER'] or 'postgres'}"]
    if s.get("HOST"):
        parts.append(f"host={s['HOST']}")
    if s.get("PORT"):
        parts.append(f"port={s['PORT']}")
    if s.get("PASSWORD"):
        parts.append(f"password={s['PASSWORD']}")
    return " ".join(parts)


def _kill_on_save(monkeypatch, model):
    """The first ``model.save()`` of the request: its backend terminated, then the save."""
    real = model.save
    killed: list[int] = []

    def save(self, *args, **kwargs):
        if not killed:
            with connection.cursor() as cur:
                cur.execute("SELECT pg_backend_pid()")
                pid = cur.fetchone()[0]
            with psycopg.connect(_dsn(), autocommit=True) as other:
                done = other.execute("SELECT pg_terminate_backend(%s)", [pid]).fetchone()[0]
            assert done
            killed.append(pid)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(model, "save", save)
    return killed


def _fresh_log(world, n: int):
    return F.uploaded(f"fresh{n}.csv", F.simulated_csv(world["sim"]).read() + b"\n" * n)


@pytest.mark.parametrize("where", list(HOOKS))
def test_an_api_upload_whose_backend_is_killed_answers_503_json(
    pg, world, clients, monkeypatch, media_root, where
):
    runs, raws = BenchRun.objects.count(), RawFile.objects.count()
    files = media_files(media_root)
    killed = _kill_on_save(monkeypatch, HOOKS[where])
    client = clients["qa_operator"]
    resp = client.post(
        "/api/v1/bench-runs/",
        {
            "device": world["device"].serial,
            "bench": world["bench"].code,
            "program": world["program"].code,
            "method": "spectral",
            "log": _fresh_log(world, 1),
        },
        format="multipart",
    )
    assert killed, "the backend was not killed (the hook never ran)"
    assert resp.status_code == 503, resp.content
    assert resp["Content-Type"].startswith("application/json")
    assert resp.json()["code"] == "database_unavailable"
    monkeypatch.undo()
    # The next request on this thread gets a working connection, and nothing was kept.
    again = client.get("/api/v1/bench-runs/")
    assert again.status_code == 200, again.content
    assert (BenchRun.objects.count(), RawFile.objects.count()) == (runs, raws)
    assert media_files(media_root) == files


@pytest.mark.parametrize("where", list(HOOKS))
def test_the_upload_page_whose_backend_is_killed_answers_the_labs_503_page(
    pg, world, client, monkeypatch, media_root, where
):
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    runs, raws = BenchRun.objects.count(), RawFile.objects.count()
    files = media_files(media_root)
    killed = _kill_on_save(monkeypatch, HOOKS[where])
    resp = client.post(
        reverse("benchruns:run_new"),
        {
            "device": world["device"].pk,
            "bench": world["bench"].pk,
            "program": world["program"].pk,
            "estimator": "blackman-tukey",
            "heading": "auto",
            "log": _fresh_log(world, 2),
        },
    )
    assert killed, "the backend was not killed (the hook never ran)"
    assert resp.status_code == 503, resp.content[:2000]
    html = resp.content.decode()
    assert 'data-error-code="database_unavailable"' in html and 'class="skip-link"' in html
    monkeypatch.undo()
    again = client.get(reverse("benchruns:run_list"))
    assert again.status_code == 200
    assert (BenchRun.objects.count(), RawFile.objects.count()) == (runs, raws)
    assert media_files(media_root) == files
