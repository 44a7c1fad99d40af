"""The number of SQL queries of each page and endpoint does not grow with the data."""

import pytest
from django.db import connection
from django.test.utils import CaptureQueriesContext
from django.urls import reverse

from .world import seed_group


def _grow(world, batch, k):
    """k more devices in `batch`, each with two runs, a certificate on every other one, and
    a device of another model and profile."""
    runs = seed_group(world, [0.3 + 0.01 * i for i in range(k)], batch=batch, bench=world.bench2)
    for i, r in enumerate(runs):
        world.run(r.device, 0.28 + 0.01 * i, band_split=(0.3, 0.6, 0.1))
        if i % 2:
            world.certificate(r, "fail")
    seed_group(
        world, [1.1] * k, batch=world.batch(f"X{k}", model=world.model2), profile=world.profile2
    )
    world.sea_trial(world.model, world.profile, 0.3)


def _count(client, url):
    client.get(url)  # warm: session, translations, templates
    with CaptureQueriesContext(connection) as q:
        assert client.get(url).status_code == 200
    return len(q.captured_queries)


@pytest.mark.parametrize(
    "name",
    [
        "dashboard",
        "dashboard_filtered",
        "batch",
        "device",
        "export_csv",
        "api_summary",
        "api_control",
        "api_batch",
    ],
)
def test_query_count_is_the_same_with_five_times_the_data(
    world, manager_client, django_assert_num_queries, name
):
    batch = world.batch("Q")
    _grow(world, batch, 3)
    device = batch.devices.first()
    urls = {
        "dashboard": reverse("stats:dashboard"),
        "dashboard_filtered": reverse("stats:dashboard")
        + f"?device_model={world.model.pk}&profile={world.profile.pk}&bench={world.bench2.pk}",
        "batch": reverse("stats:batch", args=[batch.pk]),
        "device": reverse("stats:device", args=[device.pk]),
        "export_csv": reverse("stats:dashboard_export", args=["csv"]),
        "api_summary": reverse("stats-api-summary"),
        "api_control": reverse("stats-api-control-chart"),
        "api_batch": reverse("stats-api-batch", args=[batch.pk]),
    }
    small = _count(manager_client, urls[name])
    _grow(world, batch, 12)
    manager_client.get(urls[name])
    with django_assert_num_queries(small):
        manager_client.get(urls[name])
