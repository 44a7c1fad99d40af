"""One log cannot certify several devices: a run whose log (same SHA-256) is another device's
run too is flagged and not certified unless a QA lead records why; a re-upload for the same
device says "same log as run #N"."""

from __future__ import annotations

import pytest
from django.core.exceptions import ValidationError
from django.urls import reverse

from dynerr_web.certification import selectors, services
from dynerr_web.certification.models import Certificate
from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from dynerr_web.rawfiles.services import raw_file_store
from dynerr_web.testing.benchruns import selectors as run_selectors
from dynerr_web.testing.benchruns import services as run_services
from dynerr_web.testing.benchruns.models import BenchRun, SharedLogJustification
from tests.web import factories as F

from .factories import make_done_run, make_issued, make_tolerance

pytestmark = pytest.mark.django_db


def _copy_of(run: BenchRun, *, device) -> BenchRun:
    """A second run, of `device`, on the very same stored log (what uploading the same file
    under another serial makes: raw files are deduplicated by SHA-256)."""
    other = make_done_run(device=device, profile=run.profile, bench=run.bench)
    other.raw_files.set(run.raw_files.all())
    return BenchRun.objects.select_related("result").get(pk=other.pk)


def _condition(run, tolerance=None):
    return next(
        c
        for c in selectors.certification_conditions(run=run, tolerance=tolerance)
        if c.code == "shared_log"
    )


@pytest.fixture
def pair():
    """Two runs of two devices of one model on one log, and a tolerance fixed before them."""
    device = F.make_device()
    profile = F.make_profile()
    tol = make_tolerance(device_model=device.device_model, profile=profile)
    first = make_done_run(device=device, profile=profile)
    second = _copy_of(first, device=F.make_device(device_model=device.device_model))
    return first, second, tol


def test_uploading_one_file_under_two_serials_flags_both_runs(pair):
    first, second, _ = pair
    for run, other in ((first, second), (second, first)):
        shared = run_selectors.shared_log(run=run)
        assert [r.pk for r in shared.other_devices] == [other.pk]
        assert shared.same_device == () and shared.blocks_certification


def test_a_shared_log_blocks_certification_for_another_device(pair):
    first, second, tol = pair
    cond = _condition(second, tol)
    assert not cond.ok and f"#{first.pk}" in cond.message
    with pytest.raises(services.CertificationError) as e:
        services.certificate_prepare(
            run=second, tolerance=tol, prepared_by=F.make_user(role=roles.QA_OPERATOR)
        )
    assert [c.code for c in e.value.conditions] == ["shared_log"]
    assert not Certificate.objects.exists()


def test_a_certificate_already_signed_does_not_let_a_second_device_through(pair, signing_key):
    first, second, tol = pair
    lead = F.make_user(role=roles.QA_LEAD)
    # The first device's run was justified and certified; the second device's is not.
    run_services.bench_run_justify_shared_log(
        run=first, lead=lead, reason="Two inclinometers logged in one file, one column each."
    )
    make_issued(
        draft=services.certificate_prepare(run=first, tolerance=tol, prepared_by=F.make_user()),
        lead=lead,
    )
    with pytest.raises(services.CertificationError):
        services.certificate_prepare(run=second, tolerance=tol, prepared_by=F.make_user())
    assert Certificate.objects.filter(state=Certificate.State.ISSUED).count() == 1


def test_a_leads_justification_lets_the_run_be_certified_and_is_audited(pair):
    first, second, tol = pair
    lead = F.make_user(role=roles.QA_LEAD)
    reason = "The bench logged both devices in one file; each run reads its own column."
    j = run_services.bench_run_justify_shared_log(run=second, lead=lead, reason=reason)
    assert j.other_run_ids == [first.pk]
    cond = _condition(second, tol)
    assert cond.ok and reason in cond.message
    draft = services.certificate_prepare(run=second, tolerance=tol, prepared_by=F.make_user())
    assert draft.state == Certificate.State.DRAFT
    entry = AuditEntry.objects.filter(
        model="benchruns.sharedlogjustification", object_pk=str(j.pk)
    ).get()
    assert entry.reason == reason and entry.actor_id == lead.pk


def test_a_justification_does_not_cover_a_run_added_later(pair):
    first, second, tol = pair
    run_services.bench_run_justify_shared_log(
        run=second,
        lead=F.make_user(role=roles.QA_LEAD),
        reason="Two devices in one file, by column.",
    )
    third = _copy_of(first, device=F.make_device(device_model=first.device.device_model))
    cond = _condition(second, tol)
    assert not cond.ok and f"#{third.pk}" in cond.message


def test_only_a_lead_may_justify_and_must_say_why(pair):
    _, second, _ = pair
    with pytest.raises(ValidationError) as e:
        run_services.bench_run_justify_shared_log(
            run=second, lead=F.make_user(role=roles.QA_OPERATOR), reason="Because I say so, really."
        )
    assert e.value.code == "not_a_lead"
    with pytest.raises(ValidationError, match="at least 10"):
        run_services.bench_run_justify_shared_log(
            run=second, lead=F.make_user(role=roles.QA_LEAD), reason="ok"
        )
    assert not SharedLogJustification.objects.exists()


def test_a_run_sharing_nothing_needs_no_justification():
    run = make_done_run()
    assert run_selectors.shared_log(run=run) is None
    assert _condition(run).ok
    with pytest.raises(ValidationError) as e:
        run_services.bench_run_justify_shared_log(
            run=run, lead=F.make_user(role=roles.QA_LEAD), reason="Nothing is shared here at all."
        )
    assert e.value.code == "no_shared_log"


def test_a_re_upload_for_the_same_device_says_same_log_and_does_not_block(client):
    run = make_done_run()
    again = _copy_of(run, device=run.device)
    shared = run_selectors.shared_log(run=again)
    assert [r.pk for r in shared.same_device] == [run.pk] and not shared.blocks_certification
    assert _condition(again).ok
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    page = client.get(reverse("benchruns:run_detail", args=[again.pk])).content.decode()
    assert 'data-shared-log="same-device"' in page
    assert "Same log as" in page and f"run #{run.pk}" in page


def test_a_shared_bench_log_is_not_a_shared_device_log():
    # Two devices on one bench at once: two device logs, one bench log. Normal.
    program = F.make_program()
    sim = F.simulated_run(program=program)
    a, _ = F.make_run(program=program, sim=sim)
    device_log = F.uploaded("device_b.csv", F.simulated_csv(sim).read() + b"\n")
    b = BenchRun.objects.create(
        device=F.make_device(),
        bench=a.bench,
        program=program,
        profile=program.profile,
        operator=a.operator,
        tested_at=a.tested_at,
    )
    own = raw_file_store(uploaded=device_log, role="device_log", user=a.operator)
    bench_log = raw_file_store(
        uploaded=F.uploaded("bench.csv", b"t,x\n0,1\n"), role="bench_log", user=a.operator
    )
    b.raw_files.set([own, bench_log])
    a.raw_files.add(bench_log)
    assert run_selectors.shared_log(run=b) is None


def test_the_run_page_and_the_prepare_page_show_the_block_and_the_lead_form(client, pair):
    first, second, _ = pair
    lead = F.make_user(role=roles.QA_LEAD)
    client.force_login(lead)
    page = client.get(reverse("benchruns:run_detail", args=[second.pk])).content.decode()
    assert 'data-shared-log="other-device"' in page and "data-shared-log-form" in page
    assert f"run #{first.pk}" in page
    prepare = client.get(reverse("certificates:prepare", args=[second.pk])).content.decode()
    assert "one record cannot certify two devices" in prepare
    resp = client.post(
        reverse("benchruns:run_justify_shared_log", args=[second.pk]),
        {"reason": "Both devices were recorded in one file, one column each."},
    )
    assert resp.status_code == 302
    page = client.get(reverse("benchruns:run_detail", args=[second.pk])).content.decode()
    assert "data-shared-log-justified" in page and "data-shared-log-form" not in page


def test_an_operator_sees_the_block_but_no_form_and_cannot_post(client, pair):
    _, second, _ = pair
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    page = client.get(reverse("benchruns:run_detail", args=[second.pk])).content.decode()
    assert 'data-shared-log="other-device"' in page and "data-shared-log-form" not in page
    resp = client.post(
        reverse("benchruns:run_justify_shared_log", args=[second.pk]),
        {"reason": "I would like to certify this one please."},
    )
    assert resp.status_code == 403 and not SharedLogJustification.objects.exists()


def test_the_api_shows_the_shared_log_of_a_run(pair):
    from rest_framework.test import APIClient

    first, second, _ = pair
    api = APIClient()
    api.force_authenticate(F.make_user(role=roles.AUDITOR))
    body = api.get(f"/api/v1/bench-runs/{second.pk}/").json()
    assert body["shared_log"]["other_device_runs"] == [first.pk]
    assert body["shared_log"]["blocks_certification"] is True
    assert body["stalled"] == ""


def test_a_draft_prepared_before_the_log_was_shared_cannot_be_signed(client, signing_key):
    device = F.make_device()
    profile = F.make_profile()
    tol = make_tolerance(device_model=device.device_model, profile=profile)
    first = make_done_run(device=device, profile=profile)
    draft = services.certificate_prepare(run=first, tolerance=tol, prepared_by=F.make_user())
    # Then the same file is uploaded under another serial.
    _copy_of(first, device=F.make_device(device_model=device.device_model))
    lead = F.make_user(role=roles.QA_LEAD)
    client.force_login(lead)
    page = client.get(reverse("certificates:certificate_detail", args=[draft.pk])).content
    assert "one record cannot certify two devices" in page.decode()
    with pytest.raises(services.CertificationError) as e:
        services.certificate_sign(certificate=draft, signer=lead, password=F.PASSWORD)
    assert [c.code for c in e.value.conditions] == ["shared_log"]
    draft.refresh_from_db()
    assert draft.state == Certificate.State.DRAFT and not draft.number
