"""A run is certified only when it is done, its bench was in calibration on the test date, its
motion was valid, its record long enough, and the tolerance fits; else the page says why."""

import datetime as dt

import pytest
from django.urls import reverse
from django.utils import timezone

from dynerr_web.certification import selectors, services
from dynerr_web.certification.models import Certificate, CertificateCounter, DecisionRule
from dynerr_web.testing.benchruns.models import BenchRun, Status
from tests.web import factories as F

from .factories import analysed, make_done_run, make_issued, make_tolerance

pytestmark = pytest.mark.django_db


def _failing(run, tolerance=None):
    return {
        c.code for c in selectors.certification_conditions(run=run, tolerance=tolerance) if not c.ok
    }


def _tol_then_run(**run_kw):
    device = run_kw.pop("device", None) or F.make_device()
    profile = run_kw.pop("profile", None) or F.make_profile()
    tol = make_tolerance(device_model=device.device_model, profile=profile, **run_kw.pop("tol", {}))
    return tol, make_done_run(device=device, profile=profile, **run_kw)


def test_a_good_run_meets_every_condition(operator):
    tol, run = _tol_then_run()
    assert _failing(run, tol) == set()
    cert = services.certificate_prepare(run=run, tolerance=tol, prepared_by=operator)
    assert cert.state == Certificate.State.DRAFT


def test_a_run_on_a_bench_out_of_calibration_cannot_be_certified(operator):
    bench = F.make_bench(in_calibration=False)  # due ten days ago; the run was an hour ago
    tol, run = _tol_then_run(bench=bench)
    assert _failing(run, tol) == {"calibration"}
    with pytest.raises(services.CertificationError) as e:
        services.certificate_prepare(run=run, tolerance=tol, prepared_by=operator)
    assert [c.code for c in e.value.conditions] == ["calibration"]
    assert bench.code in e.value.messages[0] and "not in calibration" in e.value.messages[0]
    assert not Certificate.objects.exists() and not CertificateCounter.objects.exists()


def test_calibration_is_judged_on_the_test_date_not_today():
    bench = F.make_bench(in_calibration=False)  # due ten days ago
    tested = timezone.now() - dt.timedelta(days=30)
    tol, run = _tol_then_run(bench=bench, tested_at=tested)
    assert "calibration" not in _failing(run, tol)


def test_the_prepare_page_lists_the_condition_that_fails(client, operator):
    tol, run = _tol_then_run(bench=F.make_bench(in_calibration=False))
    client.force_login(operator)
    page = client.get(reverse("certificates:prepare", args=[run.pk])).content.decode()
    assert 'data-condition="calibration" data-ok="false"' in page
    resp = client.post(reverse("certificates:prepare", args=[run.pk]), {"tolerance": tol.pk})
    assert resp.status_code == 400
    assert "not in calibration" in resp.content.decode()
    assert not Certificate.objects.exists()


def test_a_run_that_is_not_done_cannot_be_certified():
    tol, run = _tol_then_run()
    BenchRun.objects.filter(pk=run.pk).update(status=Status.FAILED)
    run.refresh_from_db()
    assert "done" in _failing(run, tol)


def test_a_run_whose_motion_left_the_program_bands_cannot_be_certified():
    tol, run = _tol_then_run(motion_valid=False)
    assert _failing(run, tol) == {"motion"}
    tol2, run2 = _tol_then_run(motion_valid=None)
    assert _failing(run2, tol2) == {"motion"}


def test_a_record_too_short_for_the_resolution_cannot_be_certified():
    # 300 s with the default lag (a tenth): Parzen b = 1.85/30 s = 0.062 Hz > 0.05 Hz, the
    # lower edge of the profile's band (Jenkins & Watts Table 6.5; analysis.spectral).
    short = analysed(duration_s=300.0)
    assert short["result"]["summary"]["resolution_hz"] == pytest.approx(1.85 / 30.0, rel=0.01)
    tol, run = _tol_then_run(duration_s=300.0)
    conds = {c.code: c for c in selectors.certification_conditions(run=run, tolerance=tol)}
    assert not conds["record_length"].ok
    assert "about 371 s" in conds["record_length"].message  # 300·0.0617/0.05, rounded up
    assert {k for k, c in conds.items() if not c.ok} == {"record_length"}


def test_a_tolerance_made_after_the_run_cannot_certify_it():
    device, profile = F.make_device(), F.make_profile()
    run = make_done_run(device=device, profile=profile)
    tol = make_tolerance(device_model=device.device_model, profile=profile)
    assert _failing(run, tol) == {"rule_before_run"}


def test_retiring_or_renaming_a_tolerance_does_not_move_its_rule_time():
    tol, run = _tol_then_run()
    before = tol.fixed_at
    tol.name = "renamed"
    tol.save()
    tol.refresh_from_db()
    assert tol.fixed_at == before
    tol.sigma_limit_deg = 2.0
    tol.save()
    tol.refresh_from_db()
    assert tol.fixed_at > before
    assert "rule_before_run" in _failing(run, tol)


def test_a_tolerance_of_another_model_or_profile_does_not_fit():
    _tol, run = _tol_then_run()
    other = make_tolerance(device_model=F.make_device_model(), profile=F.make_profile())
    run2 = make_done_run(device=run.device, profile=run.profile)
    assert {"tolerance_model", "tolerance_profile"} <= _failing(run2, other)


def test_a_band_limit_needs_the_run_analysed_in_that_band(lead):
    # MSC.116(73) limits the error above 0.033 Hz; an attitude sensor's roll output here.
    device, profile = F.make_device(kind="attitude_sensor"), F.make_profile()
    tol = services.tolerance_create_from_preset(
        actor=lead,
        preset="imo-msc116-thd",
        device_model=device.device_model,
        profile=profile,
        decision_rule=DecisionRule.SIMPLE,
    )
    plain = make_done_run(device=device, profile=profile)
    assert _failing(plain, tol) == {"band"}
    # The same run analysed with band = [0.033 Hz, Nyquist] (fs = 10 Hz).
    banded = make_done_run(device=device, profile=profile, band=(0.033, 5.0))
    assert _failing(banded, tol) == set()


def test_a_run_with_a_valid_certificate_cannot_get_a_second(operator):
    cert = make_issued()
    conds = _failing(cert.run, cert.tolerance)
    assert conds == {"single_certificate"}
    with pytest.raises(services.CertificationError, match=cert.number):
        services.certificate_prepare(run=cert.run, tolerance=cert.tolerance, prepared_by=operator)


def test_the_prepare_page_lists_each_run_condition_once(client, operator):
    _tol, run = _tol_then_run(bench=F.make_bench(in_calibration=False))
    client.force_login(operator)
    page = client.get(reverse("certificates:prepare", args=[run.pk])).content.decode()
    # Once under the run's conditions, not again under the tolerance.
    assert page.count('data-condition="calibration"') == 1
    assert page.count('data-condition="done"') == 1
