"""Reference standards: calibration certificates, the frozen run → reference link, the
in-calibration check on the test date, the budget's reference uncertainty, the data
migration of the benches' free-text reference."""

from __future__ import annotations

import datetime as dt
import hashlib

import pytest
from django.core.exceptions import PermissionDenied, ValidationError
from django.utils import timezone

from dynerr_web.certification.services import impact
from dynerr_web.core.models import AuditEntry
from dynerr_web.lab.standards import selectors, services
from dynerr_web.lab.standards.models import StandardCalibration
from dynerr_web.testing.benchruns.models import RunReference, Status
from tests.web import factories as F

pytestmark = pytest.mark.django_db

TODAY = timezone.localdate()
REFERENCE = {
    "ref_uncertainty_deg": 0.004,
    "ref_uncertainty_k": 2.0,
    "ref_scale_error": 0.002,
    "timing_uncertainty_s": 0.005,
}


def _standard(bench, lead, **kw):
    return services.standard_create(
        code=kw.pop("code", f"ref-{bench.code}"),
        name="encoder",
        serial="SN-1",
        bench=bench,
        user=lead,
        **kw,
    )


def _cal(standard, lead, *, on, due, u=None, k=2.0, number="C-1", file=None):
    return services.standard_calibration_record(
        standard=standard,
        user=lead,
        calibrated_on=on,
        due_on=due,
        certificate_number=number,
        issuer="VNIIM",
        uncertainty_deg=u,
        uncertainty_k=k,
        file=file,
    )


def test_a_calibration_certificate_file_is_kept_with_its_sha256(lead):
    standard = _standard(F.make_bench(), lead)
    body = b"%PDF-1.4 calibration certificate C-1\n"
    cal = _cal(
        standard,
        lead,
        on=TODAY - dt.timedelta(days=10),
        due=TODAY + dt.timedelta(days=355),
        u=0.01,
        file=F.uploaded("C-1.pdf", body),
    )
    cal.refresh_from_db()
    # Truth: hashlib on the uploaded bytes; the stored bytes read back equal them.
    assert cal.file_sha256 == hashlib.sha256(body).hexdigest()
    assert cal.file_size == len(body) and cal.file_name == "C-1.pdf"
    assert cal.file.name.startswith(f"calibrations/{cal.file_sha256[:2]}/{cal.file_sha256}/")
    with cal.file.open("rb") as fh:
        assert fh.read() == body
    assert AuditEntry.objects.filter(
        model="standards.standardcalibration", object_pk=str(cal.pk)
    ).exists()


def test_a_certificate_that_falls_due_before_it_was_done_is_refused(lead):
    standard = _standard(F.make_bench(), lead)
    with pytest.raises(ValidationError) as exc:
        _cal(standard, lead, on=TODAY, due=TODAY - dt.timedelta(days=1))
    assert exc.value.error_dict["due_on"][0].code == "due_before_calibration"
    assert not StandardCalibration.objects.exists()


def test_only_leads_register_standards(operator):
    with pytest.raises(PermissionDenied):
        services.standard_create(code="x", name="x", user=operator)


def test_the_calibration_valid_on_a_date_is_the_one_whose_interval_holds_it(lead):
    standard = _standard(F.make_bench(), lead)
    old = _cal(
        standard,
        lead,
        on=TODAY - dt.timedelta(days=400),
        due=TODAY - dt.timedelta(days=35),
        number="old",
    )
    new = _cal(
        standard,
        lead,
        on=TODAY - dt.timedelta(days=30),
        due=TODAY + dt.timedelta(days=335),
        number="new",
    )
    assert selectors.calibration_on(standard, TODAY - dt.timedelta(days=100)) == old
    assert selectors.calibration_on(standard, TODAY) == new
    # The gap between the two certificates: nothing covers it.
    assert selectors.calibration_on(standard, TODAY - dt.timedelta(days=32)) is None


def test_a_run_is_linked_to_the_reference_and_certificate_valid_on_its_test_date(
    lead, django_capture_on_commit_callbacks
):
    bench = F.make_bench(**REFERENCE)
    standard = _standard(bench, lead)
    first = _cal(
        standard,
        lead,
        on=TODAY - dt.timedelta(days=30),
        due=TODAY + dt.timedelta(days=335),
        u=0.02,
        k=2.0,
        number="C-2026",
    )
    program = F.make_program(bench=bench)
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run(program=program)
    link = RunReference.objects.get(run=run)
    assert (link.standard, link.calibration, link.in_calibration) == (standard, first, True)
    # A certificate recorded later, covering the same day, does not rewrite the frozen link.
    _cal(
        standard,
        lead,
        on=TODAY - dt.timedelta(days=1),
        due=TODAY + dt.timedelta(days=700),
        u=0.5,
        number="later",
    )
    link.refresh_from_db()
    assert link.calibration == first
    run.refresh_from_db()
    assert run.status == Status.DONE and run.bench_in_calibration is True


def test_the_budget_takes_the_reference_uncertainty_from_the_valid_certificate(
    lead, django_capture_on_commit_callbacks
):
    bench = F.make_bench(**REFERENCE)  # bench field: U = 0.004°, k = 2
    standard = _standard(bench, lead)
    _cal(
        standard,
        lead,
        on=TODAY - dt.timedelta(days=30),
        due=TODAY + dt.timedelta(days=335),
        u=0.03,
        k=3.0,
        number="C-77",
    )
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run(program=F.make_program(bench=bench))
    run.refresh_from_db()
    ref = run.result.summary["budget"]["reference"]
    # Truth: the standard uncertainty of the certificate, U/k = 0.03/3 (not the bench's 0.002).
    assert ref["u_ref_deg"] == pytest.approx(0.01, rel=1e-12)
    assert "C-77" in ref["source"]


def test_without_a_certificate_uncertainty_the_budget_falls_back_to_the_bench_fields(lead):
    bench = F.make_bench(**REFERENCE)
    standard = _standard(bench, lead)
    _cal(standard, lead, on=TODAY - dt.timedelta(days=30), due=TODAY + dt.timedelta(days=335))
    ref = bench.reference_data(calibration=selectors.bench_reference_calibration(bench, TODAY))
    # Truth: the bench's own figures, 0.004 at k = 2.
    assert (ref.ref_uncertainty_deg, ref.ref_k) == (0.004, 2.0)


def test_a_run_with_a_reference_out_of_calibration_is_flagged(
    lead, django_capture_on_commit_callbacks
):
    bench = F.make_bench()  # the bench's own dates are in calibration
    standard = _standard(bench, lead)
    _cal(standard, lead, on=TODAY - dt.timedelta(days=400), due=TODAY - dt.timedelta(days=5))
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run(program=F.make_program(bench=bench))
    run.refresh_from_db()
    link = RunReference.objects.get(run=run)
    assert link.calibration is None and link.in_calibration is False
    assert run.bench_in_calibration is False


def test_marking_out_of_tolerance_needs_a_reason_and_a_lead(lead, operator):
    standard = _standard(F.make_bench(), lead)
    with pytest.raises(ValidationError) as exc:
        impact.standard_mark_out_of_tolerance(standard=standard, since=TODAY, reason=" ", user=lead)
    assert exc.value.error_dict["reason"][0].code == "reason_required"
    with pytest.raises(PermissionDenied):
        impact.standard_mark_out_of_tolerance(
            standard=standard, since=TODAY, reason="drift", user=operator
        )
    standard.refresh_from_db()
    assert standard.out_of_tolerance_since is None
