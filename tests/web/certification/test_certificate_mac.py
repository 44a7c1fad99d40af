"""An issued certificate carries an HMAC of its number and hashes (issue 19 item 2).

The table owner swaps the stored PDF and rewrites ``pdf_sha256`` and ``signature_hash`` so
that every plain hash recomputes; without the key the MAC does not match: the certificate
page says so, the PDF is not served (web 409, API 409 with the code), the public
verification does not call the forged file genuine, and the failure is in the trail.
The truth is the key: the MAC is recomputed here with ``hmac`` as documented.
"""

from __future__ import annotations

import hashlib
import hmac

from django.conf import settings
from django.db import connection
from django.urls import reverse

from dynerr_web.certification import dbguard, services
from dynerr_web.certification.models import Certificate
from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from tests.web import factories as F

from .factories import make_issued


def _documented_mac(cert: Certificate) -> str:
    k = hmac.new(settings.AUDIT_HMAC_KEY.encode(), b"dynerr-content-mac-key/1", hashlib.sha256)
    text = "dynerr-content-mac/1:" + ":".join(
        [
            "certificates.certificate",
            f"number={cert.number}",
            cert.record_sha256,
            cert.pdf_sha256,
            cert.signature_hash,
        ]
    )
    return hmac.new(k.digest(), text.encode(), hashlib.sha256).hexdigest()


def _sql(sql, params=()):
    with connection.cursor() as cur:
        cur.execute(sql, params)


def _forge(cert: Certificate) -> bytes:
    """The owner's rewrite: other PDF bytes, and every plain hash recomputed to match."""
    forged = b"%PDF-1.7\n% forged certificate\n%%EOF\n"
    with open(cert.pdf.path, "wb") as fh:
        fh.write(forged)
    pdf_sha = hashlib.sha256(forged).hexdigest()
    sig = hashlib.sha256((cert.record_sha256 + pdf_sha).encode()).hexdigest()
    for sql in dbguard.unguard_sql(connection.vendor):
        _sql(sql)
    _sql(
        "UPDATE certificates_certificate SET pdf_sha256 = %s, signature_hash = %s WHERE id = %s",
        [pdf_sha, sig, cert.pk],
    )
    return forged


def test_an_issued_certificate_carries_the_documented_mac(db):
    cert = make_issued()
    assert cert.content_mac == _documented_mac(cert)
    assert services.certificate_integrity(cert).ok


def test_a_certificate_rewritten_with_recomputed_hashes_is_shown_refused_and_audited(db, client):
    cert = make_issued()
    forged = _forge(cert)
    stored = Certificate.objects.get(pk=cert.pk)
    integrity = services.certificate_integrity(stored, audit=False)
    # Every plain hash recomputes: only the key tells.
    assert integrity.pdf_matches and integrity.record_matches and integrity.signature_matches
    assert not integrity.mac_matches and not integrity.ok

    client.force_login(F.make_user(role=roles.QA_LEAD))
    page = client.get(reverse("certificates:certificate_detail", args=[cert.pk]))
    assert page.status_code == 200
    assert b'data-integrity="bad"' in page.content
    assert b'data-integrity-code="certificate_mac_mismatch"' in page.content
    web = client.get(reverse("certificates:pdf", args=[cert.pk]))
    assert web.status_code == 409
    assert b'data-integrity="certificate_mac_mismatch"' in web.content
    api = client.get(f"/api/v1/certificates/{cert.number}/pdf/")
    assert api.status_code == 409 and api.json()["code"] == "certificate_mac_mismatch"
    assert "X-Content-SHA256" not in api
    client.logout()
    check = client.post(
        reverse("certificates:verify", args=[cert.number]),
        {"pdf": _upload(forged)},
    )
    assert b'data-hash-match="false"' in check.content
    events = AuditEntry.objects.filter(
        model="certificates.certificate",
        object_pk=str(cert.pk),
        changes__event="integrity_failure",
    )
    assert {e.changes["code"] for e in events} == {"certificate_mac_mismatch"}
    assert not AuditEntry.objects.filter(
        model="certificates.certificate", object_pk=str(cert.pk), changes__event="download"
    ).exists()


def _upload(data: bytes):
    from django.core.files.uploadedfile import SimpleUploadedFile

    return SimpleUploadedFile("c.pdf", data, content_type="application/pdf")
