"""Lists sort by their columns, runs filter by date range and text, and a filter value that
cannot be used is named on the page instead of being silently ignored."""

from __future__ import annotations

import datetime as dt

import pytest
from django.urls import reverse
from django.utils import timezone

from dynerr_web.core import roles
from dynerr_web.testing.benchruns.models import BenchRun
from tests.web import factories as F

pytestmark = pytest.mark.django_db


@pytest.fixture
def auditor(client, user_factory):
    client.force_login(user_factory(role=roles.AUDITOR))
    return client


def _runs(world, n=3):
    runs = [world.run]
    for _k in range(n - 1):
        run, _ = F.make_run(
            program=world.program,
            device=F.make_device(batch=world.batch),
            operator=world.qa,
            sim=world.sim,
        )
        runs.append(run)
    # Distinct σ and test dates so the orders are known (the truth: sorted() of the values).
    for k, run in enumerate(runs):
        BenchRun.objects.filter(pk=run.pk).update(
            sigma_deg=[0.3, 0.1, 0.2][k % 3] + k,
            tested_at=timezone.make_aware(dt.datetime(2026, 3, 1 + 10 * k, 12)),
        )
    return runs


def test_runs_sort_by_sigma_both_ways_with_the_header_saying_so(world, auditor):
    runs = _runs(world)
    sigmas = sorted(
        BenchRun.objects.filter(pk__in=[r.pk for r in runs]).values_list("sigma_deg", flat=True)
    )
    url = reverse("benchruns:run_list")
    up = auditor.get(url, {"sort": "sigma"})
    assert [r.sigma_deg for r in up.context["runs"]] == sigmas
    assert 'aria-sort="ascending"' in up.content.decode()
    down = auditor.get(url, {"sort": "-sigma"})
    assert [r.sigma_deg for r in down.context["runs"]] == sigmas[::-1]
    assert 'aria-sort="descending"' in down.content.decode()


def test_runs_filter_by_date_range_and_text(world, auditor):
    runs = _runs(world)
    url = reverse("benchruns:run_list")
    resp = auditor.get(url, {"tested_from": "2026-03-05", "tested_to": "2026-03-15"})
    assert [r.pk for r in resp.context["runs"]] == [runs[1].pk]  # only 2026-03-11
    resp = auditor.get(url, {"q": runs[2].device.serial})
    assert [r.pk for r in resp.context["runs"]] == [runs[2].pk]


def test_a_bad_filter_value_is_named_on_the_page_and_the_others_still_apply(world, auditor):
    _runs(world)
    resp = auditor.get(reverse("benchruns:run_list"), {"sigma_min": "abc", "status": "done"})
    html = resp.content.decode()
    assert "data-filter-errors" in html
    assert "σ from, °: Enter a number. This filter was not applied." in html
    assert all(r.status == "done" for r in resp.context["runs"])


def test_an_empty_range_and_an_unknown_sort_key_are_named(world, auditor):
    resp = auditor.get(
        reverse("benchruns:run_list"),
        {"tested_from": "2026-04-01", "tested_to": "2026-03-01", "sort": "colour"},
    )
    html = resp.content.decode()
    assert "The date range ends before it starts." in html
    assert "The list cannot be sorted by “colour”" in html


def test_devices_batches_benches_and_models_sort_by_their_columns(world, auditor):
    for serial in ("Z-9", "A-1", "M-5"):
        F.make_device(batch=world.batch, serial=serial)
    serials = [
        d.serial
        for d in auditor.get(reverse("devices:device_list"), {"sort": "-serial"}).context["devices"]
    ]
    assert serials == sorted(serials, reverse=True)
    for code in ("zz-bench", "aa-bench"):
        F.make_bench(code=code)
    codes = [
        b.code
        for b in auditor.get(reverse("benches:bench_list"), {"sort": "bench"}).context["benches"]
    ]
    assert codes == sorted(codes)
    F.make_batch(device_model=world.device.device_model, code="0-first")
    batches = [
        b.code
        for b in auditor.get(reverse("devices:batch_list"), {"sort": "batch"}).context["batches"]
    ]
    assert batches == sorted(batches)
    models = auditor.get(reverse("devices:model_list"), {"sort": "-devices"}).context[
        "device_models"
    ]
    counts = [m.n_devices for m in models]
    assert counts == sorted(counts, reverse=True)
