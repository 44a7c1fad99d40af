"""The signed type-test report of one device (issue 23): every planned test of its record with
the clause, the result, its U (k = 2) and the verdict, as a PDF signed with the laboratory's
key like a certificate (:func:`dynerr_web.certification.signing.sign_pdf`, PAdES).

The report is issued once (:func:`typetest_report_issue`, a QA lead) from the record as it
stands and kept as a :class:`~.models.TypeTestReport` (append-only, database triggers): its
number ``TT-<record>-<n>``, the content it prints (:func:`report_content`) and that content's
SHA-256, the signed PDF and its SHA-256. A download (:func:`typetest_report_open`) serves the
stored bytes after checking them against their hash and MAC. After a new result the report
is issued again: a new number that names the one it supersedes; issuing when nothing changed
is refused (``report_current``). Issues and downloads are audit events of the record
(``typetest_report``, ``typetest_report_download``). Headings are Russian and English and use
the certificate's fonts, page furniture (number, "page N of M") and tables.
"""

from __future__ import annotations

import datetime as dt
import hashlib
from xml.sax.saxutils import escape

from django.conf import settings
from django.core.exceptions import PermissionDenied, ValidationError
from django.core.files.base import ContentFile
from django.db import transaction
from django.utils import timezone
from django.utils.translation import gettext as _
from reportlab.lib.units import mm

from dynerr_web.core import roles
from dynerr_web.core.audit import audit_context, audit_event
from dynerr_web.core.canonical import sha256_of
from dynerr_web.core.pdf_fonts import register_fonts
from dynerr_web.rawfiles.services import stored_files_guard
from dynerr_web.testing.typetests.models import TypeTestRecord
from dynerr_web.testing.typetests.selectors import ItemRow, record_rows, record_verdict

from . import signing
from .models import TypeTestReport
from .pdf.document import _Doc
from .pdf.furniture import build_lab_pdf
from .pdf.text import RULE_TEXT
from .pdf.typetests import RECORD_VERDICT, STATUS_TEXT, check_cells, test_name

__all__ = [
    "ISSUE_ROLES",
    "render_typetest_report",
    "report_content",
    "report_number",
    "typetest_report_current",
    "typetest_report_issue",
    "typetest_report_open",
]

#: Who issues (signs) a type-test report: as certificates, a QA lead.
ISSUE_ROLES = (roles.QA_LEAD,)


def report_number(record: TypeTestRecord, seq: int = 1) -> str:
    """``TT-<record, 6 digits>-<issue>``."""
    return f"TT-{record.pk:06d}-{seq}"


def report_content(rows: list[ItemRow]) -> list[dict]:
    """What the report prints, per planned test: position, test, preset, rule, lab clause, the
    latest result's id, state, verdict and checks (the hashed content)."""
    out = []
    for r in rows:
        res = r.result
        out.append(
            {
                "position": r.item.position,
                "test": r.item.test,
                "preset": r.item.preset,
                "rule": r.item.rule,
                "lab_clause": r.item.lab_clause,
                "sources": list(r.sources),
                "status": r.status,
                "result_id": res.pk if res else None,
                "verdict": res.verdict if res else "",
                "refusal_code": res.refusal_code if res else "",
                "checks": list(r.checks),
            }
        )
    return out


def _check_rows(row: ItemRow, doc: _Doc) -> list[list[str]]:
    ru, en = test_name(row.item.test)
    head = f"<b>{row.item.position}. {escape(ru)}</b><br/>{escape(en)}"
    clause = "<br/>".join(escape(s) for s in row.sources)
    if not row.checks:
        st_ru, st_en = STATUS_TEXT[row.status]
        why = f"{st_ru} / {st_en}"
        if row.result is not None and row.result.refusal_code:
            why += f" ({escape(row.result.refusal_code)})"
        return [[head, clause, why, "—", "—", "—", "—"]]
    out = []
    for i, c in enumerate(row.checks):
        name, band, value, u, limit, verdict = check_cells(c)
        out.append(
            [
                head if i == 0 else "",
                (clause if i == 0 else "")
                + (f"<br/>{escape(c['source'])}" if i and c.get("source") else ""),
                name + (f"<br/>{band}" if c.get("band") else ""),
                value,
                u,
                limit,
                verdict,
            ]
        )
    return out


def render_typetest_report(
    *,
    record: TypeTestRecord,
    rows: list[ItemRow],
    number: str,
    signature: dict,
    supersedes: str | None = None,
) -> bytes:
    """The unsigned report PDF.

    Parameters
    ----------
    signature : dict
        ``issued_by`` (name), ``issued_at`` (ISO), ``content_sha256``.
    supersedes : str, optional
        The number of the report this one replaces.
    """
    register_fonts()
    doc = _Doc()
    device = record.device
    model = device.device_model
    doc.p("ПРОТОКОЛ ТИПОВЫХ ИСПЫТАНИЙ", doc.h1)
    doc.p("TYPE-TEST REPORT", doc.h1en)
    doc.p(f"№ / No. {escape(number)}", doc.h1en)
    if supersedes:
        doc.p(f"Заменяет протокол / Supersedes report {escape(supersedes)}", doc.h1en)
    doc.heading("Объект испытаний", "Item tested")
    doc.kv(
        [
            ("Модель / Model", escape(f"{model.manufacturer} {model.name}")),
            ("Тип / Type", escape(str(model.device_type))),
            ("Заводской номер / Serial number", escape(device.serial)),
            ("Программа / Plan", escape(record.plan.name)),
            ("Лаборатория / Laboratory", escape(settings.LAB_NAME)),
        ]
    )
    doc.heading("Результаты испытаний", "Results")
    body = []
    for row in rows:
        body += _check_rows(row, doc)
    doc.grid(
        [
            "Испытание / Test",
            "Пункт / Clause",
            "Величина / Quantity",
            "Результат / Result",
            "U (k = 2)",
            "Допуск / Limit",
            "Заключение / Verdict",
        ],
        body,
        widths=[30 * mm, 38 * mm, 24 * mm, 20 * mm, 14 * mm, 17 * mm, 31 * mm],
    )
    rules = sorted({r.item.rule for r in rows})
    doc.p(
        "Правило принятия решения / Decision rule: "
        + "; ".join(f"{RULE_TEXT[r][0]} / {RULE_TEXT[r][1]}" for r in rules if r in RULE_TEXT),
        doc.small,
    )
    doc.heading("Заключение", "Statement")
    ru, en = RECORD_VERDICT[record_verdict(rows)]
    doc.p(f"{ru} / {en}", doc.verdict)
    doc.heading("Подпись", "Signature")
    doc.kv(
        [
            ("Выдал / Issued by", escape(signature.get("issued_by") or "—")),
            ("Дата / Issued at", escape(signature.get("issued_at") or "—")),
            (
                "SHA-256 результатов / of the results",
                f'<font size="6.5">{escape(signature.get("content_sha256") or "")}</font>',
            ),
            (
                "Электронная подпись / Electronic signature",
                "PAdES, ключ лаборатории / the laboratory's key",
            ),
        ]
    )
    return build_lab_pdf(
        doc.story,
        number=number,
        title=f"Type-test report {number}",
        subject=f"Type test of {model} #{device.serial}",
    )


def typetest_report_current(record: TypeTestRecord) -> TypeTestReport | None:
    """The record's latest report (None: never issued)."""
    return TypeTestReport.objects.filter(record=record).order_by("-seq").first()


def typetest_report_issue(
    *, record: TypeTestRecord, user, now: dt.datetime | None = None
) -> TypeTestReport:
    """Render, sign and keep the device's type-test report; audit its issue.

    Raises
    ------
    PermissionDenied
        The user is not a QA lead.
    ValidationError
        ``report_current``: the latest report already prints these results (nothing to
        re-issue).
    """
    if not roles.has_role(user, ISSUE_ROLES):
        raise PermissionDenied(_("Your role does not allow you to issue type-test reports."))
    return _issue(record_id=record.pk, user=user, now=now)


@transaction.atomic
def _issue(*, record_id: int, user, now: dt.datetime | None) -> TypeTestReport:
    # the record's row lock queues two leads issuing at once (one number each)
    record = (
        TypeTestRecord.objects.select_for_update()
        .select_related("device__device_model__device_type", "plan")
        .get(pk=record_id)
    )
    rows = record_rows(record)
    content = report_content(rows)
    content_sha = sha256_of(content)
    latest = typetest_report_current(record)
    if latest is not None and latest.content_sha256 == content_sha:
        raise ValidationError(
            _("Report %(n)s already states these results: there is nothing to re-issue.")
            % {"n": latest.number},
            code="report_current",
        )
    seq = (latest.seq if latest else 0) + 1
    number = report_number(record, seq)
    when = (now or timezone.now()).astimezone(dt.UTC)
    name = user.get_full_name() or user.get_username()
    unsigned = render_typetest_report(
        record=record,
        rows=rows,
        number=number,
        signature={
            "issued_by": name,
            "issued_at": when.isoformat(timespec="seconds"),
            "content_sha256": content_sha,
        },
        supersedes=latest.number if latest else None,
    )
    signed = signing.sign_pdf(
        unsigned, reason=f"Type-test report {number}", name=name, location=settings.LAB_NAME
    )
    digest = hashlib.sha256(signed).hexdigest()
    report = TypeTestReport(
        record=record,
        seq=seq,
        number=number,
        issued_at=when,
        issued_by=user,
        issued_by_name=name,
        supersedes=latest,
        verdict=record_verdict(rows),
        content=content,
        content_sha256=content_sha,
        pdf_sha256=digest,
        signing_cert_sha256=signing.lab_certificate_sha256(),
    )
    with stored_files_guard() as created, audit_context(actor=user):
        report.pdf.save(f"{number}.pdf", ContentFile(signed), save=False)
        created.append(report.pdf.name)
        report.full_clean(exclude=["content_mac"])
        report.save()
        audit_event(
            record,
            "typetest_report",
            actor=user,
            number=number,
            sha256=digest,
            content_sha256=content_sha,
            supersedes=latest.number if latest else None,
        )
    return report


def typetest_report_open(*, report: TypeTestReport, user) -> bytes:
    """The stored PDF's bytes, checked against their SHA-256 and the row's MAC; the download
    is audited on the record.

    Raises
    ------
    ValidationError
        ``typetest_report_mismatch``: the stored file or row was changed (nothing is served;
        the failure is audited).
    """
    with report.pdf.open("rb") as fh:
        data = fh.read()
    digest = hashlib.sha256(data).hexdigest()
    if digest != report.pdf_sha256 or not report.mac_ok():
        audit_event(
            report.record,
            "integrity_failure",
            actor=user if getattr(user, "pk", None) else None,
            code="typetest_report_mismatch",
            number=report.number,
            expected=report.pdf_sha256,
            actual=digest,
        )
        raise ValidationError(
            _("Report %(n)s does not match what was issued: it cannot be trusted.")
            % {"n": report.number},
            code="typetest_report_mismatch",
        )
    audit_event(
        report.record,
        "typetest_report_download",
        actor=user if getattr(user, "pk", None) else None,
        number=report.number,
        sha256=digest,
    )
    return data
