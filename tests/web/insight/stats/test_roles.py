"""Managers, auditors and administrators read the statistics; nobody else reaches them."""

import pytest
from django.urls import reverse

from .world import make_user, seed_group


@pytest.fixture
def urls(world):
    (run,) = seed_group(world, [0.3])
    d = run.device
    return [
        reverse("stats:dashboard"),
        reverse("stats:dashboard_export", args=["csv"]),
        reverse("stats:dashboard_export", args=["xlsx"]),
        reverse("stats:batch", args=[d.batch_id]),
        reverse("stats:batch_export", args=[d.batch_id, "csv"]),
        reverse("stats:device", args=[d.pk]),
        reverse("stats:device_export", args=[d.pk, "xlsx"]),
        reverse("stats-api-summary"),
        reverse("stats-api-capability"),
        reverse("stats-api-histogram"),
        reverse("stats-api-control-chart"),
        reverse("stats-api-benches"),
        reverse("stats-api-sea-trials"),
        reverse("stats-api-failures"),
        reverse("stats-api-batches"),
        reverse("stats-api-batch", args=[d.batch_id]),
        reverse("stats-api-device", args=[d.pk]),
    ]


# The QA lead reads them too: the control charts signal the non-conformances the lead opens.
@pytest.mark.parametrize("role", ["qa_lead", "manager", "auditor", "admin"])
def test_management_roles_read_every_statistics_page(client, urls, role):
    client.force_login(make_user(f"u-{role}", role))
    for url in urls:
        assert client.get(url).status_code == 200, url


@pytest.mark.parametrize("role", ["qa_operator"])
def test_qa_roles_are_refused(client, urls, role):
    client.force_login(make_user(f"u-{role}", role))
    for url in urls:
        assert client.get(url).status_code == 403, url


def test_a_user_without_a_role_is_refused(client, urls):
    client.force_login(make_user("nobody"))
    for url in urls:
        assert client.get(url).status_code == 403, url


def test_anonymous_visitors_are_sent_to_login_or_refused(client, urls):
    for url in urls:
        resp = client.get(url)
        if url.startswith("/api/"):
            assert resp.status_code in {401, 403}, url
        else:
            assert resp.status_code == 302 and reverse("login") in resp["Location"], url


def test_nobody_writes_through_the_api(client, urls):
    client.force_login(make_user("boss2", "manager"))
    for url in (u for u in urls if u.startswith("/api/")):
        assert client.post(url, {}).status_code in {403, 405}, url


def test_the_nav_link_shows_for_managers_only(client, world):
    client.force_login(make_user("m", "manager"))
    assert reverse("stats:dashboard") in client.get(reverse("home")).content.decode()
    client.force_login(make_user("o", "qa_operator"))
    assert reverse("stats:dashboard") not in client.get(reverse("home")).content.decode()
