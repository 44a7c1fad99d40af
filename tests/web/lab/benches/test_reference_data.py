"""A bench's reference data for the uncertainty budget: stored, checked, exposed."""

from __future__ import annotations

import pytest
from django.core.exceptions import ValidationError
from django.urls import reverse
from rest_framework.authtoken.models import Token
from rest_framework.test import APIClient

from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from dynerr_web.lab.benches import services
from tests.web import factories as F

pytestmark = pytest.mark.django_db


def test_the_bench_gives_the_budget_its_reference_data_with_u_from_U_and_k():
    bench = F.make_bench(
        ref_uncertainty_deg=0.004,
        ref_uncertainty_k=2.0,
        ref_scale_error=0.001,
        timing_uncertainty_s=0.003,
    )
    ref = bench.reference_data(resolution_deg=0.01)
    # Truth: u = U/k (EA-4/02), a rectangular limit a has u = a/√3.
    assert ref.u_ref_deg == pytest.approx(0.002)
    assert ref.u_scale == pytest.approx(0.001 / 3**0.5)
    assert ref.u_timing_s == pytest.approx(0.003 / 3**0.5)
    assert ref.resolution_deg == 0.01


def test_without_all_three_figures_there_is_no_reference_data():
    assert F.make_bench(ref_uncertainty_deg=0.004).reference_data() is None


def test_negative_figures_are_refused_with_a_code():
    with pytest.raises(ValidationError) as exc:
        F.make_bench(ref_scale_error=-0.1, ref_uncertainty_k=0)
    errors = exc.value.error_dict
    assert errors["ref_scale_error"][0].code == "negative"
    assert errors["ref_uncertainty_k"][0].code == "not_positive"


def test_a_new_calibration_certificate_s_figures_are_audited():
    bench = F.make_bench()
    lead = F.make_user(role=roles.QA_LEAD)
    services.bench_update(
        bench=bench,
        user=lead,
        reason="certificate CAL-9",
        ref_uncertainty_deg=0.002,
        ref_scale_error=0.0005,
        timing_uncertainty_s=0.002,
    )
    entry = AuditEntry.objects.filter(model="benches.bench", action="update").last()
    assert entry.changes["ref_uncertainty_deg"][1] == 0.002
    bench.refresh_from_db()
    assert bench.reference_data() is not None


def test_the_api_takes_and_returns_the_reference_data():
    lead = F.make_user(role=roles.QA_LEAD)
    c = APIClient()
    c.credentials(HTTP_AUTHORIZATION=f"Token {Token.objects.create(user=lead).key}")
    resp = c.post(
        "/api/v1/benches/",
        {
            "code": "roll-9",
            "name": "Roll 9",
            "axis": "roll",
            "max_angle_deg": 30,
            "max_rate_dps": 40,
            "max_accel_dps2": 100,
            "f_min_hz": 0.01,
            "f_max_hz": 2,
            "reference_sensor": "encoder",
            "calibration_due": "2030-01-01",
            "ref_uncertainty_deg": 0.002,
            "ref_uncertainty_k": 2,
            "ref_scale_error": 0.0005,
            "timing_uncertainty_s": 0.002,
        },
        format="json",
    )
    assert resp.status_code == 201, resp.content
    body = resp.json()
    assert body["ref_uncertainty_deg"] == 0.002 and body["timing_uncertainty_s"] == 0.002
    bad = c.patch(f"/api/v1/benches/{body['id']}/", {"ref_scale_error": -1}, format="json")
    assert bad.status_code == 400 and "ref_scale_error" in bad.json()


def test_the_bench_page_shows_the_reference_data(client):
    bench = F.make_bench(
        ref_uncertainty_deg=0.004,
        ref_uncertainty_k=2.0,
        ref_scale_error=0.001,
        timing_uncertainty_s=0.003,
    )
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    page = client.get(reverse("benches:bench_detail", args=[bench.pk])).content.decode()
    assert "data-ref-uncertainty" in page and "k = 2" in page
    assert "data-no-budget" not in page
