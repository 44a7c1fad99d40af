"""The statistics API answers with the selectors' figures and is described in the schema."""

import numpy as np
import pytest
from django.urls import reverse

from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.insight.stats.selectors import dashboard

from .world import seed_group


@pytest.fixture
def data(world):
    sig = np.random.default_rng(4).normal(0.35, 0.05, 30)
    seed_group(world, sig)
    return sig


def test_summary_and_capability_match_numpy(manager_client, data):
    s = manager_client.get(reverse("stats-api-summary")).json()
    assert (s["devices"], s["tested"], s["passed"]) == (30, 30, int((data <= 0.5).sum()))
    (cap,) = manager_client.get(reverse("stats-api-capability")).json()
    assert cap["cpk"] == pytest.approx((0.5 - data.mean()) / (3 * data.std(ddof=1)), rel=1e-9)
    assert cap["n"] == 30


def test_histogram_and_control_chart_take_their_parameters(manager_client, data):
    h = manager_client.get(reverse("stats-api-histogram"), {"bins": 10}).json()
    assert sum(h["counts"]) == 30 and len(h["edges"]) == len(h["counts"]) + 1
    c = manager_client.get(reverse("stats-api-control-chart"), {"points": 5}).json()
    assert c["n"] == 30 and [p["seq"] for p in c["points"]] == [26, 27, 28, 29, 30]
    assert c["xbar"] == pytest.approx(data.mean(), rel=1e-12)


def test_the_api_agrees_with_the_dashboard(manager_client, world, data):
    d = dashboard(StatsFilter(device_model=world.model.pk))
    q = {"device_model": world.model.pk}
    assert [b["batch"] for b in manager_client.get(reverse("stats-api-batches"), q).json()] == [
        b.batch for b in d.batches
    ]
    (bench,) = manager_client.get(reverse("stats-api-benches"), q).json()
    assert bench["mean_sigma"] == d.benches[0].mean_sigma
    batch_id = d.batches[0].batch_id
    detail = manager_client.get(reverse("stats-api-batch", args=[batch_id])).json()
    assert len(detail["devices"]) == 30 and detail["summary"]["tested"] == 30


def test_bad_parameters_are_refused(manager_client, data):
    assert manager_client.get(reverse("stats-api-summary"), {"bench": 999}).status_code == 400
    assert manager_client.get(reverse("stats-api-histogram"), {"bins": 1}).status_code == 400
    r = manager_client.get(
        reverse("stats-api-summary"), {"date_from": "2025-02-01", "date_to": "2025-01-01"}
    )
    assert r.status_code == 400 and "date_to" in r.json()


def test_every_endpoint_is_in_the_schema_with_its_parameters(manager_client, db):
    schema = manager_client.get(reverse("api-schema"), {"format": "json"}).json()
    paths = schema["paths"]
    for p in (
        "summary",
        "capability",
        "histogram",
        "control-chart",
        "benches",
        "sea-trials",
        "failures",
        "batches",
    ):
        op = paths[f"/api/v1/stats/{p}/"]["get"]
        names = {prm["name"] for prm in op["parameters"]}
        assert {"device_model", "batch", "bench", "operator", "date_from"} <= names, p
    assert "/api/v1/stats/batches/{id}/" in paths
    assert "ControlChart" in schema["components"]["schemas"]


@pytest.mark.parametrize(
    "name",
    [
        "stats-api-summary",
        "stats-api-capability",
        "stats-api-histogram",
        "stats-api-control-chart",
        "stats-api-benches",
        "stats-api-sea-trials",
        "stats-api-failures",
        "stats-api-batches",
    ],
)
def test_every_figure_answers_options_and_get(name, manager_client, data):
    url = reverse(name)
    # OPTIONS is DRF's metadata: a class attribute named ``options`` would shadow it (a 500)
    assert manager_client.options(url).status_code == 200
    assert manager_client.get(url).status_code == 200
