"""The certificate PDF holds what ISO/IEC 17025 §7.8.2.1 asks for, read back with pypdf."""

import io
import re

import pytest
from pypdf import PdfReader

from dynerr_web.certification.models import DecisionRule
from dynerr_web.certification.pdf import fmt

from .factories import make_issued

pytestmark = pytest.mark.django_db


def _pdf(cert):
    with cert.pdf.open("rb") as fh:
        return PdfReader(io.BytesIO(fh.read()))


def _pages(cert) -> list[str]:
    return [p.extract_text() for p in _pdf(cert).pages]


def test_the_pdf_holds_number_serial_sigma_and_verdict():
    cert = make_issued(sigma_limit_deg=1.0)
    text = "\n".join(_pages(cert))
    sigma = cert.run.result.sigma_deg
    assert cert.number in text
    assert cert.run.device.serial in text
    # σ to three significant figures, as printed (e.g. "σ = 0.256°").
    assert f"σ = {fmt(sigma)}°" in text
    assert f"{sigma:#.3g}".rstrip(".") in text
    assert cert.verdict == "pass"
    assert "Verdict: Соответствует / Pass" in text


def test_a_failing_device_reads_fail():
    cert = make_issued(sigma_limit_deg=0.1)  # σ ≈ 0.26° > 0.1°
    assert cert.verdict == "fail"
    assert "Verdict: Не соответствует / Fail" in "\n".join(_pages(cert))


def test_every_page_carries_the_number_and_page_n_of_m_and_the_item_only_statement():
    pages = _pages(make_issued(decision_rule=DecisionRule.GUARDED))
    m = len(pages)
    assert m >= 2
    for i, text in enumerate(pages, start=1):
        assert f"page {i} of {m}" in text and f"страница {i} из {m}" in text
        assert re.search(r"DE-\d{4}-\d{6}", text)
        assert "The results relate only to the item tested" in text


def test_it_has_russian_and_english_headings_method_conditions_and_signature(lead):
    cert = make_issued(lead=lead, decision_rule=DecisionRule.NON_BINARY)
    text = "\n".join(_pages(cert))
    for heading in (
        "Объект испытаний / Item tested",
        "Метод / Method",
        "Условия испытаний / Test conditions",
        "Результаты / Results",
        "Заключение о соответствии / Statement of conformity",
        "Подписи / Signatures",
        "Исходные данные / Raw data",
    ):
        assert heading in text, heading
    assert "Gryazin" in text and "formulas 1 and 2" in text
    assert cert.run.bench.code in text and cert.run.profile.name in text
    assert "Lev Lead" in text and "approved" in text
    assert "non-binary rule" in text
    assert cert.figures["lab"]["name"] in text and cert.figures["lab"]["address"] in text
    assert "https://lab.example/verify/" + cert.number + "/" in text
    flat = re.sub(r"\s+", "", text)
    assert cert.run.raw_files.get().sha256 in flat
    assert cert.record_sha256 in flat


def test_the_psd_and_the_qr_code_are_vector_graphics():
    reader = _pdf(make_issued())
    for page in reader.pages:
        xobjects = (page.get("/Resources") or {}).get("/XObject") or {}
        for ref in xobjects.values():
            assert ref.get_object().get("/Subtype") != "/Image"
    text = "\n".join(p.extract_text() for p in reader.pages)
    assert "deg²/Hz" in text and "f, Гц / Hz" in text
    assert "10⁻¹" in text  # decade labels of the log axes


def test_the_fonts_are_embedded_dejavu_with_cyrillic():
    reader = _pdf(make_issued())
    fonts = set()
    for page in reader.pages:
        for f in ((page.get("/Resources") or {}).get("/Font") or {}).values():
            fonts.add(str(f.get_object().get("/BaseFont")))
    assert any("DejaVuSans" in f for f in fonts), fonts
