"""Issue 11: the pages it changed cost the same number of queries however many drafts,
certificates and tolerances there are (the lead's queue, the device's certificates, the run
page's standing against its tolerance, the prepare page, the verification page)."""

import pytest
from django.db import connection
from django.test.utils import CaptureQueriesContext
from django.urls import reverse

from .factories import make_done_run, make_draft, make_issued, make_tolerance

pytestmark = pytest.mark.django_db


def _queries(client, url: str) -> int:
    with CaptureQueriesContext(connection) as ctx:
        assert client.get(url).status_code == 200, url
    return len(ctx.captured_queries)


def test_the_pages_of_issue_11_do_not_grow_with_rows(
    client, lead, operator, django_assert_max_num_queries
):
    first = make_issued(lead=lead)
    device = first.run.device
    make_draft(operator=operator)
    run2 = make_done_run(device=device, profile=first.run.profile)
    make_tolerance(
        device_model=device.device_model, profile=first.run.profile, name="second tolerance"
    )
    client.force_login(lead)
    pages = [
        reverse("home"),
        reverse("certificates:list"),
        reverse("devices:device_detail", args=[device.pk]),
        reverse("benchruns:run_detail", args=[run2.pk]),
        reverse("certificates:prepare", args=[run2.pk]),
        reverse("certificates:certificate_detail", args=[first.pk]),
        reverse("certificates:verify", args=[first.number]),
    ]
    before = {url: _queries(client, url) for url in pages}
    # More drafts awaiting signature, more certificates of the device and of others.
    for _ in range(3):
        make_draft(operator=operator)
        make_issued(lead=lead)
    other_run = make_done_run(device=device, profile=first.run.profile)
    make_draft(run=other_run, tolerance=first.tolerance, operator=operator)
    for url in pages:
        with django_assert_max_num_queries(before[url], info=url):
            assert client.get(url).status_code == 200
