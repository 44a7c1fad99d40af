"""The certificate's frozen figures as a typed shape (``CertificateFigures``, schema 1), and the
PDF rendered per section prints, page by page, the text the single-function renderer printed.

Truth: ``data/pdf_golden.json`` holds the inputs of ``render_certificate_pdf`` (three
certificates: a non-binary decision with a band, a customer, environmental conditions, a
harmonic table, a sea trial, an accreditation and a replaced certificate; an old certificate
without the sections added later; a guarded decision with an uncertainty budget) and the
text pypdf extracted from each page, both captured from the renderer before it was split into
sections (commit fd2a45d); updated since by hand-reviewed deliberate changes only, each after a
word-level diff against the previous texts: the budget table in deg and the one labelled
interval (issue 17); the "Reference noise" row, the mean's 95 % interval row, the decision's
risks in the statement, the risk's wording by the model stored with the decision and "summed
over the criteria" for new decisions (issue 18).
"""

from __future__ import annotations

import dataclasses
import io
import json
from pathlib import Path

import pytest
from pypdf import PdfReader

from dynerr_web.certification import pdf as pdf_mod
from dynerr_web.certification.figures import OPTIONAL_KEYS, CertificateFigures, ResultFigures

from .factories import make_draft, make_issued

GOLDEN = json.loads((Path(__file__).parent / "data" / "pdf_golden.json").read_text())
CASES = sorted(GOLDEN["cases"])


def _pages(data: bytes) -> list[str]:
    return [p.extract_text() for p in PdfReader(io.BytesIO(data)).pages]


def _shape(value):
    """The keys of a stored dict at every depth (a list of dicts by its first element)."""
    if isinstance(value, dict):
        return {k: _shape(v) for k, v in value.items()}
    if isinstance(value, list) and value and isinstance(value[0], dict):
        return [_shape(value[0])]
    return None


@pytest.mark.parametrize("case", CASES)
def test_the_pdf_text_is_page_for_page_what_the_renderer_printed_before(case, settings):
    settings.LAB_NAME = GOLDEN["lab_name"]
    inputs = GOLDEN["cases"][case]["inputs"]
    expected = GOLDEN["cases"][case]["pages"]
    got = _pages(pdf_mod.render_certificate_pdf(**inputs))
    assert len(got) == len(expected)
    for i, (g, e) in enumerate(zip(got, expected, strict=True), start=1):
        assert g == e, f"page {i}"


@pytest.mark.parametrize("case", CASES)
def test_the_typed_figures_and_the_stored_dict_give_the_same_pdf_text(case, settings):
    settings.LAB_NAME = GOLDEN["lab_name"]
    inputs = dict(GOLDEN["cases"][case]["inputs"])
    typed = CertificateFigures.from_dict(inputs["figures"])
    assert isinstance(typed.result, ResultFigures)
    assert (
        _pages(pdf_mod.render_certificate_pdf(**{**inputs, "figures": typed}))
        == GOLDEN["cases"][case]["pages"]
    )


@pytest.mark.parametrize("case", CASES)
def test_a_stored_v1_dict_round_trips_key_for_key(case):
    stored = GOLDEN["cases"][case]["inputs"]["figures"]
    figures = CertificateFigures.from_dict(stored)
    assert figures.schema_version == 1
    assert figures.to_dict() == stored
    assert json.dumps(figures.to_dict(), sort_keys=True) == json.dumps(stored, sort_keys=True)


def test_an_old_certificate_without_the_later_sections_keeps_them_absent():
    stored = GOLDEN["cases"]["old_v1"]["inputs"]["figures"]
    figures = CertificateFigures.from_dict(stored)
    # "validation" (issue 22 item 3) is absent from every certificate signed before it, and
    # "sequential" (issue 21 item 5) from every run not streamed live with a tolerance, and
    # "type_tests" (issue 23 item 3) from every certificate prepared before it
    assert figures.absent == {
        "customer",
        "environment",
        "signatory",
        "accreditation",
        "signature",
        "validation",
        "sequential",
        "type_tests",
    }
    assert figures.customer is None and figures.environment is None
    assert not set(figures.absent) & set(figures.to_dict())
    assert set(OPTIONAL_KEYS) - figures.absent <= set(figures.to_dict())


def test_an_unknown_schema_version_is_refused():
    stored = dict(GOLDEN["cases"]["full"]["inputs"]["figures"], schema=2)
    with pytest.raises(ValueError, match="schema 2"):
        CertificateFigures.from_dict(stored)


def test_the_figures_are_frozen():
    figures = CertificateFigures.from_dict(GOLDEN["cases"]["full"]["inputs"]["figures"])
    with pytest.raises(dataclasses.FrozenInstanceError):
        figures.result.sigma_deg = 0.0
    assert isinstance(figures.psd.f_hz, tuple) and isinstance(figures.profile.band_hz, tuple)


@pytest.mark.django_db
def test_a_draft_stores_the_keys_of_schema_1_and_signing_adds_its_items(lead):
    """Truth: the key structure of the dicts the former builder stored (the golden inputs)."""
    draft = make_draft()
    golden = GOLDEN["cases"]["full"]["inputs"]["figures"]
    signing_keys = {"audit_head", "signatory", "accreditation", "signature"}
    assert set(draft.figures) == set(golden) - signing_keys
    for key in (
        "device",
        "run",
        "bench",
        "profile",
        "program",
        "method",
        "tolerance",
        "psd",
        "environment",
        "motion_check",
    ):
        assert _shape(draft.figures[key]) == _shape(golden[key]), key
    # issue 18 adds the mean's interval (omitted when a result has none, as schema 1's were)
    mean_keys = {"mean_u_deg", "mean_dof", "mean_ci95_deg"}
    assert set(draft.figures["result"]) == set(golden["result"]) | mean_keys
    assert set(draft.figures["uncertainty"]) == set(golden["uncertainty"])  # both chi-square
    assert CertificateFigures.from_dict(draft.figures).to_dict() == draft.figures
    cert = make_issued(draft=draft, lead=lead)
    cert.refresh_from_db()
    # issue 22 item 3 adds the software validation report in force at signing
    assert set(cert.figures) == set(golden) | {"validation"}
    assert {k: cert.figures[k] for k in set(draft.figures)} == draft.figures
    assert CertificateFigures.from_dict(cert.figures).to_dict() == cert.figures
