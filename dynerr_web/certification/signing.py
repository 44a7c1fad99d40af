"""The lab's signing key and PAdES signatures of certificate PDFs (pyHanko).

The key is a PKCS#12 file at ``settings.CERT_SIGNING_P12`` protected by
``settings.CERT_SIGNING_P12_PASSWORD``. For the demo, :func:`ensure_signing_key` (``manage.py
make_signing_key``) makes a self-signed RSA-2048 key and certificate; a lab replaces it with one
issued by its CA. Verification trusts the certificate inside that PKCS#12 file: the PDF must be
signed by the lab's own key, not just by anyone.

Signatures are PAdES (``/ETSI.CAdES.detached``, SHA-256). Without a time-stamping authority
they are baseline B-B: the signing time is the signer's claim. With ``settings.CERT_TSA_URL``
(and optional ``CERT_TSA_USERNAME``/``CERT_TSA_PASSWORD`` for HTTP basic authentication) the
signature carries an RFC 3161 time-stamp token of that authority (B-T, ETSI EN 319 142-1
§6.3), and the chain's certificates and revocation information are embedded in the document
security store where they can be collected (B-LT); when they cannot, the signature stays B-T.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import datetime as dt
import functools
import hashlib
import io
import logging
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from django.conf import settings
from django.core.exceptions import ImproperlyConfigured

__all__ = [
    "Attachment",
    "SignatureCheck",
    "attachments_of",
    "ensure_signing_key",
    "lab_certificate_der",
    "lab_certificate_sha256",
    "sign_pdf",
    "signature_level_planned",
    "verify_pdf",
]

log = logging.getLogger(__name__)
_FIELD = "LabSignature"

# pyHanko imports cryptography's DSA module, which warns that DSA is deprecated; we never use
# DSA, so load pyHanko once with that warning silenced.
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import pyhanko.sign.signers
    import pyhanko.sign.validation  # noqa: F401


def _sync(fn, /, *args, **kwargs):
    """Call ``fn`` here, or in a worker thread when this thread runs an event loop.

    pyHanko's synchronous API calls ``asyncio.run``, which refuses to run inside a running
    loop (an ASGI server, or a test driving Playwright's sync API).
    """
    try:
        asyncio.get_running_loop()
    except RuntimeError:
        return fn(*args, **kwargs)
    with concurrent.futures.ThreadPoolExecutor(max_workers=1) as pool:
        return pool.submit(fn, *args, **kwargs).result()


def _p12_path() -> Path:
    return Path(settings.CERT_SIGNING_P12)


def _password() -> bytes:
    return (settings.CERT_SIGNING_P12_PASSWORD or "").encode()


def ensure_signing_key(
    *,
    path: str | os.PathLike | None = None,
    password: str | None = None,
    common_name: str | None = None,
    force: bool = False,
    valid_days: int = 3650,
) -> bool:
    """Make a self-signed signing key and certificate in PKCS#12 form if there is none.

    Parameters
    ----------
    path : path, optional
        Where to write; default ``settings.CERT_SIGNING_P12``.
    password : str, optional
        PKCS#12 password; default ``settings.CERT_SIGNING_P12_PASSWORD`` (must not be empty).
    common_name : str, optional
        Certificate subject CN; default ``settings.LAB_NAME``.
    force : bool
        Replace an existing file.
    valid_days : int
        Validity of the certificate, days.

    Returns
    -------
    bool
        True when a key was written, False when one existed already.
    """
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import rsa
    from cryptography.hazmat.primitives.serialization import pkcs12
    from cryptography.x509.oid import NameOID

    target = Path(path) if path is not None else _p12_path()
    pw = password if password is not None else settings.CERT_SIGNING_P12_PASSWORD or ""
    if not pw:
        raise ImproperlyConfigured("CERT_SIGNING_P12_PASSWORD must be set to protect the key")
    if target.exists() and not force:
        return False
    key = rsa.generate_private_key(public_exponent=65537, key_size=2048)
    subject = x509.Name(
        [
            x509.NameAttribute(NameOID.COMMON_NAME, (common_name or settings.LAB_NAME)[:64]),
            x509.NameAttribute(NameOID.ORGANIZATION_NAME, settings.LAB_NAME[:64]),
        ]
    )
    now = dt.datetime.now(dt.UTC)
    cert = (
        x509.CertificateBuilder()
        .subject_name(subject)
        .issuer_name(subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(now + dt.timedelta(days=valid_days))
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(
            x509.KeyUsage(
                digital_signature=True,
                content_commitment=True,
                key_encipherment=False,
                data_encipherment=False,
                key_agreement=False,
                key_cert_sign=False,
                crl_sign=False,
                encipher_only=False,
                decipher_only=False,
            ),
            critical=True,
        )
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
        .sign(key, hashes.SHA256())
    )
    blob = pkcs12.serialize_key_and_certificates(
        b"dynerr-lab", key, cert, None, serialization.BestAvailableEncryption(pw.encode())
    )
    target.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    tmp = target.with_suffix(target.suffix + ".tmp")
    tmp.unlink(missing_ok=True)
    # Created 0600 before any byte is written (a chmod afterwards leaves a moment when the
    # umask's 0644 shows the key to everyone); O_EXCL never writes through a planted link.
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o600)
    with os.fdopen(fd, "wb") as fh:
        fh.write(blob)
    os.replace(tmp, target)
    log.info("wrote a self-signed signing key to %s", target)
    return True


def _load():
    """(cryptography key, cryptography cert) from the PKCS#12 file (parsed once per content:
    a replaced file is read again, the same bytes are not parsed twice)."""
    path = _p12_path()
    try:
        blob = path.read_bytes()
    except OSError as exc:
        raise ImproperlyConfigured(
            f"the signing key {path} cannot be read ({exc}); run `manage.py make_signing_key` "
            "or set CERT_SIGNING_P12"
        ) from exc
    return _parse_p12(str(path), blob, _password())


@functools.lru_cache(maxsize=4)
def _parse_p12(path: str, blob: bytes, password: bytes):
    # PKCS#12's key derivation takes ~0.1 s: once per (file, content, password)
    from cryptography.hazmat.primitives.serialization import pkcs12

    try:
        key, cert, _extra = pkcs12.load_key_and_certificates(blob, password)
    except ValueError as exc:
        raise ImproperlyConfigured(
            f"{path}: not a PKCS#12 file or wrong CERT_SIGNING_P12_PASSWORD ({exc})"
        ) from exc
    if key is None or cert is None:
        raise ImproperlyConfigured(f"{path}: the PKCS#12 file holds no key and certificate")
    return key, cert


def lab_certificate_der() -> bytes:
    """DER of the lab's signing certificate (the trust root of verification)."""
    from cryptography.hazmat.primitives import serialization

    return _load()[1].public_bytes(serialization.Encoding.DER)


def lab_certificate_sha256() -> str:
    return hashlib.sha256(lab_certificate_der()).hexdigest()


def _signer():
    return _signer_of(*_load())


@functools.lru_cache(maxsize=4)
def _signer_of(key, cert):
    """pyHanko's signer of one key and certificate (built once per loaded key)."""
    from asn1crypto import keys as akeys
    from asn1crypto import x509 as ax509
    from cryptography.hazmat.primitives import serialization
    from pyhanko.sign import signers

    der_key = key.private_bytes(
        serialization.Encoding.DER, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
    )
    return signers.SimpleSigner(
        signing_cert=ax509.Certificate.load(cert.public_bytes(serialization.Encoding.DER)),
        signing_key=akeys.PrivateKeyInfo.load(der_key),
        # pyhanko's Signer takes None (an empty store); SimpleSigner's annotation omits it
        cert_registry=None,  # type: ignore[arg-type]
    )


def signature_level_planned() -> str:
    """``"B-T"`` when a time-stamping authority is configured (``CERT_TSA_URL``), else ``"B-B"``.

    What the certificate text says before signing; :func:`verify_pdf` reports what the
    signed file actually carries (``B-B``, ``B-T`` or ``B-LT``).
    """
    return "B-T" if settings.CERT_TSA_URL else "B-B"


def _timestamper():
    """pyHanko's RFC 3161 client for ``settings.CERT_TSA_URL``, or None."""
    from pyhanko.sign.timestamps import HTTPTimeStamper

    url = settings.CERT_TSA_URL
    if not url:
        return None
    user = settings.CERT_TSA_USERNAME
    auth = (user, settings.CERT_TSA_PASSWORD or "") if user else None
    return HTTPTimeStamper(url, timeout=20, auth=auth)


def _tsa_roots() -> list:
    """asn1crypto certificates of ``settings.CERT_TSA_TRUST_ROOTS`` (a PEM file), or []."""
    from asn1crypto import pem
    from asn1crypto import x509 as ax509

    path = settings.CERT_TSA_TRUST_ROOTS
    if not path:
        return []
    try:
        blob = Path(path).read_bytes()
    except OSError as exc:
        raise ImproperlyConfigured(f"CERT_TSA_TRUST_ROOTS={path!r} cannot be read ({exc})") from exc
    if not pem.detect(blob):
        return [ax509.Certificate.load(blob)]
    return [ax509.Certificate.load(der) for _t, _h, der in pem.unarmor(blob, multiple=True)]


def _ts_validation_context():
    """Trust for time-stamp tokens: CERT_TSA_TRUST_ROOTS, else the system's trust store."""
    from pyhanko_certvalidator import ValidationContext

    roots = _tsa_roots()
    if roots:
        return ValidationContext(trust_roots=roots, allow_fetching=False)
    return ValidationContext(allow_fetching=False)


@dataclass(frozen=True)
class Attachment:
    """A file embedded in the PDF before it is signed (one signature covers both), registered
    as a PDF 2.0 / PDF/A-3 associated file of the document (``/AF``)."""

    name: str
    data: bytes
    mime_type: str
    description: str = ""
    #: ``/AFRelationship``: ``Alternative`` (the same content in another form), ``Data``, …
    relationship: str = "Alternative"


def _embed(writer, attachment: Attachment) -> None:
    from pyhanko.pdf_utils import embed, generic

    stream = embed.EmbeddedFileObject.from_file_data(
        writer,
        data=attachment.data,
        mime_type=attachment.mime_type,
        params=embed.EmbeddedFileParams(embed_size=True, embed_checksum=True),
    )
    embed.embed_file(
        writer,
        embed.FileSpec(
            file_spec_string=attachment.name,
            file_name=attachment.name,
            embedded_data=stream,
            description=attachment.description or None,
            af_relationship=generic.NameObject(f"/{attachment.relationship}"),
        ),
    )


def attachments_of(data: bytes) -> dict[str, bytes]:
    """The files embedded in a PDF, by name (the first of each name)."""
    from pypdf import PdfReader

    reader = PdfReader(io.BytesIO(data))
    return {name: contents[0] for name, contents in reader.attachments.items() if contents}


def sign_pdf(
    data: bytes,
    *,
    reason: str,
    location: str = "",
    name: str = "",
    attachments: tuple[Attachment, ...] = (),
) -> bytes:
    """Sign a PDF with the lab's key (PAdES, SHA-256), as an incremental update.

    B-B without ``settings.CERT_TSA_URL``; with it, B-T (the authority's RFC 3161 token over
    the signature value), and B-LT when the validation information of the signer's chain can
    be collected (certificates and, where the chain publishes them, CRLs/OCSP responses).
    A TSA that does not answer makes signing fail: a certificate is never issued with a
    weaker signature than the laboratory configured.

    Parameters
    ----------
    data : bytes
        The unsigned PDF.
    reason : str
        ``/Reason`` of the signature (e.g. the certificate number and "approved").
    location, name : str
        ``/Location`` and ``/Name``.
    attachments : tuple of Attachment
        Files embedded in the same revision as the signature (e.g. the certificate's DCC),
        so the signature's byte range covers them.

    Returns
    -------
    bytes
        The signed PDF.
    """
    from pyhanko.pdf_utils.incremental_writer import IncrementalPdfFileWriter
    from pyhanko.sign import signers
    from pyhanko.sign.fields import SigSeedSubFilter
    from pyhanko_certvalidator import ValidationContext

    timestamper = _timestamper()
    signer = _signer()

    def _meta(ltv: bool):
        extra: dict[str, Any] = {}
        if ltv:
            vc = ValidationContext(
                trust_roots=[signer.signing_cert, *_tsa_roots()],
                allow_fetching=True,
                revocation_mode="soft-fail",
            )
            extra = {"embed_validation_info": True, "validation_context": vc}
        return signers.PdfSignatureMetadata(
            field_name=_FIELD,
            md_algorithm="sha256",
            subfilter=SigSeedSubFilter.PADES,
            reason=reason,
            location=location or None,
            name=name or None,
            **extra,
        )

    def _run(ltv: bool) -> bytes:
        out = io.BytesIO()
        writer = IncrementalPdfFileWriter(io.BytesIO(data))
        for attachment in attachments:
            _embed(writer, attachment)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            signers.sign_pdf(writer, _meta(ltv), signer=signer, timestamper=timestamper, output=out)
        return out.getvalue()

    if timestamper is None:
        return _sync(_run, False)
    try:
        return _sync(_run, True)
    except Exception as exc:  # the chain's validation information cannot be collected
        from pyhanko.sign.timestamps import TimestampRequestError

        if isinstance(exc, TimestampRequestError):
            raise ImproperlyConfigured(
                f"the time-stamping authority {settings.CERT_TSA_URL} did not answer ({exc})"
            ) from exc
        log.info("B-LT not possible (%s: %s); signing B-T", type(exc).__name__, exc)
    try:
        return _sync(_run, False)
    except Exception as exc:
        raise ImproperlyConfigured(
            f"the time-stamping authority {settings.CERT_TSA_URL} did not answer "
            f"({type(exc).__name__}: {exc})"
        ) from exc


@dataclass(frozen=True)
class SignatureCheck:
    """What the validation of a PDF's signature found.

    Attributes
    ----------
    present : bool
        The PDF has an embedded signature.
    intact : bool
        The signed bytes are unchanged (the digest matches).
    valid : bool
        The cryptographic signature is sound.
    trusted : bool
        The signer's certificate chains to the lab's certificate.
    covers_whole_file : bool
        Nothing was appended or changed after signing.
    ok : bool
        All of the above.
    signer : str
        Signer certificate subject.
    signing_time : str
        Claimed signing time (ISO 8601), or "".
    message : str
        One sentence: what is wrong, or that the signature holds (English, no internals).
    level : str
        PAdES baseline level the file carries: ``B-B`` (no time-stamp), ``B-T`` (an RFC 3161
        signature time-stamp), ``B-LT`` (B-T plus revocation information in the document
        security store).
    timestamp : str
        Time of the RFC 3161 token (ISO 8601), or "" without one.
    timestamp_authority : str
        Subject of the time-stamping authority's certificate, or "".
    timestamp_ok : bool
        The token is intact and its signature valid (it matches this signature).
    timestamp_trusted : bool
        The authority's certificate chains to ``CERT_TSA_TRUST_ROOTS`` (or the system store).
    code : str
        What was found, for wording in the reader's language: ``not_pdf``, ``unsigned``,
        ``unverifiable``, ``changed``, ``invalid``, ``untrusted``, ``appended``, ``holds``.
    detail : str
        The technical reason (an exception's type and text) for the log; never shown to the
        public.
    """

    present: bool
    intact: bool
    valid: bool
    trusted: bool
    covers_whole_file: bool
    ok: bool
    signer: str
    signing_time: str
    message: str
    code: str = ""
    detail: str = ""
    level: str = "B-B"
    timestamp: str = ""
    timestamp_authority: str = ""
    timestamp_ok: bool = False
    timestamp_trusted: bool = False


def verify_pdf(data: bytes) -> SignatureCheck:
    """Validate the PAdES signature of ``data`` against the lab's certificate as trust root.

    Returns a :class:`SignatureCheck` for any input; a file that is not a PDF, or has no
    signature, comes back with ``present=False`` and the reason in ``message``.
    """
    from asn1crypto import x509 as ax509
    from pyhanko.pdf_utils.reader import PdfFileReader
    from pyhanko.sign.validation import validate_pdf_signature
    from pyhanko_certvalidator import ValidationContext

    def _no(msg: str, code: str, detail: str = "") -> SignatureCheck:
        return SignatureCheck(
            present=False,
            intact=False,
            valid=False,
            trusted=False,
            covers_whole_file=False,
            ok=False,
            signer="",
            signing_time="",
            message=msg,
            code=code,
            detail=detail,
        )

    def _damaged(exc: Exception) -> SignatureCheck:
        log.info("signature cannot be validated: %s: %s", type(exc).__name__, exc)
        return SignatureCheck(
            present=True,
            intact=False,
            valid=False,
            trusted=False,
            covers_whole_file=False,
            ok=False,
            signer="",
            signing_time="",
            message="the signature is damaged and cannot be validated",
            code="unverifiable",
            detail=f"{type(exc).__name__}: {exc}",
        )

    try:
        reader = PdfFileReader(io.BytesIO(data), strict=False)
        reader.root  # noqa: B018 — reading the catalogue is what tells a PDF from anything else
    except Exception as exc:  # pyHanko raises many types for a damaged file
        return _no("the file cannot be read as a PDF", "not_pdf", f"{type(exc).__name__}: {exc}")
    try:
        sigs = reader.embedded_signatures
    except Exception as exc:  # a damaged signature dictionary (its CMS blob, its fields)
        return _damaged(exc)
    if not sigs:
        return _no("the PDF carries no signature", "unsigned")
    root = ax509.Certificate.load(lab_certificate_der())
    vc = ValidationContext(trust_roots=[root], allow_fetching=False)
    try:

        def _run():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return validate_pdf_signature(
                    sigs[0], vc, ts_validation_context=_ts_validation_context()
                )

        st = _sync(_run)
        from pyhanko.sign.diff_analysis import ModificationLevel
        from pyhanko.sign.validation.status import SignatureCoverageLevel

        # B-LT adds the document security store (certificates, CRLs, OCSP) in a revision
        # after the signature; pyHanko's difference analysis tells that from other edits.
        whole = st.coverage == SignatureCoverageLevel.ENTIRE_FILE or (
            st.coverage == SignatureCoverageLevel.ENTIRE_REVISION
            and st.modification_level == ModificationLevel.LTA_UPDATES
        )
        subject = st.signing_cert.subject.human_friendly if st.signing_cert is not None else ""
        when = st.signer_reported_dt.isoformat() if st.signer_reported_dt else ""
        stamp = _timestamp_fields(st.timestamp_validity, reader)
    except Exception as exc:  # a damaged signature raises anything (AttributeError…)
        return _damaged(exc)
    ok = bool(st.intact and st.valid and st.trusted and whole)
    if not st.intact:
        msg, code = "the signed content was changed after signing", "changed"
    elif not st.valid:
        msg, code = "the signature is not cryptographically valid", "invalid"
    elif not st.trusted:
        msg, code = "the PDF was not signed with the laboratory's key", "untrusted"
    elif not whole:
        msg, code = "content was added to the PDF after it was signed", "appended"
    else:
        msg = "the signature holds: signed with the laboratory's key, unchanged since"
        code = "holds"
    return SignatureCheck(
        present=True,
        intact=bool(st.intact),
        valid=bool(st.valid),
        trusted=bool(st.trusted),
        covers_whole_file=whole,
        ok=ok,
        signer=subject,
        signing_time=when,
        message=msg,
        code=code,
        **stamp,
    )


def _timestamp_fields(ts, reader) -> dict:
    """The ``level`` and ``timestamp*`` fields of :class:`SignatureCheck`."""
    if ts is None:
        return {"level": "B-B"}
    from pyhanko.sign.validation.dss import DocumentSecurityStore, NoDSSFoundError

    try:
        dss = DocumentSecurityStore.read_dss(reader)
        revocation = bool(dss.ocsps or dss.crls)
    except NoDSSFoundError:
        revocation = False
    tsa = ts.signing_cert.subject.human_friendly if ts.signing_cert is not None else ""
    return {
        "level": "B-LT" if revocation else "B-T",
        "timestamp": ts.timestamp.isoformat() if ts.timestamp else "",
        "timestamp_authority": tsa,
        "timestamp_ok": bool(ts.intact and ts.valid),
        "timestamp_trusted": bool(ts.trusted),
    }
