"""Raw logs are evidence: QA and auditors download them (audited), managers do not.

The roles come from docs/ARCHITECTURE.md ("raw files — QA, auditors, admins"), which the API
and the certificate page already follow; the run page's own download link must agree.
"""

from __future__ import annotations

import pytest
from django.urls import reverse

from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from tests.web import factories as F

pytestmark = pytest.mark.django_db


@pytest.fixture
def run():
    run, _sim = F.make_run()
    return run


def _downloads(raw) -> int:
    return AuditEntry.objects.filter(
        model="benchruns.rawfile", object_pk=str(raw.pk), changes__event="download"
    ).count()


def test_a_manager_cannot_download_a_raw_log_from_the_web_page(client, run):
    raw = run.raw_files.get()
    client.force_login(F.make_user(role=roles.MANAGER))
    resp = client.get(reverse("benchruns:raw_file_download", args=[raw.pk]))
    assert resp.status_code == 403
    assert _downloads(raw) == 0


@pytest.mark.parametrize("role", [roles.AUDITOR, roles.QA_OPERATOR])
def test_qa_and_auditors_download_the_raw_log_byte_for_byte_and_it_is_audited(client, run, role):
    raw = run.raw_files.get()
    client.force_login(F.make_user(role=role))
    resp = client.get(reverse("benchruns:raw_file_download", args=[raw.pk]))
    assert resp.status_code == 200
    body = b"".join(resp.streaming_content)
    with raw.file.open("rb") as fh:
        assert body == fh.read()
    assert resp["X-Content-SHA256"] == raw.sha256
    assert _downloads(raw) == 1


def test_the_run_page_offers_the_download_link_only_to_those_who_may_use_it(client, run):
    raw = run.raw_files.get()
    # the download names the run, so the file is served under the run's own name for it
    link = f'href="{reverse("benchruns:raw_file_download", args=[raw.pk])}?run={run.pk}"'
    page = reverse("benchruns:run_detail", args=[run.pk])
    client.force_login(F.make_user(role=roles.MANAGER))
    html = client.get(page).content.decode()
    assert raw.original_name in html and link not in html
    client.force_login(F.make_user(role=roles.AUDITOR))
    assert link in client.get(page).content.decode()
