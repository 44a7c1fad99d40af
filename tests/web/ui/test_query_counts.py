"""Every list and detail page costs the same number of queries however many rows it shows."""

from __future__ import annotations

import pytest
from django.db import connection
from django.test.utils import CaptureQueriesContext
from django.urls import reverse

from dynerr_web.core import roles
from tests.web import factories as F

from .conftest import make_series, make_trial

pytestmark = pytest.mark.django_db


def _pages(w) -> list[str]:
    return [
        reverse("home"),
        reverse("devices:device_list"),
        reverse("devices:device_detail", args=[w.device.pk]),
        reverse("devices:batch_list"),
        reverse("devices:batch_detail", args=[w.batch.pk]),
        reverse("benches:bench_list"),
        reverse("benches:bench_detail", args=[w.bench.pk]),
        reverse("seastates:profile_list"),
        reverse("seastates:profile_detail", args=[w.profile.pk]),
        reverse("seastates:program_list"),
        reverse("benchruns:run_list"),
        reverse("benchruns:run_list") + "?status=done&sigma_min=0",
        reverse("benchruns:series_list"),
        reverse("references:trial_list"),
        reverse("references:trial_detail", args=[w.trial.pk]),
        reverse("benchruns:run_detail", args=[w.run.pk]),
        reverse("devices:model_list"),
    ]


def _lead_pages(w) -> list[str]:
    """The registry forms (QA leads only) and a batch's label sheet."""
    return [
        reverse("devices:device_new"),
        reverse("devices:device_edit", args=[w.device.pk]),
        reverse("devices:model_new"),
        reverse("devices:model_edit", args=[w.device.device_model_id]),
        reverse("devices:batch_new"),
        reverse("devices:batch_edit", args=[w.batch.pk]),
        reverse("devices:batch_import", args=[w.batch.pk]),
        reverse("devices:batch_labels", args=[w.batch.pk]),
        reverse("benches:bench_new"),
        reverse("benches:bench_edit", args=[w.bench.pk]),
    ]


def _queries(client, url: str) -> int:
    with CaptureQueriesContext(connection) as ctx:
        resp = client.get(url)
    assert resp.status_code == 200, url
    return len(ctx.captured_queries)


def _grow(w) -> None:
    """Three to four more rows in every list the pages show."""
    for k in range(4):
        device = F.make_device(batch=w.batch)
        F.make_run(program=w.program, device=device, operator=w.qa, sim=w.sim)
        F.make_run(program=w.program, device=w.device, operator=w.qa, sim=w.sim)
        F.make_bench(code=f"extra-{k}")
    for seed in (21, 22, 23):
        F.make_program(profile=w.profile, bench=w.bench, seed=seed)
        F.make_profile()
        F.make_batch(device_model=w.device.device_model)
    make_series(device=w.device, bench=w.bench, operator=w.qa)
    make_trial(device=w.device, program=w.program, profile=w.profile, user=w.qa)


@pytest.mark.parametrize("role", [roles.QA_LEAD, roles.MANAGER, roles.AUDITOR])
def test_page_query_counts_do_not_grow_with_rows(
    world, client, user_factory, role, django_assert_max_num_queries
):
    client.force_login(user_factory(role=role))
    pages = _pages(world)
    before = {url: _queries(client, url) for url in pages}
    _grow(world)
    for url in pages:
        with django_assert_max_num_queries(before[url], info=url):
            assert client.get(url).status_code == 200


def test_registry_forms_query_counts_do_not_grow_with_rows(
    world, client, user_factory, django_assert_max_num_queries
):
    client.force_login(user_factory(role=roles.QA_LEAD))
    pages = _lead_pages(world)
    before = {url: _queries(client, url) for url in pages}
    _grow(world)
    for url in pages:
        with django_assert_max_num_queries(before[url], info=url):
            assert client.get(url).status_code == 200
