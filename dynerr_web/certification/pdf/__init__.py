"""The certificate as a PDF (ReportLab), with the content ISO/IEC 17025 §7.8.2.1 asks for.

Everything printed comes from the certificate's frozen ``figures`` and ``decision`` (see
:func:`dynerr_web.certification.services.certificate_prepare`) and the signature block, so
the PDF can be rebuilt from the record. Headings are Russian and English; the text uses
DejaVu Sans (Cyrillic, Greek, superscripts), registered by :mod:`dynerr_web.core.pdf_fonts`
(shared with the devices' QR label sheets). Every page carries
the number and "page N of M"; the error PSD is a vector line plot on log–log axes.

One module per section family (``identity``, ``results``, ``conformity``, ``signing``) beside
the wording (``text``), the page furniture and drawings (``furniture``) and the document
(``document``); the order of printing is :data:`SECTIONS`.
"""

from __future__ import annotations

from dynerr_web.certification.figures import CertificateFigures
from dynerr_web.core.pdf_fonts import FONT, register_fonts

from .conformity import _conformity, statement_risk_text
from .document import _Certificate, _Doc
from .furniture import build_lab_pdf, psd_drawing, qr_drawing
from .identity import _customer, _dates, _item, _method, _test_conditions, _title
from .results import _budget, _deterministic, _psd_figure, _results, _sea_trials
from .signing import _raw_data, _signatures, _time_stamp, _verification
from .text import METHOD_REFERENCE, RULE_TEXT, VERDICT_TEXT, fmt
from .typetests import type_tests_section

__all__ = [
    "FONT",
    "METHOD_REFERENCE",
    "RULE_TEXT",
    "SECTIONS",
    "VERDICT_TEXT",
    "fmt",
    "psd_drawing",
    "qr_drawing",
    "render_certificate_pdf",
    "statement_risk_text",
]


def render_certificate_pdf(
    *,
    number: str,
    figures: CertificateFigures | dict,
    decision: dict,
    signature: dict,
    verify_url: str,
    supersedes: dict | None = None,
) -> bytes:
    """Render the (unsigned) certificate PDF, one function per section (:data:`SECTIONS`).

    Parameters
    ----------
    number : str
        ``DE-YYYY-NNNNNN``.
    figures : CertificateFigures or dict
        The certificate's frozen figures (services.certificate_prepare); a stored dict is
        read with :meth:`CertificateFigures.from_dict`.
    decision : dict
        :meth:`dynerr_web.certification.decision.Decision.to_dict` of the certificate.
    signature : dict
        ``prepared_by``, ``prepared_at``, ``signed_name``, ``signed_at`` (ISO), ``meaning``,
        ``record_sha256``, ``issued_on`` (ISO date), ``function``.
    verify_url : str
        The public verification page of this certificate.
    supersedes : dict, optional
        ``number``, ``revoked_at``, ``reason`` of the certificate this one replaces.

    Returns
    -------
    bytes
    """
    if not isinstance(figures, CertificateFigures):
        figures = CertificateFigures.from_dict(figures)
    register_fonts()
    cert = _Certificate(
        number=number,
        figures=figures,
        decision=decision,
        signature=signature,
        verify_url=verify_url,
        supersedes=supersedes,
    )
    doc = _Doc()
    for section in SECTIONS:
        section(doc, cert)
    dev = figures.device
    return build_lab_pdf(
        doc.story,
        number=number,
        title=f"Certificate {number}",
        subject=f"Dynamic-mode error of {dev.model} #{dev.serial}",
    )


SECTIONS = (
    _title,
    _customer,
    _item,
    _dates,
    _method,
    _test_conditions,
    _results,
    _psd_figure,
    _budget,
    _deterministic,
    _sea_trials,
    _conformity,
    type_tests_section,
    _signatures,
    _time_stamp,
    _raw_data,
    _verification,
)
