"""The worker stores an uncertainty budget with each result; the run page shows it."""

from __future__ import annotations

import math

import pytest
import scipy.stats
from django.urls import reverse

from dynerr_web.core import roles
from dynerr_web.testing.benchruns.models import Status
from tests.web import factories as F

pytestmark = pytest.mark.django_db

REFERENCE = {
    "ref_uncertainty_deg": 0.004,
    "ref_uncertainty_k": 2.0,
    "ref_scale_error": 0.002,
    "timing_uncertainty_s": 0.005,
}


def _done_run(bench, django_capture_on_commit_callbacks, *, resolution_deg=None):
    program = F.make_program(bench=bench)
    model = F.make_device_model()
    if resolution_deg is not None:
        model.resolution_deg = resolution_deg
        model.save()
    device = F.make_device(device_model=model)
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run(program=program, device=device)
    run.refresh_from_db()
    assert run.status == Status.DONE, run.error
    return run


def test_a_run_on_a_bench_with_reference_data_stores_its_budget(django_capture_on_commit_callbacks):
    run = _done_run(
        F.make_bench(**REFERENCE), django_capture_on_commit_callbacks, resolution_deg=0.01
    )
    s = run.result.summary
    b = s["budget"]
    assert s["budget_reason"] is None
    # Truth: hand formulas on the stored figures: u_A = σ/√(2ν), u_c = √Σu_i², U = k·u_c.
    sampling = b["rows"][0]
    assert sampling["key"] == "sampling"
    assert sampling["u_sigma_deg"] == pytest.approx(
        run.result.sigma_deg / math.sqrt(2 * s["dof_sigma"]), rel=1e-9
    )
    assert b["u_c_deg"] == pytest.approx(
        math.sqrt(sum(r["u_sigma_deg"] ** 2 for r in b["rows"])), rel=1e-9
    )
    assert b["U_deg"] == pytest.approx(b["k"] * b["u_c_deg"], rel=1e-9)
    if b["k_method"] == "student-t":
        assert b["k"] == pytest.approx(scipy.stats.t.ppf(0.975, b["dof_eff"]), rel=1e-9)
    assert [r["key"] for r in b["rows"]] == [
        "sampling",
        "reference",
        "scale",
        "timing",
        "resolution",
    ]
    ref = b["reference"]
    assert ref["u_ref_deg"] == pytest.approx(0.002)
    assert ref["scale_error"] == 0.002 and ref["timing_s"] == 0.005
    assert ref["resolution_deg"] == 0.01
    assert b["U_deg"] > 1.96 * sampling["u_sigma_deg"] * 0.99


def test_the_run_page_shows_the_budget_table(client, django_capture_on_commit_callbacks):
    run = _done_run(F.make_bench(**REFERENCE), django_capture_on_commit_callbacks)
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    page = client.get(reverse("benchruns:run_detail", args=[run.pk])).content.decode()
    b = run.result.summary["budget"]
    assert 'data-table="budget"' in page
    for key in ("sampling", "reference", "scale", "timing"):
        assert f'data-row="{key}"' in page
    assert f'data-U="{b["U_deg"]!r}"' in page or f'data-U="{b["U_deg"]}"' in page
    assert "Welch–Satterthwaite" in page and "expanded uncertainty U" in page


def test_a_bench_without_reference_data_says_why_there_is_no_budget(
    client, django_capture_on_commit_callbacks
):
    bench = F.make_bench()
    run = _done_run(bench, django_capture_on_commit_callbacks)
    s = run.result.summary
    assert s["budget"] is None
    assert s["budget_reason"]["code"] == "budget_no_reference_data"
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    page = client.get(reverse("benchruns:run_detail", args=[run.pk])).content.decode()
    assert "data-budget-missing" in page and bench.code in page


def test_the_api_gives_the_result_s_budget(django_capture_on_commit_callbacks):
    from rest_framework.authtoken.models import Token
    from rest_framework.test import APIClient

    run = _done_run(F.make_bench(**REFERENCE), django_capture_on_commit_callbacks)
    api = APIClient()
    user = F.make_user(role=roles.QA_OPERATOR)
    api.credentials(HTTP_AUTHORIZATION=f"Token {Token.objects.create(user=user).key}")
    result = api.get(f"/api/v1/bench-runs/{run.pk}/").json()["result"]
    assert result["budget"]["U_deg"] == run.result.summary["budget"]["U_deg"]
    assert result["budget_reason"] is None
