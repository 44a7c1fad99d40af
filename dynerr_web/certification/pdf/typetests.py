"""Section: the device's type tests (issue 23 item 3), one block per planned test.

Each block prints the test (Russian and English), the clause and edition it was judged by
(the lab's own clause first when it set one), the result's identity (its id, date and the
SHA-256 of its raw files), and a table of its checks: the quantity in its rate band, the
value, U (k = 2), the limit and the verdict. Everything comes from the frozen
``figures.type_tests``; a certificate without it prints nothing here.
"""

from __future__ import annotations

from xml.sax.saxutils import escape

from django.utils import translation
from reportlab.lib.units import mm

from dynerr_web.certification.figures import TypeTestCheck, TypeTestFigures
from dynerr_web.testing.typetests.kinds import TestKind

from .document import _Certificate, _Doc
from .text import RULE_TEXT, VERDICT_TEXT, fmt

__all__ = [
    "RECORD_VERDICT",
    "STATUS_TEXT",
    "check_cells",
    "test_name",
    "type_tests_section",
    "verdict_text",
]

STATUS_TEXT = {
    "missing": ("не проведено", "not made"),
    "passed": ("проведено", "made"),
    "failed": ("проведено", "made"),
    "refused": ("запись отклонена испытанием", "record refused by the test"),
}
RECORD_VERDICT = {
    "pass": ("Все запланированные испытания пройдены", "Every planned test passed"),
    "fail": ("Запланированное испытание не пройдено", "A planned test failed"),
    "refused": ("Запись отклонена испытанием", "A record was refused by its test"),
    "incomplete": ("Испытания не завершены", "The type test is incomplete"),
}
CHECK_HEADER = [
    "Величина / Quantity",
    "Диапазон скоростей / Rate band",
    "Результат / Result",
    "U (k = 2)",
    "Допуск / Limit",
    "Заключение / Verdict",
]
CHECK_WIDTHS = [38 * mm, 24 * mm, 26 * mm, 18 * mm, 22 * mm, 46 * mm]


def test_name(test: str) -> tuple[str, str]:
    """The test's name in Russian and English (:class:`TestKind` labels)."""
    try:
        label = TestKind(test).label
    except ValueError:
        return test, test
    with translation.override("ru"):
        ru = str(label)
    with translation.override("en"):
        en = str(label)
    return ru, en


def verdict_text(v: str) -> str:
    if not v:
        return "—"
    if v == "not tested":
        return "не проверялось / not tested"
    ru, en = VERDICT_TEXT.get(v, (v, v))
    return f"{ru} / {en}"


def check_cells(c: dict | TypeTestCheck) -> list[str]:
    """Quantity, rate band, value with unit, U, limit, verdict of one check (escaped)."""
    get = c.get if isinstance(c, dict) else (lambda k, d=None: getattr(c, k, d))
    limit = "—"
    if get("limit") is not None:
        limit = f"{'≥' if get('sense') == 'min' else '≤'} {fmt(get('limit'), 4)}"
    return [
        escape(str(get("name", ""))),
        escape(str(get("band") or "—")),
        f"{fmt(get('value'), 4)} {escape(str(get('unit') or ''))}",
        fmt(get("U"), 2) if get("U") else "—",
        limit,
        verdict_text(str(get("verdict") or "")),
    ]


def _identity(t: TypeTestFigures) -> str:
    if t.result_id is None:
        ru, en = STATUS_TEXT.get(t.status, (t.status, t.status))
        return f"{ru} / {en}"
    files = "; ".join(f"{escape(r.name)}: SHA-256 {r.sha256}" for r in t.raw_files) or "—"
    return (
        f"№ {t.result_id}, {escape(t.made_on or '—')}; "
        f"анализ / analysis {escape(t.analysis_version or '—')}<br/>"
        f'<font size="6.5">{files}</font>'
    )


def type_tests_section(doc: _Doc, c: _Certificate) -> None:
    """The device's type tests: the record's verdict, then one block per planned test."""
    tt = c.figures.type_tests
    if tt is None:
        return
    doc.heading("Типовые испытания", "Type tests")
    ru, en = RECORD_VERDICT.get(tt.verdict, (tt.verdict, tt.verdict))
    doc.kv(
        [
            ("Программа / Plan", escape(f"{tt.plan} (№ {tt.record_id})")),
            ("Итог / Outcome", escape(f"{ru} / {en}")),
        ]
    )
    for t in tt.tests:
        name_ru, name_en = test_name(t.test)
        doc.p(f"<b>{t.position}. {escape(name_ru)} / {escape(name_en)}</b>", doc.body)
        clause = t.clause_text
        rule_ru, rule_en = RULE_TEXT.get(t.rule, (t.rule, t.rule))
        rows = [
            ("Пункт, редакция / Clause, edition", escape(clause)),
        ]
        if t.lab_clause:
            rows.append(("Пункт лаборатории / Lab clause", escape(t.lab_clause)))
        rows += [
            ("Правило / Rule", escape(f"{rule_ru} / {rule_en}")),
            ("Результат / Result", _identity(t)),
            ("Заключение / Verdict", verdict_text(t.verdict)),
        ]
        doc.kv(rows)
        if t.checks:
            doc.grid(CHECK_HEADER, [check_cells(ch) for ch in t.checks], widths=CHECK_WIDTHS)
