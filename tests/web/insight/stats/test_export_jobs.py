"""Dashboard exports written by a worker: the file is the synchronous export's, its page shows
the steps, only statistics readers reach it, and a bad filter records nothing."""

import hashlib
import io
import re

import numpy as np
import pytest
from django.test import Client
from django.urls import reverse
from openpyxl import load_workbook

from dynerr_web.core.jobs import Status
from dynerr_web.insight.stats import exportjobs, selectors
from dynerr_web.insight.stats.models import StatsExport

from .world import make_user, seed_group


@pytest.fixture
def data(world):
    rng = np.random.default_rng(5)
    seed_group(world, rng.normal(0.35, 0.05, 12), batch=world.batch("X1"), bench=world.bench)
    seed_group(world, [1.0, 1.2], batch=world.batch("X2", model=world.model2))


def _start(client, fmt, query, capture):
    with capture(execute=True):
        resp = client.get(reverse("stats:export_start", args=[fmt]) + query)
    assert resp.status_code == 302
    pk = int(re.search(r"/stats/exports/(\d+)/", resp["Location"]).group(1))
    return StatsExport.objects.get(pk=pk)


def _download(client, export) -> bytes:
    resp = client.get(reverse("stats:export_download", args=[export.pk]))
    assert resp.status_code == 200
    assert "attachment" in resp["Content-Disposition"]
    return b"".join(resp.streaming_content)


def test_the_workers_csv_is_the_synchronous_export(
    manager_client, world, data, django_capture_on_commit_callbacks
):
    q = f"?device_model={world.model.pk}&page=2"  # the page is not part of the filter
    export = _start(manager_client, "csv", q, django_capture_on_commit_callbacks)
    export.refresh_from_db()
    assert export.status == Status.DONE, export.error
    assert (export.step, export.progress) == (3, 1.0)
    body = _download(manager_client, export)
    # truth: the synchronous export of the same filter, made in the request
    sync = manager_client.get(
        reverse("stats:dashboard_export", args=["csv"]) + f"?device_model={world.model.pk}"
    )
    assert body == sync.content
    assert export.sha256 == hashlib.sha256(body).hexdigest() == _header_sha(manager_client, export)
    assert export.size_bytes == len(body)
    page = manager_client.get(reverse("stats:export", args=[export.pk])).content.decode()
    assert export.sha256 in page and "data-download" in page
    assert f"device_model={world.model.pk}" in page  # back to the dashboard's filter


def _header_sha(client, export) -> str:
    return client.get(reverse("stats:export_download", args=[export.pk]))["X-Content-SHA256"]


def test_the_workers_xlsx_holds_the_synchronous_exports_cells(
    manager_client, world, data, django_capture_on_commit_callbacks
):
    export = _start(manager_client, "xlsx", "", django_capture_on_commit_callbacks)
    mine = load_workbook(io.BytesIO(_download(manager_client, export)), read_only=True)
    sync = manager_client.get(reverse("stats:dashboard_export", args=["xlsx"])).content
    truth = load_workbook(io.BytesIO(sync), read_only=True)
    assert mine.sheetnames == truth.sheetnames
    for name in truth.sheetnames:
        got = [tuple(c.value for c in r) for r in mine[name].iter_rows()]
        assert got == [tuple(c.value for c in r) for r in truth[name].iter_rows()], name


def test_the_page_shows_each_step_while_the_worker_writes(
    manager_client, world, data, monkeypatch, django_capture_on_commit_callbacks
):
    seen = []
    real = selectors.device_rows

    def spy(f):
        export = StatsExport.objects.get()
        state = manager_client.get(reverse("stats:export_status", args=[export.pk])).json()
        seen.append((state["status"], state["step"], state["progress"], state["message"]))
        return real(f)

    monkeypatch.setattr(selectors, "device_rows", spy)
    export = _start(manager_client, "csv", "", django_capture_on_commit_callbacks)
    assert seen == [("running", 1, pytest.approx(1 / 3), "Listing the devices")]
    state = manager_client.get(reverse("stats:export_status", args=[export.pk])).json()
    assert state["done"] and state["progress"] == 1.0
    assert state["download_url"] == reverse("stats:export_download", args=[export.pk])


def test_a_reload_while_it_is_queued_is_the_same_export(manager_client, world, data):
    url = reverse("stats:export_start", args=["xlsx"]) + f"?bench={world.bench.pk}"
    first, again = manager_client.get(url), manager_client.get(url)  # no worker ran
    assert first["Location"] == again["Location"]
    assert StatsExport.objects.count() == 1
    other = manager_client.get(reverse("stats:export_start", args=["csv"]))
    assert other["Location"] != first["Location"]
    state = manager_client.get(first["Location"] + "status.json").json()
    assert (state["status"], state["step"], state["progress"]) == ("queued", 0, 0.0)
    assert "download_url" not in state
    not_yet = manager_client.get(first["Location"] + "download")
    assert not_yet.status_code == 404


def test_a_bad_filter_is_refused_and_records_nothing(manager_client, db):
    resp = manager_client.get(
        reverse("stats:export_start", args=["csv"]) + "?date_from=2025-05-01&date_to=2025-04-01"
    )
    assert resp.status_code == 400 and resp.content
    assert manager_client.get(reverse("stats:export_start", args=["pdf"])).status_code == 404
    assert not StatsExport.objects.exists()


def test_a_filter_that_no_longer_holds_fails_the_export_with_its_reason(
    manager_client, world, data, django_capture_on_commit_callbacks
):
    export = StatsExport.objects.create(
        requested_by=make_user("m2", "manager"), fmt="csv", query="batch=999999", labels={}
    )
    exportjobs.export_dashboard(export.pk)
    export.refresh_from_db()
    assert export.status == Status.FAILED
    assert "no longer holds" in export.error and "batch" in export.error
    assert not export.file


@pytest.mark.parametrize(("role", "code"), [("auditor", 302), ("qa_operator", 403)])
def test_only_statistics_readers_export(db, world, data, role, code):
    client = Client()
    client.force_login(make_user(f"u-{role}", role))
    assert client.get(reverse("stats:export_start", args=["csv"])).status_code == code
    export = StatsExport.objects.create(requested_by=make_user("m3", "manager"), fmt="csv")
    for name in ("stats:export", "stats:export_status"):
        assert client.get(reverse(name, args=[export.pk])).status_code in (200, 403)
        assert (client.get(reverse(name, args=[export.pk])).status_code == 403) == (code == 403)
