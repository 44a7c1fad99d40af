"""Issue 22 item 2: a reference standard's calibration certificate imported from its DCC (PTB
DCC 3.3.0, D-SI 2.2.1) fills the calibration with no manual field, keeps the file under its
SHA-256 and refuses an invalid one with the schema's words (line, element), saving nothing.

The fixture ``tests/fixtures/dcc/inclinometer_calibration.xml`` is written by hand (not by
dynerr) and validated against the vendored schema here; each refusal is a variant of it."""

from __future__ import annotations

import datetime as dt
import hashlib
import math
from pathlib import Path

import pytest
from django.conf import settings
from django.core.exceptions import PermissionDenied, ValidationError
from django.core.files.storage import default_storage
from django.urls import reverse

from dynerr_web.certification import dcc as certificate_dcc
from dynerr_web.core import roles
from dynerr_web.core.dcc import schema_errors
from dynerr_web.core.models import AuditEntry
from dynerr_web.lab.standards import services
from dynerr_web.lab.standards.dcc import REFUSALS, degrees_per_unit, read_calibration_dcc
from dynerr_web.lab.standards.models import StandardCalibration
from tests.web import factories as F
from tests.web.certification.factories import make_issued

pytestmark = pytest.mark.django_db

FIXTURE = Path(__file__).resolve().parents[3] / "fixtures" / "dcc" / "inclinometer_calibration.xml"
GOOD = FIXTURE.read_bytes()
TEXT = GOOD.decode()

# The figures the fixture states, read off the file by eye (not by the reader).
NUMBER, ISSUER = "CAL-2026-0415", "Angle Metrology Laboratory"
CALIBRATED, DUE = dt.date(2026, 3, 12), dt.date(2027, 3, 12)
VALUE, U, K = 10.0021, 0.0035, 2.0

_STATEMENTS = TEXT[TEXT.index("    <dcc:statements>") : TEXT.index("</dcc:statements>\n") + 18]
_MU = TEXT[
    TEXT.index("                <si:measurementUncertaintyUnivariate>") : TEXT.index(
        "</si:measurementUncertaintyUnivariate>\n"
    )
    + 39
]
_ANGLE_Q = TEXT[
    TEXT.index('            <dcc:quantity refType="basic_measuredValue">') : TEXT.rindex(
        "</dcc:quantity>\n"
    )
    + 16
]


def _variant(*pairs: tuple[str, str]) -> bytes:
    text = TEXT
    for old, new in pairs:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    return text.encode()


def _line_of(needle: str, text: str = TEXT) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


VARIANTS = {
    "dcc_not_xml": TEXT[: TEXT.index("</dcc:coreData>")].encode(),
    "dcc_invalid": _variant(("performanceLocation>laboratory<", "performanceLocation>moon<")),
    "dcc_no_due_date": _variant((_STATEMENTS, "")),
    "dcc_no_angle": _variant(
        ("\\degree</si:unit>", "\\metre</si:unit>"),
        ("Indicated inclination", "Indicated length"),
    ),
    "dcc_unit_not_angle": _variant(("\\degree</si:unit>", "\\metre</si:unit>")),
    "dcc_ambiguous": _variant((_ANGLE_Q, _ANGLE_Q + _ANGLE_Q.replace("10.0021", "20.0013"))),
    "dcc_no_uncertainty": _variant((_MU, "")),
}


@pytest.fixture
def standard(lead):
    return services.standard_create(
        code="inc-1", name="reference inclinometer", serial="SN-7781", user=lead
    )


def _upload(data: bytes = GOOD, name: str = "CAL-2026-0415.xml"):
    return F.uploaded(name, data)


def _stored_calibration_files() -> int:
    try:
        dirs, _ = default_storage.listdir("calibrations")
    except FileNotFoundError:
        return 0
    return sum(len(default_storage.listdir(f"calibrations/{d}")[0]) for d in dirs)


def test_the_fixture_is_a_valid_dcc_and_each_refusal_variant_but_two_is_too():
    assert schema_errors(GOOD) == []
    for code, data in VARIANTS.items():
        errors = schema_errors(data)
        if code in ("dcc_not_xml", "dcc_invalid"):
            assert errors, code
        else:  # the refusal is the import's own, not the schema's
            assert errors == [], (code, errors)


def test_the_reader_takes_every_field_from_the_dcc():
    got = read_calibration_dcc(GOOD, serial=" sn-7781 ")
    assert (got.certificate_number, got.issuer) == (NUMBER, ISSUER)
    assert (got.calibrated_on, got.due_on) == (CALIBRATED, DUE)
    assert got.quantity == "Indicated inclination" and got.unit == "\\degree"
    assert got.value_deg == VALUE and got.uncertainty_deg == U and got.uncertainty_k == K
    assert got.coverage_probability == 0.95 and got.item_ids == ("SN-7781",)


@pytest.mark.parametrize(
    ("unit", "value", "u", "want_value", "want_u"),
    [
        # Truth: math.degrees and the definitions 1′ = 1°/60, 1″ = 1°/3600.
        ("\\radian", "0.17457", "0.0000611", math.degrees(0.17457), math.degrees(0.0000611)),
        ("\\milli\\radian", "174.57", "0.0611", math.degrees(0.17457), math.degrees(0.0000611)),
        ("\\micro\\radian", "174570", "61.1", math.degrees(0.17457), math.degrees(0.0000611)),
        ("\\arcminute", "600.126", "0.21", 600.126 / 60, 0.21 / 60),
        ("\\arcsecond", "36007.56", "12.6", 36007.56 / 3600, 12.6 / 3600),
    ],
)
def test_an_angle_in_another_unit_is_converted_to_degrees(unit, value, u, want_value, want_u):
    data = _variant(
        ("<si:value>10.0021</si:value>", f"<si:value>{value}</si:value>"),
        ("\\degree</si:unit>", f"{unit}</si:unit>"),
        ("<si:valueExpandedMU>0.0035<", f"<si:valueExpandedMU>{u}<"),
    )
    assert schema_errors(data) == []
    got = read_calibration_dcc(data)
    assert got.value_deg == pytest.approx(want_value, rel=1e-12)
    assert got.uncertainty_deg == pytest.approx(want_u, rel=1e-12)
    assert got.unit == unit


def test_units_that_are_not_plane_angles_do_not_convert():
    for unit in ("\\metre", "\\degreecelsius", "\\kilo\\degree", "\\radian\\per\\second", ""):
        assert degrees_per_unit(unit) is None, unit
    assert degrees_per_unit("\\degree") == 1.0


def test_the_due_date_may_be_a_period_after_the_calibration_and_the_earliest_one_counts():
    period = _variant(("<dcc:date>2027-03-12</dcc:date>", "<dcc:period>P18M</dcc:period>"))
    assert schema_errors(period) == []
    # Truth: 12 March 2026 + 18 months, counted on the calendar.
    assert read_calibration_dcc(period).due_on == dt.date(2027, 9, 12)
    two = _variant(
        (
            "</dcc:statements>",
            '  <dcc:statement refType="basic_recalibration"><dcc:period>P6M</dcc:period>'
            "</dcc:statement>\n    </dcc:statements>",
        )
    )
    assert schema_errors(two) == []
    assert read_calibration_dcc(two).due_on == dt.date(2026, 9, 12)


def test_the_deprecated_expanded_unc_is_read_too():
    data = _variant(
        (
            _MU,
            "<si:expandedUnc><si:uncertainty>0.004</si:uncertainty>"
            "<si:coverageFactor>2.1</si:coverageFactor>"
            "<si:coverageProbability>0.95</si:coverageProbability></si:expandedUnc>\n",
        )
    )
    assert schema_errors(data) == []
    got = read_calibration_dcc(data)
    assert (got.uncertainty_deg, got.uncertainty_k) == (0.004, 2.1)


@pytest.mark.parametrize("code", sorted(VARIANTS))
def test_each_variant_is_refused_with_its_code(code):
    with pytest.raises(ValidationError) as err:
        read_calibration_dcc(VARIANTS[code])
    assert err.value.code == code and code in REFUSALS
    assert err.value.messages[0]


def test_the_refusals_name_the_line_and_the_element():
    with pytest.raises(ValidationError) as err:
        read_calibration_dcc(VARIANTS["dcc_invalid"])
    message = err.value.messages[0]
    assert "moon" in message and "dcc:performanceLocation" in message
    assert f"line {_line_of('performanceLocation')}" in message
    truncated = VARIANTS["dcc_not_xml"].decode()
    with pytest.raises(ValidationError) as err:
        read_calibration_dcc(VARIANTS["dcc_not_xml"])
    # expat reports the end of the data: the truncated text's last line
    assert f"line {len(truncated.splitlines())}" in err.value.messages[0]
    with pytest.raises(ValidationError) as err:
        read_calibration_dcc(VARIANTS["dcc_unit_not_angle"])
    assert "\\metre" in err.value.messages[0] and "Indicated inclination" in err.value.messages[0]
    assert f"line {_line_of('basic_measuredValue')}" in err.value.messages[0]


def test_a_dtd_or_entity_is_refused_not_expanded():
    evil = GOOD.replace(
        b"<dcc:digitalCalibrationCertificate",
        b'<!DOCTYPE x [<!ENTITY e SYSTEM "file:///etc/passwd">]>\n'
        b"<dcc:digitalCalibrationCertificate",
        1,
    )
    with pytest.raises(ValidationError) as err:
        read_calibration_dcc(evil)
    assert err.value.code == "dcc_not_xml"


def test_a_dcc_of_another_item_is_refused():
    with pytest.raises(ValidationError) as err:
        read_calibration_dcc(GOOD, serial="SN-9999")
    assert err.value.code == "dcc_other_item" and "SN-7781" in err.value.messages[0]


def test_a_dcc_exported_by_dynerr_for_a_device_certificate_is_refused_with_a_clear_code():
    data = certificate_dcc.dcc_xml(make_issued())
    assert schema_errors(data) == []
    with pytest.raises(ValidationError) as err:
        read_calibration_dcc(data)
    # a test certificate of a device states no recalibration of a standard
    assert err.value.code == "dcc_no_due_date"


def test_the_import_records_the_calibration_with_the_file_under_its_sha256(standard, lead):
    before = AuditEntry.objects.count()
    cal = services.standard_calibration_import_dcc(standard=standard, file=_upload(), user=lead)
    cal.refresh_from_db()
    assert (cal.certificate_number, cal.issuer) == (NUMBER, ISSUER)
    assert (cal.calibrated_on, cal.due_on) == (CALIBRATED, DUE)
    assert (cal.value_deg, cal.uncertainty_deg, cal.uncertainty_k) == (VALUE, U, K)
    assert cal.value_quantity == "Indicated inclination" and cal.recorded_by == lead
    # Truth: hashlib on the uploaded bytes; the stored bytes read back equal them.
    assert cal.file_sha256 == hashlib.sha256(GOOD).hexdigest()
    assert (cal.file_size, cal.file_name) == (len(GOOD), "CAL-2026-0415.xml")
    assert cal.file.name.startswith(f"calibrations/{cal.file_sha256[:2]}/{cal.file_sha256}/")
    with cal.file.open("rb") as fh:
        assert fh.read() == GOOD
    entries = AuditEntry.objects.filter(
        model="standards.standardcalibration", object_pk=str(cal.pk)
    )
    assert entries.count() == AuditEntry.objects.count() - before == 2
    event = entries.get(changes__event="dcc_imported")
    assert event.changes["sha256"] == cal.file_sha256 and event.actor == lead


def test_the_same_dcc_again_is_recognised_by_its_hash(standard, lead):
    services.standard_calibration_import_dcc(standard=standard, file=_upload(), user=lead)
    with pytest.raises(ValidationError) as err:
        services.standard_calibration_import_dcc(
            standard=standard, file=_upload(name="renamed.xml"), user=lead
        )
    assert err.value.code == "dcc_already_imported" and NUMBER in err.value.messages[0]
    assert StandardCalibration.objects.count() == 1


@pytest.mark.parametrize("code", sorted(VARIANTS))
def test_a_refused_dcc_changes_nothing(standard, lead, code):
    rows, audit, files = (
        StandardCalibration.objects.count(),
        AuditEntry.objects.count(),
        _stored_calibration_files(),
    )
    with pytest.raises(ValidationError) as err:
        services.standard_calibration_import_dcc(
            standard=standard, file=_upload(VARIANTS[code]), user=lead
        )
    assert err.value.code == code
    assert StandardCalibration.objects.count() == rows
    assert AuditEntry.objects.count() == audit
    assert _stored_calibration_files() == files


def test_a_calibration_due_before_it_was_done_is_refused_by_the_record(standard, lead):
    data = _variant(("<dcc:date>2027-03-12</dcc:date>", "<dcc:date>2026-03-01</dcc:date>"))
    with pytest.raises(ValidationError) as err:
        services.standard_calibration_import_dcc(standard=standard, file=_upload(data), user=lead)
    assert "due_on" in err.value.error_dict
    assert StandardCalibration.objects.count() == 0 and _stored_calibration_files() == 0


@pytest.mark.parametrize("role", [roles.QA_OPERATOR, roles.MANAGER, roles.AUDITOR])
def test_only_leads_import(standard, role):
    with pytest.raises(PermissionDenied):
        services.standard_calibration_import_dcc(
            standard=standard, file=_upload(), user=F.make_user(role=role)
        )
    assert StandardCalibration.objects.count() == 0


def test_the_page_offers_the_import_and_shows_the_imported_calibration(client, standard, lead):
    client.force_login(lead)
    url = reverse("standards:standard_detail", args=[standard.pk])
    page = client.get(url)
    assert page.status_code == 200
    html = page.content.decode()
    assert 'data-form="calibration-dcc"' in html and 'name="dcc_file"' in html
    resp = client.post(url, {"action": "dcc_import", "dcc_file": _upload()})
    assert resp.status_code == 302 and resp["Location"] == url
    html = client.get(url).content.decode()
    assert NUMBER in html and ISSUER in html and "10.0021" in html
    cal = StandardCalibration.objects.get()
    assert reverse("standards:calibration_file", args=[cal.pk]) in html
    download = client.get(reverse("standards:calibration_file", args=[cal.pk]))
    assert download.status_code == 200 and download.content == GOOD


def test_the_form_shows_the_refusal_and_nothing_is_saved(client, standard, lead):
    client.force_login(lead)
    url = reverse("standards:standard_detail", args=[standard.pk])
    resp = client.post(url, {"action": "dcc_import", "dcc_file": _upload(VARIANTS["dcc_invalid"])})
    assert resp.status_code == 400
    html = resp.content.decode()
    assert "does not validate against the DCC 3.3.0 schema" in html
    assert "dcc:performanceLocation" in html and f"line {_line_of('performanceLocation')}" in html
    assert 'data-form="calibration-dcc"' in html
    assert StandardCalibration.objects.count() == 0
    resp = client.post(url, {"action": "dcc_import", "dcc_file": _upload(b"not xml at all")})
    assert resp.status_code == 400 and "is not an XML document" in resp.content.decode()


def test_the_refusal_is_in_russian_for_a_russian_reader(client, standard, lead):
    client.force_login(lead)
    client.cookies[settings.LANGUAGE_COOKIE_NAME] = "ru"
    url = reverse("standards:standard_detail", args=[standard.pk])
    resp = client.post(
        url, {"action": "dcc_import", "dcc_file": _upload(VARIANTS["dcc_no_due_date"])}
    )
    assert resp.status_code == 400
    assert "не указана дата повторной калибровки" in resp.content.decode()


@pytest.mark.parametrize("role", [roles.QA_OPERATOR, roles.MANAGER, roles.AUDITOR])
def test_non_leads_see_no_import_form_and_cannot_post(client, standard, role):
    client.force_login(F.make_user(role=role))
    url = reverse("standards:standard_detail", args=[standard.pk])
    assert 'data-form="calibration-dcc"' not in client.get(url).content.decode()
    resp = client.post(url, {"action": "dcc_import", "dcc_file": _upload()})
    assert resp.status_code == 403 and StandardCalibration.objects.count() == 0


def test_of_several_angle_results_the_one_with_an_uncertainty_is_taken():
    reference = (
        '            <dcc:quantity refType="basic_referenceValue">\n'
        "              <dcc:name><dcc:content>Reference angle</dcc:content></dcc:name>\n"
        "              <si:real><si:value>10</si:value><si:unit>\\degree</si:unit></si:real>\n"
        "            </dcc:quantity>\n"
    )
    data = _variant((_ANGLE_Q, reference + _ANGLE_Q))
    assert schema_errors(data) == []
    got = read_calibration_dcc(data)
    assert got.quantity == "Indicated inclination" and got.value_deg == VALUE


def test_a_hybrid_quantity_is_read_in_its_angle_unit():
    real = TEXT[TEXT.index("              <si:real>\n                <si:value>10.0021") :]
    real = real[: real.index("</si:real>\n") + 11]
    kelvin = "<si:real><si:value>1</si:value><si:unit>\\kelvin</si:unit></si:real>\n"
    data = _variant((real, f"<si:hybrid>{kelvin}{real}</si:hybrid>\n"))
    assert schema_errors(data) == []
    got = read_calibration_dcc(data)
    assert (got.value_deg, got.uncertainty_deg, got.unit) == (VALUE, U, "\\degree")
