"""Non-conformance pages: who reads, who sets the disposition, where they are listed."""

import numpy as np
import pytest
from django.db import connection
from django.test.utils import CaptureQueriesContext
from django.urls import reverse

from dynerr_web.core import roles
from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.insight.stats.models import NonConformance
from dynerr_web.insight.stats.selectors import control_chart
from dynerr_web.insight.stats.services import nonconformance_open, nonconformances_from_chart

from .world import make_user, seed_group

CYCLE = np.array([0.3, -0.4, 1.2, 0.8, -1.1, -0.2])
READERS = {roles.QA_LEAD, roles.MANAGER, roles.AUDITOR, roles.ADMIN}  # the brief's roles


@pytest.fixture
def nc(world):
    x = 0.35 + 0.01 * np.resize(CYCLE, 30)
    x[12] += 0.2  # truth: one point beyond 3σ (test_control_rules.py) → one WE1 record
    seed_group(world, x, batch=world.batch("NC-1"))
    (nc,) = nonconformances_from_chart(chart=control_chart(StatsFilter()))
    return nc


@pytest.mark.parametrize("role", roles.ALL_ROLES)
def test_leads_managers_and_auditors_read_the_pages_operators_do_not(client, nc, role):
    client.force_login(make_user("u-" + role, role))
    for url in (
        reverse("stats:nonconformance_list"),
        reverse("stats:nonconformance", args=[nc.pk]),
    ):
        assert client.get(url).status_code == (200 if role in READERS else 403)


@pytest.mark.parametrize("role", roles.ALL_ROLES)
def test_only_qa_leads_post_a_disposition(client, nc, role):
    client.force_login(make_user("u-" + role, role))
    resp = client.post(
        reverse("stats:nonconformance", args=[nc.pk]),
        {"disposition": "rework", "reason": "re-fit the sensor"},
    )
    nc.refresh_from_db()
    if role in (roles.QA_LEAD, roles.ADMIN):
        assert resp.status_code == 302 and nc.disposition == "rework"
    else:
        assert resp.status_code == 403 and nc.disposition == "open"


def test_a_disposition_without_reason_is_refused_on_the_page(client, nc):
    client.force_login(make_user("lead", roles.QA_LEAD))
    resp = client.post(
        reverse("stats:nonconformance", args=[nc.pk]), {"disposition": "scrap", "reason": ""}
    )
    assert resp.status_code == 200
    assert NonConformance.objects.get().disposition == "open"


def test_the_record_is_listed_on_the_batch_page_and_the_dashboard(manager_client, nc):
    url = reverse("stats:nonconformance", args=[nc.pk])
    for page in (reverse("stats:batch", args=[nc.batch_id]), reverse("stats:dashboard")):
        html = manager_client.get(page).content.decode()
        assert url in html and "WE1" in html


def test_the_list_costs_the_same_queries_with_five_times_the_records(world, manager_client):
    def make(n, prefix):
        for i in range(n):
            b = world.batch(f"{prefix}-{i}")
            run = world.run(world.device(b), 0.4)
            nonconformance_open(
                batch=b,
                rule="WE1",
                first_run=run,
                description="d",
                points=[{"run_id": run.pk, "seq": 1, "serial": "s", "sigma_deg": 0.4}],
                user=world.operator,
            )

    def queries():
        with CaptureQueriesContext(connection) as q:
            assert manager_client.get(reverse("stats:nonconformance_list")).status_code == 200
        return len(q.captured_queries)

    make(2, "A")
    queries()  # warm the session
    small = queries()
    make(8, "B")
    assert queries() == small  # truth: one query for the records whatever their number


@pytest.mark.parametrize("role", roles.ALL_ROLES)
def test_the_navigation_links_the_list_for_its_readers(client, db, role):
    client.force_login(make_user("n-" + role, role))
    nav = client.get(reverse("home")).content.decode()
    assert (f'href="{reverse("stats:nonconformance_list")}"' in nav) == (role in READERS)
