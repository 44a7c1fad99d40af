"""Issue 22, remaining gaps of item 2: a real-world calibration DCC is importable.

* quantities with their QUDT kind (``si:quantityTypeQUDT``, as PTB's published examples
  write them) validate and import — the vendored stand-in refused every such value before;
* a calibration at several points (``si:realListXMLList``, one U per point) and several
  results are listed, and the standards officer picks the one the bench uses (form and
  service); nothing is recorded until then;
* angle units are converted exactly (truth: decimal arithmetic with π from Machin's formula,
  not the reader's rational constants); other units are refused naming element and line;
* the schema's own English words are kept inside our coded message, in Russian too.

The fixture ``tests/fixtures/dcc/inclinometer_multipoint.xml`` is written by hand; the values
the tests expect are read off it by eye.
"""

from __future__ import annotations

import decimal
import hashlib
import random
from pathlib import Path

import pytest
from django.conf import settings
from django.core.exceptions import ValidationError
from django.test import override_settings
from django.urls import reverse
from django.utils import translation

from dynerr_web.core.dcc import parse_xml, schema_errors
from dynerr_web.core.models import AuditEntry
from dynerr_web.lab.standards import services
from dynerr_web.lab.standards.dcc import (
    DccAmbiguous,
    dcc_results,
    read_calibration_dcc,
    to_degrees,
)
from dynerr_web.lab.standards.models import StandardCalibration
from tests.web import factories as F

pytestmark = pytest.mark.django_db

_DIR = Path(__file__).resolve().parents[3] / "fixtures" / "dcc"
MULTI = (_DIR / "inclinometer_multipoint.xml").read_bytes()
SINGLE = (_DIR / "inclinometer_calibration.xml").read_bytes()
MTEXT, STEXT = MULTI.decode(), SINGLE.decode()

# Read off the fixture by eye: five points, then the zero offset in arc seconds.
POINTS = ["-10", "-5", "0", "5", "10"]
INDICATED = [-10.0031, -5.0012, 0.0004, 5.0017, 10.0021]
U_POINTS = [0.0041, 0.0036, 0.0030, 0.0036, 0.0041]
WITH_U = ["q2.1", "q2.2", "q2.3", "q2.4", "q2.5", "q3"]

_LOCMEM = {"default": {"BACKEND": "django.core.cache.backends.locmem.LocMemCache"}}


def _variant(text: str, *pairs: tuple[str, str]) -> bytes:
    for old, new in pairs:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    return text.encode()


def _line_of(needle: str, text: str, after: int = 0) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if i > after and needle in line)


def _list_line(text: str) -> int:
    """The line of the indicated values' si:realListXMLList."""
    return _line_of("<si:realListXMLList>", text, _line_of("Indicated inclination", text))


@pytest.fixture
def standard(lead):
    return services.standard_create(
        code="inc-2", name="reference inclinometer", serial="SN-7781", user=lead
    )


def test_the_multipoint_fixture_validates_against_the_kept_schema():
    assert schema_errors(MULTI) == []
    assert "si:quantityTypeQUDT" in MTEXT and "si:realListXMLList" in MTEXT


def test_a_quantity_kind_in_qudt_validates_and_a_malformed_one_is_refused_by_the_schema():
    # PTB's examples write the kind as a QUDT name: the stand-in accepted none before.
    named = _variant(
        STEXT,
        (
            "<si:value>10.0021</si:value>",
            "<si:quantityTypeQUDT>PlaneAngle</si:quantityTypeQUDT><si:value>10.0021</si:value>",
        ),
    )
    assert schema_errors(named) == []
    got = read_calibration_dcc(named)
    assert (got.value_deg, got.uncertainty_deg, got.result.kind) == (10.0021, 0.0035, "PlaneAngle")
    iri = named.replace(b">PlaneAngle<", b">http://qudt.org/vocab/quantitykind/PlaneAngle<")
    assert schema_errors(iri) == [] and read_calibration_dcc(iri).result.kind == "PlaneAngle"
    bad = named.replace(b">PlaneAngle<", b">plane angle (deg)<")
    with pytest.raises(ValidationError) as err:
        read_calibration_dcc(bad)
    assert err.value.code == "dcc_invalid"
    message = err.value.messages[0]
    assert message.startswith("dcc_invalid:") and "si:quantityTypeQUDT" in message
    assert f"line {_line_of('quantityTypeQUDT', bad.decode())}" in message


def test_every_point_and_result_is_listed_with_its_values():
    found = dcc_results(parse_xml(MULTI), "en")
    by_key = {r.key: r for r in found}
    for i, (ref, ind, u) in enumerate(zip(POINTS, INDICATED, U_POINTS, strict=True), 1):
        ref_point, point = by_key[f"q1.{i}"], by_key[f"q2.{i}"]
        assert ref_point.value_deg == float(ref) and ref_point.uncertainty_deg is None
        assert (point.value_deg, point.uncertainty_deg, point.uncertainty_k) == (ind, u, 2.0)
        assert point.reference == f"{ref} \\degree" and point.kind == "PlaneAngle"
        assert point.ref_type == "basic_measuredValue" and point.element == "si:realListXMLList"
        assert point.line == _list_line(MTEXT)
    zero = by_key["q3"]  # the hybrid: read in its first angle unit, arc seconds
    assert zero.unit == "\\arcsecond" and zero.value_deg == pytest.approx(1.8 / 3600, rel=1e-15)
    assert zero.uncertainty_deg == pytest.approx(3.6 / 3600, rel=1e-15)
    assert [r.key for r in found if r.uncertainty_deg is not None] == WITH_U


def test_several_results_are_refused_until_one_is_chosen_then_that_one_is_read():
    with pytest.raises(DccAmbiguous) as err:
        read_calibration_dcc(MULTI)
    assert err.value.code == "dcc_ambiguous"
    assert [r.key for r in err.value.results] == WITH_U
    assert "q2.5" in err.value.messages[0] and "Zero offset" in err.value.messages[0]
    got = read_calibration_dcc(MULTI, result="q2.5")
    assert (got.value_deg, got.uncertainty_deg, got.uncertainty_k) == (10.0021, 0.0041, 2.0)
    assert got.certificate_number == "CAL-2026-0522" and "q2.5" in got.quantity
    for key in ("q1.2", "q9", "q2.6", ""):  # a reference point has no U; the others are not
        if key:
            with pytest.raises(ValidationError) as refused:
                read_calibration_dcc(MULTI, result=key)
            assert refused.value.code == "dcc_no_such_result"


def test_a_list_whose_uncertainties_do_not_match_its_values_is_refused_naming_it():
    data = _variant(MTEXT, ("0.0041 0.0036 0.0030 0.0036 0.0041", "0.0041 0.0036"))
    with pytest.raises(ValidationError) as err:
        read_calibration_dcc(data)
    assert err.value.code == "dcc_list_mismatch"
    assert f"line {_list_line(data.decode())}" in err.value.messages[0]
    assert "si:valueExpandedMUXMLList" in err.value.messages[0]


@pytest.mark.parametrize("unit", ["\\metre", "\\kelvin", "\\radian\\per\\second", "\\one"])
def test_an_angle_quantity_in_another_unit_is_refused_naming_element_and_line(unit):
    data = _variant(
        MTEXT,
        (
            "<si:valueXMLList>-10.0031 -5.0012 0.0004 5.0017 10.0021</si:valueXMLList>\n"
            "                  <si:unitXMLList>\\degree</si:unitXMLList>",
            "<si:valueXMLList>-10.0031 -5.0012 0.0004 5.0017 10.0021</si:valueXMLList>\n"
            f"                  <si:unitXMLList>{unit}</si:unitXMLList>",
        ),
    )
    assert schema_errors(data) == []
    with pytest.raises(ValidationError) as err:
        read_calibration_dcc(data, result="q2.1")
    assert err.value.code == "dcc_unit_not_angle"
    message = err.value.messages[0]
    assert (
        unit in message and "si:realListXMLList" in message and "Indicated inclination" in message
    )
    assert f"line {_line_of('Indicated inclination', MTEXT) - 1}" in message  # the dcc:quantity


def _machin_pi(prec: int) -> decimal.Decimal:
    """π = 16 atan(1/5) − 4 atan(1/239) (Machin), in Decimal: independent of the reader's π."""
    with decimal.localcontext() as ctx:
        ctx.prec = prec + 10

        def atan_inv(n: int) -> decimal.Decimal:
            x, n2, total, k, sign = decimal.Decimal(1) / n, n * n, decimal.Decimal(0), 1, 1
            term = x
            while term != 0:
                total += sign * term / k
                x /= n2
                term, k, sign = x, k + 2, -sign
            return total

        return +(16 * atan_inv(5) - 4 * atan_inv(239))


def test_angle_units_convert_exactly_to_the_nearest_double():
    pi = _machin_pi(60)
    rng = random.Random(22)
    per = {
        "\\degree": decimal.Decimal(1),
        "\\arcminute": 1 / decimal.Decimal(60),
        "\\arcsecond": 1 / decimal.Decimal(3600),
        "\\radian": 180 / pi,
        "\\milli\\radian": 180 / pi / 1000,
        "\\micro\\radian": 180 / pi / 10**6,
        "\\milli\\degree": decimal.Decimal("0.001"),
    }
    with decimal.localcontext() as ctx:
        ctx.prec = 60
        for unit, factor in per.items():
            for _ in range(300):
                text = f"{rng.uniform(-4e4, 4e4):.{rng.randint(0, 9)}f}"
                truth = float(decimal.Decimal(text) * factor)  # rounded once from 60 digits
                assert to_degrees(text, unit) == truth, (text, unit)
        # the float route is not always the nearest double: 1.3″ is where it misses
        truth = float(decimal.Decimal("1.3") / 3600)
    assert to_degrees("1.3", "\\arcsecond") == truth != 1.3 * (1 / 3600)
    assert to_degrees("1", "\\metre") is None and to_degrees("x", "\\degree") is None


def test_the_schema_message_is_coded_and_in_russian_with_the_schemas_own_words():
    bad = STEXT.replace("performanceLocation>laboratory<", "performanceLocation>moon<").encode()
    line = _line_of("performanceLocation", bad.decode())
    with translation.override("ru"), pytest.raises(ValidationError) as err:
        read_calibration_dcc(bad)
    message = err.value.messages[0]
    assert err.value.code == "dcc_invalid" and message.startswith("dcc_invalid:")
    assert "Файл не проходит проверку по схеме DCC 3.3.0" in message
    assert f"строка {line}, элемент " in message and "dcc:performanceLocation" in message
    assert "схема сообщает" in message
    # the schema's English text itself, unchanged (xmlschema's words for an enumeration)
    assert "value must be one of" in message and "'moon'" in message
    with translation.override("en"), pytest.raises(ValidationError) as err:
        read_calibration_dcc(bad)
    assert f"line {line}, element " in err.value.messages[0]
    assert "the schema says" in err.value.messages[0]


def test_the_service_records_the_chosen_point_and_nothing_before(standard, lead):
    with pytest.raises(DccAmbiguous):
        services.standard_calibration_import_dcc(
            standard=standard, file=F.uploaded("multi.xml", MULTI), user=lead
        )
    assert StandardCalibration.objects.count() == 0
    cal = services.standard_calibration_import_dcc(
        standard=standard, file=F.uploaded("multi.xml", MULTI), user=lead, result="q2.3"
    )
    cal.refresh_from_db()
    assert (cal.value_deg, cal.uncertainty_deg, cal.uncertainty_k) == (0.0004, 0.0030, 2.0)
    assert "q2.3" in cal.value_quantity and cal.file_sha256 == hashlib.sha256(MULTI).hexdigest()
    event = AuditEntry.objects.get(changes__event="dcc_imported", object_pk=str(cal.pk))
    assert event.changes["result"] == "q2.3"


@override_settings(CACHES=_LOCMEM)
def test_the_form_lists_the_results_holds_the_file_and_imports_the_choice(client, standard, lead):
    client.force_login(lead)
    url = reverse("standards:standard_detail", args=[standard.pk])
    resp = client.post(url, {"action": "dcc_import", "dcc_file": F.uploaded("m.xml", MULTI)})
    assert resp.status_code == 400 and StandardCalibration.objects.count() == 0
    html = resp.content.decode()
    assert 'name="result"' in html and "dcc_ambiguous" in html
    assert "This field is required" not in html  # the choice is asked, not missed
    for key in WITH_U:
        assert f'value="{key}"' in html
    assert 'value="q1.1"' not in html  # a reference point without U is no choice
    sha = hashlib.sha256(MULTI).hexdigest()
    assert f'name="held" value="{sha}"' in html
    # the second step: no file again, the choice and the held file
    resp = client.post(url, {"action": "dcc_import", "held": sha, "result": "q3"})
    assert resp.status_code == 302
    cal = StandardCalibration.objects.get()
    assert cal.value_deg == pytest.approx(0.0005, rel=1e-12) and cal.file_size == len(MULTI)
    with cal.file.open("rb") as fh:
        assert fh.read() == MULTI


@override_settings(CACHES=_LOCMEM)
def test_a_held_file_is_the_uploaders_only_and_a_bad_choice_is_refused(client, standard, lead):
    client.force_login(lead)
    url = reverse("standards:standard_detail", args=[standard.pk])
    client.post(url, {"action": "dcc_import", "dcc_file": F.uploaded("m.xml", MULTI)})
    sha = hashlib.sha256(MULTI).hexdigest()
    resp = client.post(url, {"action": "dcc_import", "held": sha, "result": "q1.1"})
    assert resp.status_code == 400 and StandardCalibration.objects.count() == 0
    other = F.make_user(role="qa_lead")
    client.force_login(other)
    client.cookies[settings.LANGUAGE_COOKIE_NAME] = "en"
    resp = client.post(url, {"action": "dcc_import", "held": sha, "result": "q2.1"})
    assert resp.status_code == 400 and "dcc_held_expired" in resp.content.decode()
    assert StandardCalibration.objects.count() == 0


def test_an_si_list_of_a_real_list_with_a_list_unit_and_list_wide_u_is_read_point_by_point():
    real = STEXT[STEXT.index("              <si:real>\n                <si:value>10.0021") :]
    real = real[: real.index("</si:real>\n") + 11]
    si_list = (
        "<si:list><si:realList><si:listUnit>\\arcminute</si:listUnit>"
        "<si:listMeasurementUncertaintyUnivariate><si:expandedMU>"
        "<si:valueExpandedMU>0.25</si:valueExpandedMU><si:coverageFactor>2</si:coverageFactor>"
        "<si:coverageProbability>0.95</si:coverageProbability></si:expandedMU>"
        "</si:listMeasurementUncertaintyUnivariate>"
        "<si:real><si:value>600.126</si:value></si:real>"
        "<si:real><si:value>-299.9</si:value></si:real></si:realList></si:list>\n"
    )
    data = _variant(STEXT, (real, si_list))
    assert schema_errors(data) == []
    found = [r for r in dcc_results(parse_xml(data), "en") if r.uncertainty_deg is not None]
    assert [r.key for r in found] == ["q2.1", "q2.2"] and {r.element for r in found} == {"si:list"}
    # Truth: 1′ = 1°/60, in decimal arithmetic.
    want = [float(decimal.Decimal("600.126") / 60), float(decimal.Decimal("-299.9") / 60)]
    assert [r.value_deg for r in found] == want
    assert {r.uncertainty_deg for r in found} == {float(decimal.Decimal("0.25") / 60)}
    assert read_calibration_dcc(data, result="q2.2").value_deg == want[1]
