"""Issue 19 item 7 (lows): derive-profile on a trial without its logs is a 400 with a code,
not a 500; a customer's devices are a page, as the schema declares — checked by
schemathesis on those two operations (the whole API's run is test_schemathesis.py)."""

from __future__ import annotations

import pytest

from dynerr_web.lab.seastates.models import SeaStateProfile
from dynerr_web.registry.models import Customer, Device
from tests.web import factories as F

from .test_schemathesis import CHECKS, api  # noqa: F401  (the fixture)

pytestmark = pytest.mark.django_db


def test_derive_profile_on_a_trial_without_its_logs_is_a_400_with_a_code(world, clients):
    trial = world["trial"]
    assert not trial.raw_files.exists()  # made outside the upload service
    resp = clients["qa_lead"].post(
        f"/api/v1/sea-trials/{trial.pk}/derive-profile/",
        {"name": "derived", "family": "derived"},
        format="json",
    )
    assert resp.status_code == 400, resp.content
    body = resp.json()
    assert body["errors"]["non_field_errors"][0]["code"] == "sea_trial_incomplete"
    assert not SeaStateProfile.objects.filter(name="derived").exists()


def test_a_customers_devices_are_a_page(world, clients):
    customer = Customer.objects.create(name="Paged Marine")
    for k in range(3):
        Device.objects.filter(pk=F.make_device(serial=f"PG-{k}").pk).update(customer=customer)
    resp = clients["manager"].get(f"/api/v1/customers/{customer.pk}/devices/")
    assert resp.status_code == 200
    body = resp.json()
    assert set(body) == {"count", "next", "previous", "results"}
    assert body["count"] == 3 and len(body["results"]) == 3  # PAGE_SIZE 50: one page
    assert [d["device"]["serial"] for d in body["results"]] == ["PG-0", "PG-1", "PG-2"]


@pytest.mark.slow
def test_schemathesis_finds_no_error_on_these_two_operations(api):  # noqa: F811
    from hypothesis import HealthCheck, given, settings

    loaded, headers = api
    wanted = {
        "POST /api/v1/sea-trials/{id}/derive-profile/",
        "GET /api/v1/customers/{id}/devices/",
    }
    ops = [r.ok() for r in loaded.get_all_operations() if r.ok().label in wanted]
    assert {op.label for op in ops} == wanted
    for op in ops:

        @given(case=op.as_strategy())
        @settings(
            max_examples=30, deadline=None, database=None, suppress_health_check=list(HealthCheck)
        )
        def run(case):
            case.call_and_validate(headers=headers, checks=CHECKS)

        run()
