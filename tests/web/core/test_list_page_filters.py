"""A bad filter value on an HTML list page is shown with its error and not applied; the
page is neither a 500 nor silently unfiltered, and the valid filters still apply."""

from __future__ import annotations

import pytest

from dynerr_web.core import roles
from tests.web import factories as F

pytestmark = pytest.mark.django_db


@pytest.fixture
def lead_client(client):
    client.force_login(F.make_user(role=roles.QA_LEAD))
    return client


@pytest.mark.parametrize(
    ("url", "param", "value"),
    [
        ("/runs/", "device_model", "abc"),
        ("/runs/", "status", "exploded"),
        ("/devices/", "device_model", "abc"),
        ("/certificates/", "device_model", "abc"),
        ("/benches/", "axis", "sideways"),
    ],
)
def test_a_bad_value_is_shown_and_not_applied(lead_client, url, param, value):
    resp = lead_client.get(url, {param: value})
    assert resp.status_code == 200
    html = resp.content.decode()
    assert "data-filter-errors" in html and f'data-filter-error="{param}"' in html


def test_the_valid_filters_still_apply_beside_a_bad_one(lead_client):
    a = F.make_device(serial="KEEP-1")
    F.make_device(serial="DROP-2", device_model=a.device_model)
    resp = lead_client.get("/devices/", {"q": "KEEP", "batch": "not-a-batch"})
    assert resp.status_code == 200
    html = resp.content.decode()
    assert "KEEP-1" in html and "DROP-2" not in html
    assert 'data-filter-error="batch"' in html
