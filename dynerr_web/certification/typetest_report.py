"""The signed type-test report of one device (issue 23): every planned test of its record with
the clause, the result, its U (k = 2) and the verdict, as a PDF signed with the laboratory's
key like a certificate (:func:`dynerr_web.certification.signing.sign_pdf`, PAdES).

The report is made from the record as it stands when it is downloaded: it names the SHA-256 of
the canonical JSON of the results it prints (:func:`report_content`), and each download is an
audit event of the record (``typetest_report``) holding that hash and the report's number, so
the report can be matched to the record it was made from. Headings are Russian and English
and use the certificate's fonts, page furniture (number, "page N of M") and tables.
"""

from __future__ import annotations

import datetime as dt
import hashlib
from xml.sax.saxutils import escape

from django.conf import settings
from django.db import transaction
from django.utils import timezone, translation
from reportlab.lib.units import mm

from dynerr_web.core.audit import audit_event
from dynerr_web.core.canonical import sha256_of
from dynerr_web.core.pdf_fonts import register_fonts
from dynerr_web.testing.typetests.kinds import TestKind
from dynerr_web.testing.typetests.models import TypeTestRecord
from dynerr_web.testing.typetests.selectors import ItemRow, record_rows, record_verdict

from . import signing
from .pdf.document import _Doc
from .pdf.furniture import build_lab_pdf
from .pdf.text import RULE_TEXT, VERDICT_TEXT, fmt

__all__ = ["TypeTestReport", "render_typetest_report", "report_content", "typetest_report_issue"]

_STATUS_TEXT = {
    "missing": ("не проведено", "not made"),
    "passed": ("проведено", "made"),
    "failed": ("проведено", "made"),
    "refused": ("запись отклонена испытанием", "record refused by the test"),
}
_RECORD_VERDICT = {
    "pass": ("Все запланированные испытания пройдены", "Every planned test passed"),
    "fail": ("Запланированное испытание не пройдено", "A planned test failed"),
    "refused": ("Запись отклонена испытанием", "A record was refused by its test"),
    "incomplete": ("Испытания не завершены", "The type test is incomplete"),
}


def report_number(record: TypeTestRecord) -> str:
    return f"TT-{record.pk:06d}"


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


def _test_name(test: str) -> tuple[str, str]:
    label = TestKind(test).label
    with translation.override("ru"):
        ru = str(label)
    with translation.override("en"):
        en = str(label)
    return ru, en


def _verdict_text(v: str) -> str:
    if not v:
        return "—"
    if v == "not tested":
        return "не проверялось / not tested"
    ru, en = VERDICT_TEXT.get(v, (v, v))
    return f"{ru} / {en}"


def _check_rows(row: ItemRow, doc: _Doc) -> list[list[str]]:
    ru, en = _test_name(row.item.test)
    head = f"<b>{row.item.position}. {escape(ru)}</b><br/>{escape(en)}"
    clause = "<br/>".join(escape(s) for s in row.sources)
    if not row.checks:
        st_ru, st_en = _STATUS_TEXT[row.status]
        why = f"{st_ru} / {st_en}"
        if row.result is not None and row.result.refusal_code:
            why += f" ({escape(row.result.refusal_code)})"
        return [[head, clause, why, "—", "—", "—", "—"]]
    out = []
    for i, c in enumerate(row.checks):
        limit = "—"
        if c.get("limit") is not None:
            limit = f"{'≥' if c.get('sense') == 'min' else '≤'} {fmt(c['limit'], 4)}"
        out.append(
            [
                head if i == 0 else "",
                (clause if i == 0 else "")
                + (f"<br/>{escape(c['source'])}" if i and c.get("source") else ""),
                escape(str(c.get("name", ""))),
                f"{fmt(c.get('value'), 4)} {escape(str(c.get('unit') or ''))}",
                fmt(c.get("U"), 2) if c.get("U") else "—",
                limit,
                _verdict_text(str(c.get("verdict") or "")),
            ]
        )
    return out


def render_typetest_report(
    *, record: TypeTestRecord, rows: list[ItemRow], number: str, signature: dict
) -> bytes:
    """The unsigned report PDF.

    Parameters
    ----------
    signature : dict
        ``issued_by`` (name), ``issued_at`` (ISO), ``content_sha256``.
    """
    register_fonts()
    doc = _Doc()
    device = record.device
    model = device.device_model
    doc.p("ПРОТОКОЛ ТИПОВЫХ ИСПЫТАНИЙ", doc.h1)
    doc.p("TYPE-TEST REPORT", doc.h1en)
    doc.p(f"№ / No. {escape(number)}", doc.h1en)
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
    ru, en = _RECORD_VERDICT[record_verdict(rows)]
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


class TypeTestReport:
    """A signed report: ``number``, ``pdf`` (bytes), ``sha256`` of the PDF, ``content_sha256``."""

    def __init__(self, *, number: str, pdf: bytes, sha256: str, content_sha256: str):
        self.number = number
        self.pdf = pdf
        self.sha256 = sha256
        self.content_sha256 = content_sha256


@transaction.atomic
def typetest_report_issue(
    *, record: TypeTestRecord, user, now: dt.datetime | None = None
) -> TypeTestReport:
    """Render and sign the device's type-test report, and audit its issue.

    The audit event ``typetest_report`` of the record holds the report's number, the SHA-256
    of the signed PDF and of the content printed (:func:`report_content`).
    """
    rows = record_rows(record)
    content_sha = sha256_of(report_content(rows))
    number = report_number(record)
    when = (now or timezone.now()).astimezone(dt.UTC)
    name = (user.get_full_name() or user.get_username()) if getattr(user, "pk", None) else ""
    unsigned = render_typetest_report(
        record=record,
        rows=rows,
        number=number,
        signature={
            "issued_by": name,
            "issued_at": when.isoformat(timespec="seconds"),
            "content_sha256": content_sha,
        },
    )
    signed = signing.sign_pdf(
        unsigned, reason=f"Type-test report {number}", name=name, location=settings.LAB_NAME
    )
    digest = hashlib.sha256(signed).hexdigest()
    audit_event(
        record,
        "typetest_report",
        actor=user if getattr(user, "pk", None) else None,
        number=number,
        sha256=digest,
        content_sha256=content_sha,
    )
    return TypeTestReport(number=number, pdf=signed, sha256=digest, content_sha256=content_sha)
