"""A reference standard's calibration certificate read from its DCC (PTB DCC 3.3.0, D-SI 2.2.1).

:func:`read_calibration_dcc` validates the document against the vendored schema
(``core.dcc``) and takes from it everything a :class:`~.models.StandardCalibration` states:

* number: ``dcc:coreData/dcc:uniqueIdentifier``;
* issuer: ``dcc:calibrationLaboratory/dcc:contact/dcc:name`` (the text in the DCC's first
  ``mandatoryLangCodeISO639_1``, else its first text);
* calibrated on: ``dcc:coreData/dcc:endPerformanceDate`` (the day the calibration was
  completed; ``beginPerformanceDate`` only where it is the same day or earlier — the schema
  requires both);
* due on: the DCC's recalibration statement — a ``dcc:statement`` whose ``refType`` has a
  token ending in ``recalibration`` (PTB's ``basic_recalibration``): its ``dcc:date``, else
  the end of performance plus its ``dcc:period`` (``xs:duration``, years/months/days). Several
  such statements: the earliest date. None: refused (``dcc_no_due_date``) — the import has no
  manual field;
* the stated value, U and k: the one angle result among the ``dcc:quantity`` elements of
  ``dcc:measurementResult/dcc:results`` (at any depth, lists included). A quantity is an angle
  result when its ``si:real`` (or one ``si:real`` of its ``si:hybrid``) has an angle unit —
  ``\\degree``, ``\\radian``, ``\\arcminute``, ``\\arcsecond``, with ``\\deci``, ``\\centi``,
  ``\\milli``, ``\\micro`` or ``\\nano`` before it — or when its name or ``refType`` names an
  angle (angle, inclination, tilt, roll, pitch, heel, trim, heading; угол, крен, дифферент,
  курс, наклон). Several with an angle unit: the ones with an expanded uncertainty; still
  more than one: refused (``dcc_ambiguous``: a calibration at several points does not say
  which U the bench uses). U and k are ``si:expandedMU`` (``valueExpandedMU``,
  ``coverageFactor``, ``coverageProbability``) or the deprecated ``si:expandedUnc``
  (``uncertainty``, …), in the value's unit, converted to degrees like the value.

Every refusal is a ``ValidationError`` with a code of :data:`REFUSALS` and words that name the
line or the element.
"""

from __future__ import annotations

import calendar
import datetime as dt
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass

from django.core.exceptions import ValidationError
from django.utils.translation import gettext as _

from dynerr_web.core.dcc.schema import (
    DCC_NAMESPACE,
    DCC_VERSION,
    SI_NAMESPACE,
    NotXml,
    parse_xml,
    schema_errors,
)

__all__ = [
    "ANGLE_UNITS",
    "REFUSALS",
    "CalibrationDcc",
    "degrees_per_unit",
    "read_calibration_dcc",
]

_NS = {"dcc": DCC_NAMESPACE, "si": SI_NAMESPACE}

#: D-SI angle units -> degrees per unit.
ANGLE_UNITS = {
    "degree": 1.0,
    "radian": 180.0 / math.pi,
    "arcminute": 1.0 / 60.0,
    "arcsecond": 1.0 / 3600.0,
}
_PREFIXES = {"deci": 1e-1, "centi": 1e-2, "milli": 1e-3, "micro": 1e-6, "nano": 1e-9}
_UNIT = re.compile(r"^(?:\\(?P<prefix>[a-z]+))?\\(?P<base>[a-z]+)$")
_ANGLE_WORDS = re.compile(
    r"angle|inclin|tilt|roll|pitch|heel|trim|heading|угол|угл|крен|дифферент|курс|наклон",
    re.IGNORECASE,
)
_DURATION = re.compile(
    r"^P(?:(?P<y>\d+)Y)?(?:(?P<m>\d+)M)?(?:(?P<d>\d+)D)?"
    r"(?:T(?:\d+H)?(?:\d+M)?(?:\d+(?:\.\d+)?S)?)?$"
)

#: The refusal codes of a calibration DCC.
REFUSALS = (
    "dcc_not_xml",
    "dcc_invalid",
    "dcc_too_long",
    "dcc_other_item",
    "dcc_no_due_date",
    "dcc_no_angle",
    "dcc_unit_not_angle",
    "dcc_ambiguous",
    "dcc_no_uncertainty",
)

# The model's field lengths (StandardCalibration.certificate_number / issuer).
_MAX_NUMBER, _MAX_ISSUER = 100, 200


@dataclass(frozen=True)
class CalibrationDcc:
    """What a calibration DCC states, in degrees.

    ``value_deg`` is the stated angle result (value, not a correction the bench applies);
    ``uncertainty_deg`` its expanded uncertainty U with coverage factor ``uncertainty_k`` at
    ``coverage_probability``; ``unit`` the D-SI unit as written; ``item_ids`` the item
    identifications (serial numbers and the like) the DCC names.
    """

    certificate_number: str
    issuer: str
    calibrated_on: dt.date
    due_on: dt.date
    quantity: str
    unit: str
    value_deg: float
    uncertainty_deg: float
    uncertainty_k: float
    coverage_probability: float
    item_ids: tuple[str, ...]


def degrees_per_unit(unit: str) -> float | None:
    """Degrees per one ``unit`` (D-SI notation, e.g. ``\\milli\\radian``), None when the unit
    is not a plane angle dynerr converts."""
    m = _UNIT.match(unit.strip())
    if m is None or m["base"] not in ANGLE_UNITS:
        return None
    if m["prefix"] is None:
        return ANGLE_UNITS[m["base"]]
    if m["prefix"] not in _PREFIXES:
        return None
    return _PREFIXES[m["prefix"]] * ANGLE_UNITS[m["base"]]


def _refuse(code: str, message: str) -> ValidationError:
    return ValidationError(message, code=code)


def _line(el: ET.Element) -> str:
    n = getattr(el, "sourceline", None)
    return _("line %(n)s") % {"n": n} if n is not None else "?"


def _text(el: ET.Element | None, lang: str = "") -> str:
    """A ``dcc:textType``'s text: the content in ``lang``, else the first one."""
    if el is None:
        return ""
    contents = el.findall("dcc:content", _NS)
    for c in contents:
        if lang and c.get("lang") == lang:
            return (c.text or "").strip()
    return (contents[0].text or "").strip() if contents else ""


def _date(el: ET.Element) -> dt.date:
    return dt.date.fromisoformat((el.text or "").strip()[:10])


def _add_period(start: dt.date, period: str) -> dt.date | None:
    """``start`` + an ``xs:duration`` of years, months and days (time parts ignored)."""
    m = _DURATION.match(period.strip())
    if m is None or period.strip() in ("P", "PT"):
        return None
    months = start.month - 1 + int(m["m"] or 0) + 12 * int(m["y"] or 0)
    year, month = start.year + months // 12, months % 12 + 1
    day = min(start.day, calendar.monthrange(year, month)[1])
    return dt.date(year, month, day) + dt.timedelta(days=int(m["d"] or 0))


def _first(el: ET.Element, *paths: str) -> ET.Element | None:
    """The first of ``paths`` found under ``el`` (an Element without children is falsy, so
    ``find(a) or find(b)`` would be wrong)."""
    for path in paths:
        found = el.find(path, _NS)
        if found is not None:
            return found
    return None


def _float(el: ET.Element | None) -> float:
    try:
        return float((el.text or "").strip()) if el is not None else math.nan
    except ValueError:
        return math.nan


def _due_on(root: ET.Element, end: dt.date) -> dt.date:
    dates = []
    for st in root.iterfind(".//dcc:statement", _NS):
        tokens = (st.get("refType") or "").split()
        if not any(t.lower().endswith("recalibration") for t in tokens):
            continue
        date, period = st.find("dcc:date", _NS), st.find("dcc:period", _NS)
        if date is not None:
            dates.append(_date(date))
        elif period is not None and (due := _add_period(end, period.text or "")) is not None:
            dates.append(due)
    if not dates:
        raise _refuse(
            "dcc_no_due_date",
            _(
                "The DCC states no recalibration date: it needs a dcc:statement with refType "
                '"basic_recalibration" that gives dcc:date or dcc:period.'
            ),
        )
    return min(dates)


@dataclass(frozen=True)
class _Candidate:
    el: ET.Element
    name: str
    real: ET.Element | None  # the si:real in an angle unit, None when none converts
    unit: str
    scale: float | None

    @property
    def expanded(self) -> ET.Element | None:
        if self.real is None:
            return None
        return _first(
            self.real, "si:measurementUncertaintyUnivariate/si:expandedMU", "si:expandedUnc"
        )


def _candidates(root: ET.Element, lang: str) -> list[_Candidate]:
    out = []
    for q in root.iterfind(".//dcc:measurementResult/dcc:results//dcc:quantity", _NS):
        name = _text(q.find("dcc:name", _NS), lang) or q.get("id") or _line(q)
        reals = q.findall("si:real", _NS) + q.findall("si:hybrid/si:real", _NS)
        units = [(r, (r.findtext("si:unit", "", _NS) or "").strip()) for r in reals]
        angle = [(r, u, s) for r, u in units if (s := degrees_per_unit(u)) is not None]
        if angle:
            r, u, s = angle[0]
            out.append(_Candidate(q, name, r, u, s))
        elif _ANGLE_WORDS.search(f"{name} {q.get('refType') or ''}"):
            shown = units[0][1] if units else _("no si:real")
            out.append(_Candidate(q, name, None, shown, None))
    return out


def _result(root: ET.Element, lang: str) -> tuple[_Candidate, ET.Element]:
    found = _candidates(root, lang)
    angles = [c for c in found if c.scale is not None]
    if not angles:
        if found:
            c = found[0]
            raise _refuse(
                "dcc_unit_not_angle",
                _(
                    "The result “%(q)s” (%(line)s) is in %(unit)s, which does not convert to "
                    "degrees (\\degree, \\radian, \\arcminute, \\arcsecond)."
                )
                % {"q": c.name, "line": _line(c.el), "unit": c.unit},
            )
        raise _refuse(
            "dcc_no_angle",
            _(
                "The DCC states no angle result: no dcc:quantity of its measurement results is "
                "in \\degree, \\radian, \\arcminute or \\arcsecond."
            ),
        )
    if len(angles) > 1:
        with_u = [c for c in angles if c.expanded is not None]
        if len(with_u) > 1:
            raise _refuse(
                "dcc_ambiguous",
                _(
                    "The DCC states %(n)s angle results with an uncertainty (%(names)s); the "
                    "bench takes U from one, so record this certificate by hand."
                )
                % {
                    "n": len(with_u),
                    "names": "; ".join(f"“{c.name}”, {_line(c.el)}" for c in with_u[:5]),
                },
            )
        angles = with_u or angles[:1]
    c = angles[0]
    ex = c.expanded
    if ex is None:
        raise _refuse(
            "dcc_no_uncertainty",
            _(
                "The result “%(q)s” (%(line)s) states no expanded uncertainty: si:expandedMU "
                "with U, the coverage factor k and the coverage probability is needed."
            )
            % {"q": c.name, "line": _line(c.el)},
        )
    return c, ex


def read_calibration_dcc(data: bytes, *, serial: str = "") -> CalibrationDcc:
    """The calibration a DCC states (see the module's text for where each field comes from).

    Parameters
    ----------
    data
        The DCC's bytes as uploaded.
    serial
        The standard's serial number; when given and the DCC identifies its items, one
        identification must equal it (case and surrounding space ignored).

    Raises
    ------
    ValidationError
        One of :data:`REFUSALS`: ``dcc_not_xml`` (with the line), ``dcc_invalid`` (the
        schema's first complaints with line and element path), ``dcc_too_long``,
        ``dcc_other_item``, ``dcc_no_due_date``, ``dcc_no_angle``, ``dcc_unit_not_angle``,
        ``dcc_ambiguous``, ``dcc_no_uncertainty`` (also a U or k that is not a positive
        number).
    """
    try:
        root = parse_xml(data)
    except NotXml as exc:
        raise _refuse(
            "dcc_not_xml", _("The file is not an XML document: %(e)s.") % {"e": exc}
        ) from None
    errors = schema_errors(root)
    if errors:
        raise _refuse(
            "dcc_invalid",
            _("The file does not validate against the DCC %(v)s schema: %(e)s")
            % {"v": DCC_VERSION, "e": "; ".join(errors)},
        )
    core = root.find("dcc:administrativeData/dcc:coreData", _NS)
    assert core is not None  # the schema requires it
    lang = (core.findtext("dcc:mandatoryLangCodeISO639_1", "", _NS) or "").strip()
    number = (core.findtext("dcc:uniqueIdentifier", "", _NS) or "").strip()
    lab = root.find("dcc:administrativeData/dcc:calibrationLaboratory/dcc:contact/dcc:name", _NS)
    issuer = _text(lab, lang)
    for what, text, limit in (
        (_("certificate number"), number, _MAX_NUMBER),
        (_("issued by"), issuer, _MAX_ISSUER),
    ):
        if len(text) > limit:
            raise _refuse(
                "dcc_too_long",
                _("The DCC's %(what)s has %(n)s characters; at most %(max)s are kept.")
                % {"what": what, "n": len(text), "max": limit},
            )
    ids = tuple(
        (v.text or "").strip()
        for v in root.iterfind(
            "dcc:administrativeData/dcc:items//dcc:identification/dcc:value", _NS
        )
    )
    if serial.strip() and ids and serial.strip().casefold() not in {i.casefold() for i in ids}:
        raise _refuse(
            "dcc_other_item",
            _("The DCC is for the item %(ids)s, not for this standard (serial number %(s)s).")
            % {"ids": ", ".join(ids[:5]), "s": serial.strip()},
        )
    end_el = core.find("dcc:endPerformanceDate", _NS)
    assert end_el is not None  # the schema requires it
    calibrated_on = _date(end_el)
    due_on = _due_on(root, calibrated_on)
    c, ex = _result(root, lang)
    assert c.real is not None and c.scale is not None
    u = _float(_first(ex, "si:valueExpandedMU", "si:uncertainty"))
    k = _float(ex.find("si:coverageFactor", _NS))
    p = _float(ex.find("si:coverageProbability", _NS))
    if not (math.isfinite(u) and u >= 0 and math.isfinite(k) and k > 0):
        raise _refuse(
            "dcc_no_uncertainty",
            _(
                "The result “%(q)s” (%(line)s) states no usable expanded uncertainty: U = "
                "%(u)s, k = %(k)s (U must be a number ≥ 0 and k a number > 0)."
            )
            % {"q": c.name, "line": _line(c.el), "u": u, "k": k},
        )
    return CalibrationDcc(
        certificate_number=number,
        issuer=issuer,
        calibrated_on=calibrated_on,
        due_on=due_on,
        quantity=c.name,
        unit=c.unit,
        value_deg=_float(c.real.find("si:value", _NS)) * c.scale,
        uncertainty_deg=u * c.scale,
        uncertainty_k=k,
        coverage_probability=p,
        item_ids=ids,
    )
