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
* the stated value, U and k: one angle result (:func:`dcc_results`) of the ``dcc:quantity``
  elements of ``dcc:measurementResult/dcc:results`` (at any depth, ``dcc:list`` included).

What an angle result is, in D-SI's terms
----------------------------------------
A ``dcc:quantity`` holds one D-SI element. dynerr reads four of them:

* ``si:real`` — one value (``si:value``) in one unit (``si:unit``), with an optional
  ``si:measurementUncertaintyUnivariate/si:expandedMU`` (``valueExpandedMU``,
  ``coverageFactor``, ``coverageProbability``) or the deprecated ``si:expandedUnc``
  (``uncertainty``, …): one result;
* ``si:realListXMLList`` — a calibration at several points written as space-separated lists:
  ``si:valueXMLList``, ``si:unitXMLList`` (one unit for all, or one per value) and
  ``si:measurementUncertaintyUnivariateXMLList/si:expandedMUXMLList`` (or the deprecated
  ``si:expandedUncXMLList``) with one U, k and p for all or one per value: one result per
  point;
* ``si:list`` — ``si:realList`` elements (``si:real`` elements with an optional
  ``si:listUnit`` and list-wide uncertainty), ``si:realListXMLList`` elements and nested
  lists: one result per value, in document order;
* ``si:hybrid`` — the same quantity in several units (``si:real`` or ``si:realListXMLList``
  elements side by side): read in the first that is an angle unit.

The quantity kind ``si:quantityTypeQUDT`` (QUDT's name, e.g. ``PlaneAngle``) and the
quantity's ``refType`` (e.g. ``basic_measuredValue``, ``basic_measurementError``) are read
and shown; the unit decides: a result is an angle when its unit is ``\\degree``,
``\\radian``, ``\\arcminute`` or ``\\arcsecond``, with ``\\deci``, ``\\centi``, ``\\milli``,
``\\micro`` or ``\\nano`` before it. A quantity whose name, ``refType`` or QUDT kind names an
angle (angle, inclination, tilt, roll, pitch, heel, trim, heading, azimuth; угол, крен,
дифферент, курс, наклон) but whose unit is not one of those is refused
(``dcc_unit_not_angle``, naming the element and its line): an angle standard's certificate
in any other unit is not converted.

Conversion to degrees (exact)
-----------------------------
1′ = (1/60)°, 1″ = (1/3600)°, 1 rad = (180/π)°, and the prefixes are exact powers of ten.
The value is converted from its decimal text in rational arithmetic (π to 50 digits), then
rounded once to the nearest double: the degrees stored are the double nearest the exact
conversion of what the DCC states.

Which result
------------
Each result has a key (:attr:`DccResult.key`): ``q<n>`` for the n-th quantity of the results
in document order, ``q<n>.<i>`` for its i-th point. With no key chosen, the one angle result
that states an expanded uncertainty is taken; several (a calibration at several points, or
several quantities with U): refused (:class:`DccAmbiguous`, code ``dcc_ambiguous``) with the
list of results, so the standards officer picks the point whose U the bench's budget uses —
a StandardCalibration states one value with one U, and which point of the range the bench
works at is the officer's call, not the reader's. A chosen key that is not an angle result
of the file: ``dcc_no_such_result``.

Every refusal is a ``ValidationError`` with a code of :data:`REFUSALS` and words (English and
Russian) that name the line or the element; the schema's own complaints keep their English
words inside the coded message (``dcc_invalid``).
"""

from __future__ import annotations

import calendar
import datetime as dt
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from fractions import Fraction

from django.core.exceptions import ValidationError
from django.utils.translation import gettext as _

from dynerr_web.core.dcc.schema import (
    DCC_NAMESPACE,
    DCC_VERSION,
    SI_NAMESPACE,
    NotXml,
    SchemaProblem,
    parse_xml,
    schema_problems,
)

__all__ = [
    "ANGLE_UNITS",
    "REFUSALS",
    "CalibrationDcc",
    "DccAmbiguous",
    "DccResult",
    "dcc_results",
    "degrees_per_unit",
    "read_calibration_dcc",
    "to_degrees",
]

_NS = {"dcc": DCC_NAMESPACE, "si": SI_NAMESPACE}

#: π to 50 significant digits: the radian's conversion is exact to far below a double's ulp.
_PI = Fraction(Decimal("3.1415926535897932384626433832795028841971693993751"))

#: D-SI angle units -> degrees per unit, exactly.
ANGLE_UNITS: dict[str, Fraction] = {
    "degree": Fraction(1),
    "radian": Fraction(180) / _PI,
    "arcminute": Fraction(1, 60),
    "arcsecond": Fraction(1, 3600),
}
_PREFIXES = {
    "deci": Fraction(1, 10),
    "centi": Fraction(1, 100),
    "milli": Fraction(1, 1000),
    "micro": Fraction(1, 10**6),
    "nano": Fraction(1, 10**9),
}
_UNIT = re.compile(r"^(?:\\(?P<prefix>[a-z]+))?\\(?P<base>[a-z]+)$")
_ANGLE_WORDS = re.compile(
    r"angle|inclin|tilt|roll|pitch|heel|trim|heading|azimuth"
    r"|угол|угл|крен|дифферент|курс|наклон",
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
    "dcc_list_mismatch",
    "dcc_ambiguous",
    "dcc_no_such_result",
    "dcc_no_uncertainty",
)

# The model's field lengths (StandardCalibration.certificate_number / issuer).
_MAX_NUMBER, _MAX_ISSUER = 100, 200


@dataclass(frozen=True)
class DccResult:
    """One angle result a DCC states: a value in degrees with, where stated, its expanded
    uncertainty U (degrees), coverage factor k and coverage probability p.

    ``key`` identifies it in its file (``q3``, ``q3.2``: quantity 3, point 2); ``result`` is
    the enclosing ``dcc:result``'s name, ``quantity`` the ``dcc:quantity``'s, ``ref_type`` its
    ``refType``, ``kind`` its ``si:quantityTypeQUDT`` (``""`` when not stated), ``element`` the
    D-SI element read, ``line`` its line, ``value``/``unit`` the value and unit as written.
    ``reference`` is the reference value of the same point, as written with its unit, when the
    same result states one (a ``refType`` ending in ``referenceValue``).
    """

    key: str
    result: str
    quantity: str
    ref_type: str
    kind: str
    element: str
    line: int | None
    value: str
    unit: str
    value_deg: float
    uncertainty_deg: float | None
    uncertainty_k: float | None
    coverage_probability: float | None
    reference: str = ""
    uncertainty: str = ""

    @property
    def label(self) -> str:
        """What the upload form lists: key, names, refType, value and U as written."""
        parts = [self.result, self.quantity] if self.result else [self.quantity]
        head = " / ".join(p for p in parts if p)
        extra = ", ".join(x for x in (self.ref_type, self.kind) if x)
        text = f"{self.key}: {head}" + (f" ({extra})" if extra else "")
        if self.reference:
            text += " — " + _("at %(r)s") % {"r": self.reference}
        text += f": {self.value} {self.unit}"
        if self.uncertainty_deg is not None:
            text += f", U = {self.uncertainty} {self.unit} (k = {self.uncertainty_k:g})"
        return text

    def to_dict(self) -> dict:
        return {
            "key": self.key,
            "label": self.label,
            "result": self.result,
            "quantity": self.quantity,
            "ref_type": self.ref_type,
            "quantity_kind": self.kind,
            "element": self.element,
            "line": self.line,
            "value": self.value,
            "unit": self.unit,
            "value_deg": self.value_deg,
            "uncertainty_deg": self.uncertainty_deg,
            "uncertainty_k": self.uncertainty_k,
            "coverage_probability": self.coverage_probability,
            "reference": self.reference,
            "uncertainty": self.uncertainty,
        }


@dataclass(frozen=True)
class CalibrationDcc:
    """What a calibration DCC states, in degrees.

    ``value_deg`` is the stated angle result (value, not a correction the bench applies);
    ``uncertainty_deg`` its expanded uncertainty U with coverage factor ``uncertainty_k`` at
    ``coverage_probability``; ``unit`` the D-SI unit as written; ``item_ids`` the item
    identifications (serial numbers and the like) the DCC names; ``result`` the result taken
    (its key says which when the DCC states several).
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
    result: DccResult | None = None


class DccAmbiguous(ValidationError):
    """``dcc_ambiguous``: the DCC states several angle results with an uncertainty;
    ``results`` lists them (the choices of the upload form and of the API)."""

    def __init__(self, message: str, results: list[DccResult]) -> None:
        super().__init__(message, code="dcc_ambiguous")
        self.results = results


def _unit_factor(unit: str) -> Fraction | None:
    m = _UNIT.match(unit.strip())
    if m is None or m["base"] not in ANGLE_UNITS:
        return None
    if m["prefix"] is None:
        return ANGLE_UNITS[m["base"]]
    if m["prefix"] not in _PREFIXES:
        return None
    return _PREFIXES[m["prefix"]] * ANGLE_UNITS[m["base"]]


def degrees_per_unit(unit: str) -> float | None:
    """Degrees per one ``unit`` (D-SI notation, e.g. ``\\milli\\radian``), None when the unit
    is not a plane angle dynerr converts."""
    f = _unit_factor(unit)
    return None if f is None else float(f)


def to_degrees(value: str, unit: str) -> float | None:
    """``value`` (a decimal as written in the DCC) in ``unit``, in degrees: the double nearest
    the exact conversion (see the module's text). None when the unit is not an angle or the
    value is not a finite decimal."""
    f = _unit_factor(unit)
    if f is None:
        return None
    try:
        exact = Fraction(Decimal(value.strip()))
    except (InvalidOperation, ValueError):
        return None
    return float(exact * f)


def _refuse(code: str, message: str) -> ValidationError:
    return ValidationError(f"{code}: {message}", code=code)


def _line(el: ET.Element | int | None) -> str:
    n = el if isinstance(el, int) or el is None else getattr(el, "sourceline", None)
    return _("line %(n)s") % {"n": n} if n is not None else "?"


def _local(el: ET.Element) -> str:
    """``si:realListXMLList`` for ``{https://ptb.de/si}realListXMLList``."""
    uri, _sep, name = el.tag[1:].partition("}")
    prefix = {DCC_NAMESPACE: "dcc", SI_NAMESPACE: "si"}.get(uri, "")
    return f"{prefix}:{name}" if prefix else name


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


def _number(text: str | None) -> float:
    try:
        return float((text or "").strip())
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


# -- the D-SI elements, as points ---------------------------------------------------------


@dataclass(frozen=True)
class _Point:
    """One value of a D-SI element as written: value, unit, and U, k, p (text or None)."""

    value: str
    unit: str
    u: str | None
    k: str | None
    p: str | None


@dataclass(frozen=True)
class _Read:
    """A D-SI element read: its points (one for si:real), kind, element and line."""

    element: ET.Element
    kind: str
    points: tuple[_Point, ...]


def _expanded(el: ET.Element | None) -> tuple[str | None, str | None, str | None]:
    """U, k, p of an ``si:expandedMU`` or ``si:expandedUnc`` (as text)."""
    if el is None:
        return None, None, None
    u = _first(el, "si:valueExpandedMU", "si:uncertainty")
    return (
        (u.text or "").strip() if u is not None else None,
        el.findtext("si:coverageFactor", None, _NS),
        el.findtext("si:coverageProbability", None, _NS),
    )


def _kind(el: ET.Element, *paths: str) -> str:
    for path in paths:
        text = el.findtext(path, None, _NS)
        if text is not None:
            return text.strip().rpartition("/")[2]
    return ""


def _real(el: ET.Element, *, list_unit: str = "", list_u=(None, None, None)) -> _Point:
    ex = _first(
        el,
        "si:measurementUncertaintyUnivariate/si:expandedMU",
        "si:measurementUncertaintyUnivaraite/si:expandedMU",  # D-SI's own spelling in si:list
        "si:expandedUnc",
    )
    u, k, p = _expanded(ex) if ex is not None else list_u
    unit = (el.findtext("si:unit", "", _NS) or "").strip() or list_unit
    return _Point((el.findtext("si:value", "", _NS) or "").strip(), unit, u, k, p)


def _spread(items: list[str], n: int, what: str, el: ET.Element) -> list[str]:
    """``items`` for each of ``n`` points: one for all, or one each; else refused."""
    if len(items) == n:
        return items
    if len(items) == 1:
        return items * n
    raise _refuse(
        "dcc_list_mismatch",
        _(
            "%(el)s (%(line)s) lists %(n)s values but %(m)s entries in %(what)s: give one for "
            "all or one per value."
        )
        % {"el": _local(el), "line": _line(el), "n": n, "m": len(items), "what": what},
    )


def _xml_list(el: ET.Element) -> _Read:
    values = (el.findtext("si:valueXMLList", "", _NS) or "").split()
    n = len(values)
    units = _spread((el.findtext("si:unitXMLList", "", _NS) or "").split(), n, "si:unitXMLList", el)
    ex = _first(
        el,
        "si:measurementUncertaintyUnivariateXMLList/si:expandedMUXMLList",
        "si:expandedUncXMLList",
    )
    us: list[str | None] = [None] * n
    ks: list[str | None] = [None] * n
    ps: list[str | None] = [None] * n
    if ex is not None:
        lists = (
            _first(ex, "si:valueExpandedMUXMLList", "si:uncertaintyXMLList"),
            ex.find("si:coverageFactorXMLList", _NS),
            ex.find("si:coverageProbabilityXMLList", _NS),
        )
        spread: list[list[str | None]] = []
        for got in lists:
            if got is None:
                spread.append([None] * n)
            else:
                spread.append(list(_spread((got.text or "").split(), n, _local(got), el)))
        us, ks, ps = spread
    points = tuple(_Point(values[i], units[i], us[i], ks[i], ps[i]) for i in range(n))
    return _Read(el, _kind(el, "si:quantityTypeQUDTXMLList"), points)


def _real_list(el: ET.Element) -> _Read:
    """An ``si:realList``: ``si:real`` elements with an optional list unit and U."""
    list_unit = (el.findtext("si:listUnit", "", _NS) or "").strip()
    ex = _first(
        el,
        "si:listMeasurementUncertaintyUnivariate/si:expandedMU",
        "si:listUnivariateUnc/si:expandedUnc",
    )
    list_u = _expanded(ex)
    points = tuple(_real(r, list_unit=list_unit, list_u=list_u) for r in el.findall("si:real", _NS))
    return _Read(el, _kind(el, "si:listQuantityTypeQUDT", "si:real/si:quantityTypeQUDT"), points)


def _si_list(el: ET.Element) -> _Read:
    """An ``si:list``: its ``si:realList``, ``si:realListXMLList`` and nested ``si:list``
    elements, their points one after the other (those in an angle unit, when some are)."""
    parts: list[_Read] = []
    for child in el:
        name = _local(child)
        if name == "si:realList":
            parts.append(_real_list(child))
        elif name == "si:realListXMLList":
            parts.append(_xml_list(child))
        elif name == "si:list":
            parts.append(_si_list(child))
    angle = [r for r in parts if _is_angle_read(r)] or parts
    kind = next((r.kind for r in angle if r.kind), "")
    return _Read(el, kind, tuple(p for r in angle for p in r.points))


def _reads(q: ET.Element) -> list[_Read]:
    """The D-SI elements of a ``dcc:quantity`` (several for an ``si:hybrid``)."""
    out = []
    for el in list(q) + [c for h in q.findall("si:hybrid", _NS) for c in h]:
        name = _local(el)
        if name == "si:real":
            out.append(_Read(el, _kind(el, "si:quantityTypeQUDT"), (_real(el),)))
        elif name == "si:realListXMLList":
            out.append(_xml_list(el))
        elif name == "si:list":
            out.append(_si_list(el))
    return out


def _is_angle_read(r: _Read) -> bool:
    return bool(r.points) and all(_unit_factor(p.unit) is not None for p in r.points)


def _u_deg(p: _Point, key: str, where: str) -> tuple[float | None, float | None, float | None]:
    """U (degrees), k, p of a point, None when no U is stated; a U or k that is not a
    positive number is refused."""
    if p.u is None:
        return None, None, None
    u = to_degrees(p.u, p.unit)
    k = _number(p.k)
    prob = _number(p.p)
    if u is None or not (math.isfinite(u) and u >= 0 and math.isfinite(k) and k > 0):
        raise _refuse(
            "dcc_no_uncertainty",
            _(
                "The result %(key)s (%(where)s) states no usable expanded uncertainty: U = "
                "%(u)s, k = %(k)s (U must be a number ≥ 0 and k a number > 0)."
            )
            % {"key": key, "where": where, "u": p.u, "k": p.k},
        )
    return u, k, prob if math.isfinite(prob) else None


def _quantities(root: ET.Element) -> list[tuple[ET.Element, ET.Element | None]]:
    """Each ``dcc:quantity`` of the results, with its ``dcc:result`` (document order)."""
    out: list[tuple[ET.Element, ET.Element | None]] = []
    for res in root.iterfind(".//dcc:measurementResult/dcc:results/dcc:result", _NS):
        for q in res.iterfind(".//dcc:quantity", _NS):
            out.append((q, res))
    return out


def _references(result: ET.Element | None, lang: str) -> list[str]:
    """The reference values of ``result``'s points as written (``"10 \\degree"``), from its
    quantity whose ``refType`` ends in ``referenceValue`` (the first with an angle unit)."""
    if result is None:
        return []
    for q in result.iterfind(".//dcc:quantity", _NS):
        if not any(t.endswith("referenceValue") for t in (q.get("refType") or "").split()):
            continue
        for r in _reads(q):
            if _is_angle_read(r):
                return [f"{p.value} {p.unit}" for p in r.points]
    return []


def dcc_results(root: ET.Element, lang: str = "") -> list[DccResult]:
    """Every angle result of the parsed DCC ``root`` (see the module's text), in document
    order, with or without an uncertainty.

    Raises
    ------
    ValidationError
        ``dcc_unit_not_angle`` (a quantity that names an angle, by its name, ``refType`` or
        QUDT kind, in a unit that is not one), ``dcc_list_mismatch`` (an XML list whose units
        or uncertainties do not match its values in number), ``dcc_no_uncertainty`` (a U or k
        that is not a positive number).
    """
    out: list[DccResult] = []
    for n, (q, res) in enumerate(_quantities(root), 1):
        name = _text(q.find("dcc:name", _NS), lang) or q.get("id") or _line(q)
        ref_type = (q.get("refType") or "").strip()
        reads = _reads(q)
        angle = [r for r in reads if _is_angle_read(r)]
        if not angle:
            kinds = " ".join(r.kind for r in reads)
            if _ANGLE_WORDS.search(f"{name} {ref_type} {kinds}"):
                el = reads[0].element if reads else q
                units = sorted({p.unit for r in reads for p in r.points}) or [_("no unit")]
                raise _refuse(
                    "dcc_unit_not_angle",
                    _(
                        "The result “%(q)s” (dcc:quantity, %(line)s; %(el)s, %(el_line)s) is "
                        "in %(unit)s, which is not a plane angle: an angle standard's result "
                        "must be in \\degree, \\radian, \\arcminute or \\arcsecond."
                    )
                    % {
                        "q": name,
                        "line": _line(q),
                        "el": _local(el),
                        "el_line": _line(el),
                        "unit": ", ".join(units),
                    },
                )
            continue
        r = angle[0]
        is_reference = any(t.endswith("referenceValue") for t in ref_type.split())
        refs = [] if is_reference else _references(res, lang)
        result_name = _text(res.find("dcc:name", _NS), lang) if res is not None else ""
        for i, p in enumerate(r.points, 1):
            key = f"q{n}" if len(r.points) == 1 else f"q{n}.{i}"
            where = f"{_local(r.element)}, {_line(r.element)}"
            value_deg = to_degrees(p.value, p.unit)
            assert value_deg is not None  # the unit is an angle; the schema checked the value
            u, k, prob = _u_deg(p, key, where)
            out.append(
                DccResult(
                    key=key,
                    result=result_name,
                    quantity=name,
                    ref_type=ref_type,
                    kind=r.kind,
                    element=_local(r.element),
                    line=getattr(r.element, "sourceline", None),
                    value=p.value,
                    unit=p.unit,
                    value_deg=value_deg,
                    uncertainty_deg=u,
                    uncertainty_k=k,
                    coverage_probability=prob,
                    reference=refs[i - 1] if len(refs) == len(r.points) and refs else "",
                    uncertainty=p.u or "",
                )
            )
    return out


def _choose(found: list[DccResult], choice: str) -> DccResult:
    with_u = [c for c in found if c.uncertainty_deg is not None]
    if choice:
        for c in found:
            if c.key == choice.strip():
                if c.uncertainty_deg is None:
                    break
                return c
        raise _refuse(
            "dcc_no_such_result",
            _(
                "The DCC states no angle result “%(key)s” with an uncertainty; its results "
                "are: %(names)s."
            )
            % {"key": choice, "names": "; ".join(c.label for c in with_u[:12]) or "—"},
        )
    if not found:
        raise _refuse(
            "dcc_no_angle",
            _(
                "The DCC states no angle result: no dcc:quantity of its measurement results is "
                "in \\degree, \\radian, \\arcminute or \\arcsecond."
            ),
        )
    if not with_u:
        c = found[0]
        raise _refuse(
            "dcc_no_uncertainty",
            _(
                "The result “%(q)s” (%(el)s, %(line)s) states no expanded uncertainty: "
                "si:expandedMU with U, the coverage factor k and the coverage probability is "
                "needed."
            )
            % {"q": c.quantity, "el": c.element, "line": _line(c.line)},
        )
    if len(with_u) > 1:
        raise DccAmbiguous(
            "dcc_ambiguous: "
            + _(
                "The DCC states %(n)s angle results with an uncertainty (a calibration at "
                "several points): choose the one whose U the bench uses — %(names)s."
            )
            % {"n": len(with_u), "names": "; ".join(c.label for c in with_u[:8])},
            with_u,
        )
    return with_u[0]


def _invalid(problems: list[SchemaProblem]) -> ValidationError:
    """``dcc_invalid``: the schema's complaints, each in our words (line, element) with the
    schema's own English text quoted."""
    items = []
    for p in problems:
        said = p.reason + (f", not {p.value!r}" if p.value else "")
        items.append(
            _("%(line)s, element %(path)s: the schema says “%(said)s”")
            % {"line": _line(p.line), "path": p.path or "?", "said": said}
        )
    return _refuse(
        "dcc_invalid",
        _("The file does not validate against the DCC %(v)s schema: %(e)s")
        % {"v": DCC_VERSION, "e": "; ".join(items)},
    )


def read_calibration_dcc(data: bytes, *, serial: str = "", result: str = "") -> CalibrationDcc:
    """The calibration a DCC states (see the module's text for where each field comes from).

    Parameters
    ----------
    data
        The DCC's bytes as uploaded.
    serial
        The standard's serial number; when given and the DCC identifies its items, one
        identification must equal it (case and surrounding space ignored).
    result
        The key of the result to take (:attr:`DccResult.key`) when the DCC states several.

    Raises
    ------
    ValidationError
        One of :data:`REFUSALS`: ``dcc_not_xml`` (with the line), ``dcc_invalid`` (the
        schema's first complaints with line and element path), ``dcc_too_long``,
        ``dcc_other_item``, ``dcc_no_due_date``, ``dcc_no_angle``, ``dcc_unit_not_angle``,
        ``dcc_list_mismatch``, ``dcc_ambiguous`` (a :class:`DccAmbiguous` listing the
        results), ``dcc_no_such_result``, ``dcc_no_uncertainty`` (also a U or k that is not
        a positive number). Each message starts with its code.
    """
    try:
        root = parse_xml(data)
    except NotXml as exc:
        raise _refuse(
            "dcc_not_xml", _("The file is not an XML document: %(e)s.") % {"e": exc}
        ) from None
    problems = schema_problems(root)
    if problems:
        raise _invalid(problems)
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
    found = dcc_results(root, lang)
    c = _choose(found, result)
    assert c.uncertainty_deg is not None and c.uncertainty_k is not None
    quantity = c.quantity
    if sum(1 for f in found if f.uncertainty_deg is not None) > 1:  # which point, said
        quantity = f"{c.quantity} [{c.key}]"
        if c.reference:
            quantity += " " + _("at %(r)s") % {"r": c.reference}
    return CalibrationDcc(
        certificate_number=number,
        issuer=issuer,
        calibrated_on=calibrated_on,
        due_on=due_on,
        quantity=quantity,
        unit=c.unit,
        value_deg=c.value_deg,
        uncertainty_deg=c.uncertainty_deg,
        uncertainty_k=c.uncertainty_k,
        coverage_probability=math.nan if c.coverage_probability is None else c.coverage_probability,
        item_ids=ids,
        result=c,
    )
