"""Preparing, signing and numbering: a QA lead signs with their password; numbers are
unique and gap-free per year, also when signers race (PostgreSQL)."""

import datetime as dt
import hashlib
import re
import threading

import pytest
from django.core.exceptions import ImproperlyConfigured, PermissionDenied
from django.db import connection, connections
from django.utils import timezone

from dynerr_web.certification import services
from dynerr_web.certification.models import Certificate, CertificateCounter
from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from tests.web import factories as F

from .factories import make_draft, make_issued

NUMBER = re.compile(r"^DE-\d{4}-\d{6}$")


@pytest.mark.django_db
def test_a_draft_has_frozen_figures_and_no_number(operator):
    draft = make_draft(operator=operator)
    assert draft.number is None and draft.seq is None and draft.year is None
    assert not CertificateCounter.objects.exists()
    res = draft.run.result
    assert draft.figures["result"]["sigma_deg"] == res.sigma_deg
    assert draft.figures["device"]["serial"] == draft.run.device.serial
    assert draft.figures["raw_files"][0]["sha256"] == draft.run.raw_files.get().sha256
    assert draft.decision["criteria"][0]["name"] == "sigma"
    assert draft.verdict == draft.decision["verdict"]


@pytest.mark.django_db
def test_the_fixture_sigma_agrees_with_the_simulators_analytic_sigma():
    # The independent truth: analysis.simulate's σ of the injected error; the estimate lies in
    # its own 95 % interval around it (the factory keeps the real analysis output).
    from .factories import analysed

    a = analysed()
    r = a["result"]
    assert r["sigma_ci_low_deg"] <= a["sigma_analytic"] <= r["sigma_ci_high_deg"]


@pytest.mark.django_db
def test_a_lead_signs_with_their_password_and_the_certificate_is_issued(lead):
    draft = make_draft()
    cert = services.certificate_sign(certificate=draft, signer=lead, password=F.PASSWORD)
    cert.refresh_from_db()
    assert cert.state == Certificate.State.ISSUED
    assert NUMBER.match(cert.number) and cert.number.endswith("-000001")
    assert cert.number == f"DE-{timezone.localdate().year}-000001"
    assert (cert.signed_by, cert.signed_name, cert.signature_meaning) == (
        lead,
        "Lev Lead",
        "approved",
    )
    with cert.pdf.open("rb") as fh:
        data = fh.read()
    assert hashlib.sha256(data).hexdigest() == cert.pdf_sha256
    assert (
        cert.signature_hash
        == hashlib.sha256((cert.record_sha256 + cert.pdf_sha256).encode()).hexdigest()
    )
    assert cert.record_sha256 == services.record_hash(cert)
    assert services.certificate_integrity(cert).ok
    signed = AuditEntry.objects.filter(
        model="certificates.certificate", object_pk=str(cert.pk), changes__event="signed"
    )
    assert signed.get().actor_username == lead.username


@pytest.mark.django_db
def test_a_wrong_password_signs_nothing_and_is_recorded(lead):
    draft = make_draft()
    with pytest.raises(services.SignatureRefused, match="password"):
        services.certificate_sign(certificate=draft, signer=lead, password="not-it")
    draft.refresh_from_db()
    assert draft.state == Certificate.State.DRAFT and draft.number is None
    assert not CertificateCounter.objects.exists()
    assert AuditEntry.objects.filter(
        changes__event="signature refused", actor_username=lead.username
    ).exists()


@pytest.mark.django_db
def test_an_operator_cannot_sign_and_the_preparer_cannot_sign_their_own():
    operator = F.make_user(role=roles.QA_OPERATOR)
    draft = make_draft()
    with pytest.raises(PermissionDenied):
        services.certificate_sign(certificate=draft, signer=operator, password=F.PASSWORD)
    lead = F.make_user(role=roles.QA_LEAD)
    own = make_draft(operator=lead)
    with pytest.raises(services.SignatureRefused, match="must not be the one who prepared"):
        services.certificate_sign(certificate=own, signer=lead, password=F.PASSWORD)


@pytest.mark.django_db
def test_numbers_are_gap_free_through_discards_and_failed_signatures(settings, lead, operator):
    first = make_issued(lead=lead)
    discarded = make_draft()
    services.certificate_discard(certificate=discarded, actor=operator, reason="wrong run")
    failing = make_draft()
    good_key = settings.CERT_SIGNING_P12
    settings.CERT_SIGNING_P12 = "/nonexistent/lab.p12"  # signing fails after the number
    with pytest.raises(ImproperlyConfigured):
        services.certificate_sign(certificate=failing, signer=lead, password=F.PASSWORD)
    settings.CERT_SIGNING_P12 = good_key
    failing.refresh_from_db()
    assert failing.state == Certificate.State.DRAFT and failing.number is None
    second = services.certificate_sign(certificate=failing, signer=lead, password=F.PASSWORD)
    third = make_issued(lead=lead)
    seqs = [c.seq for c in (first, second, third)]
    assert seqs == [1, 2, 3]
    assert CertificateCounter.objects.get(year=first.year).last == 3
    assert Certificate.objects.get(pk=discarded.pk).number is None


@pytest.mark.django_db
def test_each_year_starts_at_one(lead):
    a = make_issued(lead=lead, now=dt.datetime(2026, 12, 31, 23, 0, tzinfo=dt.UTC))
    b = make_issued(lead=lead, now=dt.datetime(2027, 1, 1, 0, 30, tzinfo=dt.UTC))
    c = make_issued(lead=lead, now=dt.datetime(2027, 1, 2, 9, 0, tzinfo=dt.UTC))
    assert (a.number, b.number, c.number) == ("DE-2026-000001", "DE-2027-000001", "DE-2027-000002")


@pytest.mark.django_db(transaction=True)
def test_concurrent_signers_get_unique_consecutive_numbers():
    if connection.vendor != "postgresql":
        pytest.skip(
            "row locks (SELECT … FOR UPDATE) are tested on PostgreSQL: set DATABASE_URL; "
            "SQLite serialises writers and is covered by the serial tests"
        )
    n = 6
    drafts = [make_draft() for _ in range(n)]
    leads = [F.make_user(role=roles.QA_LEAD) for _ in range(n)]
    barrier = threading.Barrier(n)
    numbers, errors = [], []

    def sign(draft, lead):
        try:
            barrier.wait(timeout=300)
            c = services.certificate_sign(certificate=draft, signer=lead, password=F.PASSWORD)
            numbers.append(c.seq)
        except Exception as exc:  # collected and asserted below
            errors.append(exc)
        finally:
            connections.close_all()

    threads = [threading.Thread(target=sign, args=pair) for pair in zip(drafts, leads, strict=True)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=600)
    assert not errors, errors
    assert sorted(numbers) == list(range(1, n + 1))
    year = timezone.localdate().year
    assert CertificateCounter.objects.get(year=year).last == n
    assert sorted(Certificate.objects.filter(year=year).values_list("seq", flat=True)) == list(
        range(1, n + 1)
    )
