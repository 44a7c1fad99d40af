"""An issued certificate never changes: the service, the model and the database all refuse.

The database refusal is checked with raw SQL, which bypasses Django entirely; it runs on
SQLite and, with DATABASE_URL set, on PostgreSQL (triggers of migration certificates 0003).
"""

import pytest
from django.db import IntegrityError, connection, transaction

from dynerr_web.certification import services
from dynerr_web.certification.models import (
    Certificate,
    CertificateCounter,
    ImmutableCertificateError,
)

from .factories import make_draft, make_issued

pytestmark = pytest.mark.django_db


def _raw(sql, params=()):
    with transaction.atomic(), connection.cursor() as cur:  # a savepoint: PG aborts otherwise
        cur.execute(sql, params)


def test_the_service_refuses_to_edit_an_issued_certificate(operator):
    cert = make_issued()
    with pytest.raises(ImmutableCertificateError, match="cannot be changed"):
        services.certificate_update(certificate=cert, actor=operator, remarks="fix a typo")
    with pytest.raises(ImmutableCertificateError):
        services.certificate_discard(certificate=cert, actor=operator, reason="oops")


def test_the_model_refuses_to_save_or_delete_an_issued_certificate():
    cert = make_issued()
    cert.verdict = "fail"
    with pytest.raises(ImmutableCertificateError, match="verdict"):
        cert.save()
    cert.refresh_from_db()
    with pytest.raises(ImmutableCertificateError):
        cert.delete()
    assert Certificate.objects.get(pk=cert.pk).verdict == cert.verdict


@pytest.mark.parametrize(
    ("column", "value"),
    [
        ("verdict", "fail"),
        ("number", "DE-1999-000001"),
        ("pdf_sha256", "0" * 64),
        ("figures", '{"result": {"sigma_deg": 0.001}}'),
        ("signed_name", "someone else"),
    ],
)
def test_the_database_refuses_a_raw_sql_update_of_an_issued_certificate(column, value):
    cert = make_issued()
    with pytest.raises(IntegrityError):
        _raw(f"UPDATE certificates_certificate SET {column} = %s WHERE id = %s", [value, cert.pk])
    with pytest.raises(IntegrityError), transaction.atomic():
        Certificate.objects.filter(pk=cert.pk).update(remarks="edited behind the model's back")
    fresh = Certificate.objects.get(pk=cert.pk)
    assert (fresh.verdict, fresh.number, fresh.pdf_sha256) == (
        cert.verdict,
        cert.number,
        cert.pdf_sha256,
    )


def test_the_database_refuses_to_delete_an_issued_certificate():
    cert = make_issued()
    with pytest.raises(IntegrityError):
        _raw("DELETE FROM certificates_certificate WHERE id = %s", [cert.pk])
    assert Certificate.objects.filter(pk=cert.pk).exists()


def test_the_database_lets_only_the_revoke_transition_through_and_only_once():
    cert = make_issued()
    # The revoke transition (the service's own UPDATE) is allowed ...
    _raw(
        "UPDATE certificates_certificate SET state = 'revoked', revoked_at = %s, "
        "revoke_reason = 'wrong serial' WHERE id = %s",
        [cert.issued_at, cert.pk],
    )
    # ... but not together with another column, nor back, nor a second time.
    for sql in (
        "UPDATE certificates_certificate SET state = 'issued', revoked_at = NULL, "
        "revoke_reason = '' WHERE id = %s",
        "UPDATE certificates_certificate SET revoke_reason = 'other' WHERE id = %s",
    ):
        with pytest.raises(IntegrityError):
            _raw(sql, [cert.pk])
    assert Certificate.objects.get(pk=cert.pk).revoke_reason == "wrong serial"


def test_a_draft_stays_editable(operator):
    draft = make_draft()
    services.certificate_update(certificate=draft, actor=operator, remarks="second look")
    _raw(
        "UPDATE certificates_certificate SET remarks = 'raw edit of a draft' WHERE id = %s",
        [draft.pk],
    )
    assert Certificate.objects.get(pk=draft.pk).remarks == "raw edit of a draft"


def test_the_year_counter_only_moves_up_by_one():
    cert = make_issued()
    with pytest.raises(IntegrityError):
        _raw(
            "UPDATE certificates_certificatecounter SET last = last - 1 WHERE year = %s",
            [cert.year],
        )
    with pytest.raises(IntegrityError):
        _raw(
            "UPDATE certificates_certificatecounter SET last = last + 5 WHERE year = %s",
            [cert.year],
        )
    assert CertificateCounter.objects.get(year=cert.year).last == 1
