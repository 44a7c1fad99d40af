"""The dashboard, batch and device pages show the figures and link to each other."""

import datetime as dt
import re

import pytest
from django.urls import reverse

from dynerr_web.certification.models import Certificate
from dynerr_web.insight.stats import views

from .world import seed_group


def _figure(html: str, name: str) -> str:
    return re.search(rf'data-figure="{name}">([^<]*)<', html).group(1).strip()


@pytest.fixture
def batch(world):
    b = world.batch("P1")
    runs = seed_group(world, [0.30, 0.45, 0.62], batch=b)
    world.certificate(runs[0], "pass")
    world.certificate(runs[2], "fail", state=Certificate.State.REVOKED)
    world.device(b)  # never tested
    return b, runs


def test_the_dashboard_shows_counts_and_pass_rate(manager_client, batch):
    html = manager_client.get(reverse("stats:dashboard")).content.decode()
    # By hand: 4 devices, 3 tested (0.30 and 0.45 pass, 0.62 fails), 1 pending.
    assert [_figure(html, k) for k in ("devices", "tested", "passed", "failed", "pending")] == [
        "4",
        "3",
        "2",
        "1",
        "1",
    ]
    assert _figure(html, "pass_rate") == "66.7 %"
    assert reverse("stats:batch", args=[batch[0].pk]) in html
    assert (
        'id="stats-data"' in html
        and 'data-plotly="/static/vendor/plotly/plotly-dynerr.min.js"' in html
    )
    assert '<script src="/static/vendor/plotly' not in html  # loaded by plotdraw.js, lazily
    assert html.count('class="plot-loading"') == html.count("data-stats-plot=") >= 2


def test_the_batch_page_lists_every_device_with_verdict_and_certificate(manager_client, batch):
    b, runs = batch
    resp = manager_client.get(reverse("stats:batch", args=[b.pk]))
    detail = resp.context["detail"]
    rows = {d.serial: d for d in detail.devices}
    assert len(rows) == 4
    first = rows[runs[0].device.serial]
    assert (first.verdict, first.verdict_source) == ("pass", "certificate")
    assert first.certificate_number.startswith("T-")
    assert rows[runs[2].device.serial].verdict == "fail"
    assert rows[runs[2].device.serial].certificate_number == ""  # revoked is not shown
    assert sum(d.verdict is None for d in rows.values()) == 1
    html = resp.content.decode()
    for r in runs:
        assert reverse("stats:device", args=[r.device_id]) in html
    assert reverse("devices:batch_detail", args=[b.pk]) in html  # the generic batch record


def test_the_device_page_shows_its_history(manager_client, world, batch):
    _b, runs = batch
    device = runs[2].device
    world.run(device, 0.40, bench=world.bench2)  # retest passes and now decides
    resp = manager_client.get(reverse("stats:device", args=[device.pk]))
    h = resp.context["history"]
    assert [r.sigma for r in h.runs] == [0.40, 0.62]  # newest first
    assert [r.deciding for r in h.runs] == [True, False]
    assert h.verdict == "pass"
    assert [c.state for c in h.certificates] == ["revoked"]
    html = resp.content.decode()
    assert reverse("stats:batch", args=[device.batch_id]) in html
    assert reverse("devices:device_detail", args=[device.pk]) in html


def test_a_missing_batch_or_device_is_not_found(manager_client, db):
    assert manager_client.get(reverse("stats:batch", args=[999])).status_code == 404
    assert manager_client.get(reverse("stats:device", args=[999])).status_code == 404


def test_a_bad_filter_shows_the_error_and_no_figures(manager_client, batch):
    resp = manager_client.get(reverse("stats:dashboard") + "?device_model=999")
    assert resp.status_code == 200
    assert resp.context["dash"] is None
    assert 'class="alert bad"' in resp.content.decode()


def test_an_empty_database_gives_an_empty_dashboard(manager_client, db):
    resp = manager_client.get(reverse("stats:dashboard"))
    d = resp.context["dash"]
    assert (d.summary.devices, d.summary.pass_rate, d.focus, d.control.n) == (0, None, None, 0)
    assert resp.status_code == 200
    csv_resp = manager_client.get(reverse("stats:dashboard_export", args=["xlsx"]))
    assert csv_resp.status_code == 200


def test_the_batch_table_is_paged_and_keeps_the_filter(manager_client, world, monkeypatch):
    monkeypatch.setattr(views, "BATCHES_PER_PAGE", 2)
    for i in range(5):  # newest first: B5 B4 | B3 B2 | B1
        seed_group(
            world, [0.3], batch=world.batch(f"B{i + 1}", produced_on=dt.date(2025, 1, 1 + i))
        )
    url = reverse("stats:dashboard")

    def shown(html):
        table = html[html.index('id="batches"') :]
        return re.findall(r'/stats/batches/\d+/">(B\d)<', table)

    first = manager_client.get(url, {"device_model": world.model.pk}).content.decode()
    assert shown(first) == ["B5", "B4"]
    assert "page 1 of 3" in first
    # The next page's link keeps the filter; the export links carry the filter, not the page.
    assert f"?device_model={world.model.pk}&amp;page=2" in first
    last = manager_client.get(url, {"device_model": world.model.pk, "page": 3}).content.decode()
    assert shown(last) == ["B1"]
    start_url = reverse("stats:export_start", args=["csv"])
    assert f'{start_url}?device_model={world.model.pk}"' in last
    csv_url = reverse("stats:dashboard_export", args=["csv"])
    assert _figure(last, "devices") == "5"  # the figures cover every batch
    beyond = manager_client.get(url, {"page": "99"}).content.decode()
    assert shown(beyond) == ["B1"]  # past the end: the last page
    csv = manager_client.get(csv_url, {"device_model": world.model.pk}).content.decode()
    assert all(f"B{i}" in csv for i in range(1, 6))  # the export holds every batch
