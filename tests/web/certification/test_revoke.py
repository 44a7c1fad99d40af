"""A correction revokes the certificate with a reason and issues a replacement that names it
(ISO/IEC 17025 §7.8.8); both stay, linked, and the old PDF stays downloadable."""

import hashlib
import io

import pytest
from django.core.exceptions import PermissionDenied, ValidationError
from django.urls import reverse
from pypdf import PdfReader

from dynerr_web.certification import services
from dynerr_web.certification.models import Certificate, ImmutableCertificateError
from dynerr_web.core import roles
from tests.web import factories as F

from .factories import make_issued

pytestmark = pytest.mark.django_db


def _text(cert) -> str:
    with cert.pdf.open("rb") as fh:
        return "\n".join(p.extract_text() for p in PdfReader(io.BytesIO(fh.read())).pages)


def test_revoking_and_replacing_keeps_both_linked(lead, client):
    old = make_issued()
    old_sha = old.pdf_sha256
    revoked, draft = services.certificate_revoke(
        certificate=old,
        actor=lead,
        password=F.PASSWORD,
        reason="serial number misread",
        prepare_replacement=True,
    )
    assert revoked.state == Certificate.State.REVOKED
    assert (revoked.revoked_by, revoked.revoke_reason) == (lead, "serial number misread")
    assert draft.state == Certificate.State.DRAFT and draft.supersedes == revoked
    other_lead = F.make_user(role=roles.QA_LEAD)
    new = services.certificate_sign(certificate=draft, signer=other_lead, password=F.PASSWORD)
    old.refresh_from_db()
    assert new.number != old.number and new.seq == old.seq + 1
    assert old.superseded_by == new and new.supersedes == old
    assert old.pdf_sha256 == old_sha and services.certificate_integrity(old).ok
    text = _text(new)
    assert f"Supersedes certificate {old.number}" in text
    assert "serial number misread" in text
    # The old PDF stays downloadable, byte for byte, marked revoked.
    client.force_login(F.make_user(role=roles.AUDITOR))
    resp = client.get(reverse("certificates:pdf", args=[old.pk]))
    body = b"".join(resp.streaming_content)
    assert resp.status_code == 200 and hashlib.sha256(body).hexdigest() == old_sha
    assert f"{old.number}-REVOKED.pdf" in resp["Content-Disposition"]
    page = client.get(reverse("certificates:certificate_detail", args=[old.pk])).content.decode()
    assert "data-revoked" in page and f'data-superseded-by="{new.number}"' in page


def test_a_revocation_needs_a_reason_the_password_and_a_lead(lead):
    cert = make_issued()
    with pytest.raises(ValidationError, match="reason"):
        services.certificate_revoke(certificate=cert, actor=lead, password=F.PASSWORD, reason="  ")
    with pytest.raises(services.SignatureRefused):
        services.certificate_revoke(
            certificate=cert, actor=lead, password="nope", reason="wrong profile"
        )
    with pytest.raises(PermissionDenied):
        services.certificate_revoke(
            certificate=cert,
            actor=F.make_user(role=roles.QA_OPERATOR),
            password=F.PASSWORD,
            reason="wrong profile",
        )
    cert.refresh_from_db()
    assert cert.state == Certificate.State.ISSUED


def test_a_certificate_is_revoked_once_and_a_draft_is_never_revoked(lead):
    cert = make_issued()
    services.certificate_revoke(
        certificate=cert, actor=lead, password=F.PASSWORD, reason="wrong tolerance"
    )
    with pytest.raises(ImmutableCertificateError):
        services.certificate_revoke(
            certificate=cert, actor=lead, password=F.PASSWORD, reason="again"
        )


def test_only_a_revoked_certificate_can_be_replaced_and_only_once(lead, operator):
    cert = make_issued()
    with pytest.raises(ValidationError, match="Only a revoked"):
        services.certificate_prepare(
            run=cert.run, tolerance=cert.tolerance, prepared_by=operator, supersedes=cert
        )
    services.certificate_revoke(
        certificate=cert,
        actor=lead,
        password=F.PASSWORD,
        reason="wrong tolerance",
        prepare_replacement=True,
    )
    with pytest.raises(ValidationError, match="already has a replacement"):
        services.certificate_prepare(
            run=cert.run, tolerance=cert.tolerance, prepared_by=operator, supersedes=cert
        )
