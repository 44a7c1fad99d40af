"""A certificate's Digital Calibration Certificate (PTB DCC 3.3.0, D-SI 2.2.1) as XML bytes.

Built only from what the certificate froze: :class:`~..figures.CertificateFigures`, the stored
decision, the number, the issue and signing times, the signatory and the replaced number —
nothing is recomputed from the run. Every number is written with ``repr`` (the shortest
string that reads back as the same double), so :func:`.read.read_dcc` gives the stored
values bit for bit. Texts the lab wrote (names, addresses) are given as stored; dynerr's own
texts in Russian and English (``<dcc:content lang="ru">`` / ``lang="en"``).

What goes where (the ``id`` and ``refType`` attributes are what :mod:`.read` looks for):

* ``administrativeData``: ``dccSoftware`` (dynerr), ``coreData`` (country, languages, the
  number as ``uniqueIdentifier``, the order reference, received / test / issue dates, the
  replaced certificate), ``items`` (the device), ``calibrationLaboratory``, ``respPersons``
  (the signatory, main signer, and who prepared it), ``customer`` (the device's customer,
  else the laboratory itself), ``statements``: the decision rule (``id="decisionRule"``, norm
  ILAC-G8:09/2019, its declaration, the limits, guard band, U, k and the false-accept risk as
  D-SI data) and the overall verdict.
* ``measurementResults``: the method, the analysis software, the bench and its reference
  sensor (``measuringEquipments``), the bench motion and the recorded ambient conditions
  (``influenceConditions``), and one result per stated figure — σ of the dynamic error
  (``si:expandedMU``: U, k, coverage probability) with its 95 % interval, the mean error, σ
  in the tolerance's band when stated — each with the conformity statement of its criterion
  pointing (``refId``) at the decision rule; the raw logs' SHA-256 as metadata. When the
  certificate froze the device's type tests (``figures.type_tests``), one more
  ``measurementResult`` per test made (``id="typeTest<position>"``, ``refType``
  ``dynerr_typeTest``): its clause and edition as the method's ``norm``, one result per check
  (``id="typeTest<position>_<n>"``: the value with U, k = 2, and the check's conformity
  pointing at the statement ``typeTestRule``, ILAC-G8), the result's id and its raw files'
  SHA-256 as metadata.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterable

from django.conf import settings
from django.utils import timezone, translation

import analysis
from dynerr_web.core import wording
from dynerr_web.core.dcc.schema import DCC_NAMESPACE, DCC_VERSION, SI_NAMESPACE

from ..figures import CertificateFigures
from ..pdf.text import RULE_TEXT, VERDICT_TEXT
from ..pdf.typetests import test_name

__all__ = ["CONFORMITY", "DEGREE", "dcc_xml", "real_text"]

DCC = f"{{{DCC_NAMESPACE}}}"
SI = f"{{{SI_NAMESPACE}}}"
ET.register_namespace("dcc", DCC_NAMESPACE)
ET.register_namespace("si", SI_NAMESPACE)

#: D-SI notation of the units written.
DEGREE = r"\degree"
ONE = r"\one"
HERTZ = r"\hertz"
ENV_UNITS = {"temperature": r"\degreecelsius", "humidity": r"\percent", "supply_voltage": r"\volt"}
#: The stored verdict -> the DCC's conformity status (ILAC-G8's four outcomes).
CONFORMITY = {
    "pass": "pass",
    "conditional_pass": "conditionalPass",
    "conditional_fail": "conditionalFail",
    "fail": "fail",
}
#: Criterion name -> the id of its result.
RESULT_IDS = {"sigma": "sigma", "mean": "mean", "band_sigma": "bandSigma"}

_CRITERION_NAMES = {
    "sigma": ("σ динамической погрешности", "σ of the dynamic error"),
    "mean": ("Среднее значение погрешности", "Mean error"),
    "band_sigma": ("σ погрешности в заданной полосе частот", "σ of the error in the given band"),
}


#: The figures of a stored criterion the decision-rule statement states: (refType suffix,
#: the criterion's key, Russian, English, unit).
_CRITERION_ROWS = (
    ("limit", "limit", "предел L", "limit L", DEGREE),
    ("limitFactor", "k", "множитель k предела", "limit factor k", ONE),
    ("guardBand", "guard_band", "защитная полоса w", "guard band w", DEGREE),
    ("acceptanceLimit", "acceptance_limit", "предел приёмки", "acceptance limit", DEGREE),
    ("rejectionLimit", "rejection_limit", "предел отклонения", "rejection limit", DEGREE),
    ("uPlus", "u_plus", "U₊", "U₊", DEGREE),
    ("uMinus", "u_minus", "U₋", "U₋", DEGREE),
    ("falseAcceptRisk", "risk_false_accept", "риск ложного принятия", "false-accept risk", ONE),
    ("falseRejectRisk", "risk_false_reject", "риск ложного отклонения", "false-reject risk", ONE),
)


def real_text(value: float) -> str:
    """A double as D-SI writes it: ``repr`` (round-trip exact), NaN as ``NaN``.

    Raises
    ------
    ValueError
        The value is infinite (D-SI has no notation for it).
    """
    v = float(value)
    if math.isnan(v):
        return "NaN"
    if math.isinf(v):
        raise ValueError(f"an infinite value ({v!r}) cannot be written in D-SI")
    return repr(v)


def _sub(parent: ET.Element, tag: str, text: str | None = None, **attrs: str) -> ET.Element:
    el = ET.SubElement(parent, DCC + tag, {k: v for k, v in attrs.items() if v})
    if text is not None:
        el.text = text
    return el


def _text(parent: ET.Element, tag: str, ru: str, en: str | None = None, **attrs) -> ET.Element:
    """A ``textType`` / ``richContentType``: Russian and English, or one text as given
    (``en=None``: a name the lab wrote, in no particular language)."""
    el = _sub(parent, tag, **attrs)
    if en is None:
        _sub(el, "content", ru or "—")
    else:
        _sub(el, "content", ru, lang="ru")
        _sub(el, "content", en, lang="en")
    return el


def _real(
    parent: ET.Element,
    value: float,
    unit: str,
    *,
    label: str = "",
    expanded: tuple[float, float | None, float] | None = None,
    standard: float | None = None,
) -> ET.Element:
    """``si:real``; ``expanded`` = (U, k, coverage probability), k None written ``NaN``."""
    el = ET.SubElement(parent, SI + "real")
    if label:
        ET.SubElement(el, SI + "label").text = label
    ET.SubElement(el, SI + "value").text = real_text(value)
    ET.SubElement(el, SI + "unit").text = unit
    if expanded is not None:
        u, k, p = expanded
        mu = ET.SubElement(el, SI + "measurementUncertaintyUnivariate")
        ex = ET.SubElement(mu, SI + "expandedMU")
        ET.SubElement(ex, SI + "valueExpandedMU").text = real_text(u)
        ET.SubElement(ex, SI + "coverageFactor").text = real_text(math.nan if k is None else k)
        ET.SubElement(ex, SI + "coverageProbability").text = real_text(p)
    elif standard is not None:
        mu = ET.SubElement(el, SI + "measurementUncertaintyUnivariate")
        st = ET.SubElement(mu, SI + "standardMU")
        ET.SubElement(st, SI + "valueStandardMU").text = real_text(standard)
    return el


def _quantity(parent, ref_type: str, ru: str, en: str, *, qid: str = "", **real) -> ET.Element:
    q = _sub(parent, "quantity", refType=ref_type, id=qid)
    _text(q, "name", ru, en)
    _real(q, **real)
    return q


def _interval(parent, ref_type: str, lo: float, hi: float, ru: str, en: str) -> ET.Element:
    """A 95 % interval as ``si:realListXMLList`` (lower, upper)."""
    q = _sub(parent, "quantity", refType=ref_type)
    _text(q, "name", ru, en)
    lst = ET.SubElement(q, SI + "realListXMLList")
    ET.SubElement(lst, SI + "labelXMLList").text = "intervalMin intervalMax"
    ET.SubElement(lst, SI + "valueXMLList").text = f"{real_text(lo)} {real_text(hi)}"
    ET.SubElement(lst, SI + "unitXMLList").text = f"{DEGREE} {DEGREE}"
    return q


def _location(parent: ET.Element, tag: str, address: str, country: str | None) -> None:
    loc = _sub(parent, tag)
    if country:
        _sub(loc, "countryCode", country)
    if address.strip() or not country:
        _text(loc, "further", address.strip() or "—")


def _contact(parent, tag: str, name: str, address: str, *, country=None, email="") -> None:
    c = _sub(parent, tag)
    _text(c, "name", name)
    if email:
        _sub(c, "eMail", email)
    _location(c, "location", address, country)


def _email(contact: str) -> str:
    """The e-mail address in a frozen contact ("Kari Nordmann, kari@example.org"), or ""."""
    m = re.search(r"[^\s,;<>()]+@[^\s,;<>()]+", contact)
    return m.group(0) if m else ""


def _both(fn) -> tuple[str, str]:
    out = []
    for lang in ("ru", "en"):
        with translation.override(lang):
            out.append(str(fn()))
    return out[0], out[1]


def _ident(parent, issuer: str, value: str, ru: str, en: str) -> None:
    if not str(value or "").strip():
        return
    i = _sub(parent, "identification")
    _sub(i, "issuer", issuer)
    _sub(i, "value", str(value).strip())
    _text(i, "name", ru, en)


def _criteria(decision: dict) -> dict[str, dict]:
    return {c["name"]: c for c in decision.get("criteria", ())}


def _sigma_uncertainty(
    f: CertificateFigures,
) -> tuple[tuple[float, float | None, float] | None, tuple[float, float] | None]:
    """((U, k, coverage probability), (lo, hi)) of σ as the certificate states them: the
    budget's U = k·u_c and its coverage interval, else U = σ_hi − σ of the 95 % chi-square
    interval (no coverage factor: k None); None for what the record does not state."""
    unc = f.uncertainty
    budget = unc.budget if unc is not None and unc.basis == "budget" else None
    if budget and budget.get("interval_deg") and budget.get("U_deg") is not None:
        lo, hi = budget["interval_deg"]
        return (budget["U_deg"], budget.get("k"), budget.get("coverage") or 0.95), (lo, hi)
    lo, hi = f.result.sigma_ci95_deg
    interval = (lo, hi) if lo is not None and hi is not None else None
    if unc is not None and unc.U_deg is not None:
        return (unc.U_deg, None, 0.95), interval
    if hi is not None:
        return (hi - f.result.sigma_deg, None, 0.95), interval
    return None, interval


def _hertz_list(parent: ET.Element, ref_type: str, ru: str, en: str, edges) -> None:
    """A frequency band [f1, f2], Hz, as ``si:realListXMLList`` (left out if an edge is
    not stated)."""
    f1, f2 = edges
    if f1 is None or f2 is None:
        return
    q = _sub(parent, "quantity", refType=ref_type)
    _text(q, "name", ru, en)
    lst = ET.SubElement(q, SI + "realListXMLList")
    ET.SubElement(lst, SI + "valueXMLList").text = f"{real_text(f1)} {real_text(f2)}"
    ET.SubElement(lst, SI + "unitXMLList").text = f"{HERTZ} {HERTZ}"


def _software(parent, f: CertificateFigures) -> None:
    sw = _sub(parent, "dccSoftware")
    s = _sub(sw, "software")
    _text(s, "name", "dynerr")
    _sub(s, "release", analysis.__version__)
    _sub(s, "type", "application")
    _text(
        s,
        "description",
        "Система испытаний навигационных приборов в динамическом режиме",
        "Dynamic-mode error testing of marine navigation devices",
    )


def _core(parent, cert, f: CertificateFigures, country: str) -> None:
    core = _sub(parent, "coreData")
    _sub(core, "countryCodeISO3166_1", country)
    for lang in ("ru", "en"):
        _sub(core, "usedLangCodeISO639_1", lang)
    for lang in ("ru", "en"):
        _sub(core, "mandatoryLangCodeISO639_1", lang)
    _sub(core, "uniqueIdentifier", cert.number)
    ids = ET.Element(DCC + "identifications")
    if f.customer is not None:
        _ident(ids, "customer", f.customer.order_reference, "Номер заказа", "Order reference")
    _ident(ids, "calibrationLaboratory", str(f.run.id), "Номер испытания", "Test run number")
    if len(ids):
        core.append(ids)
    if f.device.received_on:
        _sub(core, "receiptDate", f.device.received_on[:10])
    tested = f.run.tested_at[:10]
    _sub(core, "beginPerformanceDate", tested)
    _sub(core, "endPerformanceDate", tested)
    _sub(core, "performanceLocation", "laboratory")
    _sub(core, "issueDate", timezone.localdate(cert.issued_at).isoformat())
    sup = cert.supersedes
    if sup is not None and sup.number:
        rep = _sub(core, "reportAmendedSubstituted")
        _sub(rep, "typeOfChange", "substituted")
        _sub(rep, "replacedUniqueIdentifier", sup.number)


def _items(parent, f: CertificateFigures) -> None:
    d = f.device
    items = _sub(parent, "items")
    item = _sub(items, "item", id="device")
    ru, en = _both(lambda: wording.type_name_text(d.type, d.kind))
    _text(item, "name", ru, en)
    if d.firmware:
        sw = _sub(item, "installedSoftwares")
        s = _sub(sw, "software")
        _text(s, "name", "Встроенное ПО", "Firmware")
        _sub(s, "release", d.firmware)
        _sub(s, "type", "firmware")
    if d.manufacturer.strip():
        m = _sub(item, "manufacturer")
        _text(m, "name", d.manufacturer)
    if d.model.strip():
        _sub(item, "model", d.model.strip())
    ids = _sub(item, "identifications")
    _ident(ids, "manufacturer", d.serial or "—", "Заводской номер", "Serial number")
    _ident(ids, "calibrationLaboratory", str(d.id), "Номер в реестре", "Register number")
    _ident(ids, "customer", d.batch, "Партия", "Batch")


def _lab(parent, f: CertificateFigures, country: str) -> None:
    lab = _sub(parent, "calibrationLaboratory")
    acc = f.accreditation
    if acc is not None and acc.number.strip():
        _sub(lab, "calibrationLaboratoryCode", acc.number.strip())
    _contact(lab, "contact", f.lab.name, f.lab.address, country=country)


def _persons(parent, cert, f: CertificateFigures) -> None:
    persons = _sub(parent, "respPersons")
    signer = _sub(persons, "respPerson", id="signatory")
    p = _sub(signer, "person")
    _text(p, "name", cert.signed_name)
    function = f.signatory.function if f.signatory is not None else ""
    if function.strip():
        _sub(signer, "role", " ".join(function.split()))
    _sub(signer, "mainSigner", "true")
    _sub(signer, "cryptElectronicSignature", "true")
    prepared = cert.prepared_by.get_full_name() or cert.prepared_by.get_username()
    prep = _sub(persons, "respPerson", id="preparer")
    _text(_sub(prep, "person"), "name", prepared)
    _text(prep, "description", "Подготовил(а) сертификат", "Prepared the certificate")


def _customer(parent, f: CertificateFigures, country: str) -> None:
    c = f.customer
    if c is None:
        _contact(parent, "customer", f.lab.name, f.lab.address, country=country)
    else:
        _contact(parent, "customer", c.name, c.address, email=_email(c.contact))


def _rule_statement(parent, cert, f: CertificateFigures) -> None:
    d = cert.decision
    rule = d.get("rule") or f.tolerance.rule
    st = _sub(parent, "statement", id="decisionRule", refType="dynerr_decisionRule")
    _text(st, "name", "Правило принятия решения", "Decision rule")
    _sub(st, "norm", "ILAC-G8:09/2019")
    _sub(st, "reference", "JCGM 106:2012")
    ru, en = RULE_TEXT.get(rule, (rule, rule))
    tol = f.tolerance
    _text(
        st,
        "declaration",
        f"Допуск «{tol.name}»: {ru}; предел L относится к k·σ, k = {real_text(tol.k)}. "
        f"Модель риска: {d.get('risk_model') or '—'}.",
        f"Tolerance “{tol.name}”: {en}; the limit L applies to k·σ, k = {real_text(tol.k)}. "
        f"Risk model: {d.get('risk_model') or '—'}.",
    )
    data = _sub(st, "data")
    for c in d.get("criteria", ()):
        ru_n, en_n = _CRITERION_NAMES.get(c["name"], (c["name"], c["name"]))
        key = RESULT_IDS.get(c["name"], c["name"])
        for ref, stored, r_ru, r_en, unit in _CRITERION_ROWS:
            if c.get(stored) is not None:
                _quantity(
                    data,
                    f"dynerr_{ref}",
                    f"{ru_n}: {r_ru}",
                    f"{en_n}: {r_en}",
                    qid=f"{key}_{ref}",
                    value=c[stored],
                    unit=unit,
                )
    expanded, _interval_deg = _sigma_uncertainty(f)
    if _criteria(d).get("sigma") and expanded is not None:
        u, k, p = expanded
        _quantity(
            data, "dynerr_expandedUncertainty", "σ: расширенная неопределённость U",
            "σ: expanded uncertainty U", value=u, unit=DEGREE,
        )  # fmt: skip
        if k is not None:
            _quantity(
                data, "dynerr_coverageFactor", "σ: коэффициент охвата k",
                "σ: coverage factor k", value=k, unit=ONE,
            )  # fmt: skip
        _quantity(
            data, "dynerr_coverageProbability", "σ: вероятность охвата",
            "σ: coverage probability", value=p, unit=ONE,
        )  # fmt: skip
    if d.get("risk_false_accept") is not None:
        _quantity(
            data, "dynerr_totalFalseAcceptRisk", "Риск ложного принятия прибора (сумма)",
            "False-accept risk of the device (sum)", value=d["risk_false_accept"], unit=ONE,
        )  # fmt: skip
    if not len(data):
        st.remove(data)


def _verdict_statement(parent, cert) -> None:
    verdict = cert.decision.get("verdict") or cert.verdict
    st = _sub(parent, "statement", id="verdict", refId="decisionRule", refType="dynerr_verdict")
    _text(st, "name", "Заключение о соответствии", "Statement of conformity")
    ru, en = VERDICT_TEXT.get(verdict, (verdict, verdict))
    _text(st, "declaration", ru, en)
    if verdict in CONFORMITY:
        _sub(st, "conformity", CONFORMITY[verdict])


def _validation_statement(parent, f: CertificateFigures) -> None:
    """The software validation report in force at signing (ISO/IEC 17025 §7.11), when the
    certificate stored one (signed since issue 22 item 3)."""
    v = f.validation
    if v is None:
        return
    st = _sub(parent, "statement", id="softwareValidation", refType="dynerr_softwareValidation")
    _text(st, "name", "Валидация программного обеспечения", "Software validation")
    if v.number:
        _text(
            st,
            "declaration",
            f"Действующий отчёт о валидации {v.number}, SHA-256 {v.sha256}",
            f"Validation report in force {v.number}, SHA-256 {v.sha256}",
        )
    else:
        _text(
            st,
            "declaration",
            "Нет действующего отчёта о валидации ПО",
            "No software validation report in force",
        )


#: The units a type test's check is stated in (:mod:`analysis.typetests`) in D-SI.
TYPE_TEST_UNITS = {
    "deg": DEGREE,
    "s": r"\second",
    "Hz": HERTZ,
    "deg/s": r"\degree\second\tothe{-1}",
    "": ONE,
}


def _type_test_statement(parent, f: CertificateFigures) -> None:
    """The decision rules of the type tests (ILAC-G8; each check's rule is its test's)."""
    tt = f.type_tests
    if tt is None or not any(t.checks for t in tt.tests):
        return
    st = _sub(parent, "statement", id="typeTestRule", refType="dynerr_typeTestRule")
    _text(st, "name", "Правило принятия решения типовых испытаний", "Type tests: decision rule")
    _sub(st, "norm", "ILAC-G8:09/2019")
    rules = sorted({t.rule for t in tt.tests if t.checks})
    _text(
        st,
        "declaration",
        "; ".join(RULE_TEXT.get(r, (r, r))[0] for r in rules)
        + "; U — расширенная неопределённость, k = 2",
        "; ".join(RULE_TEXT.get(r, (r, r))[1] for r in rules)
        + "; U is the expanded uncertainty, k = 2",
    )


def _type_test_measurements(mrs, f: CertificateFigures) -> None:
    """One ``measurementResult`` per type test made (see the module's notes)."""
    tt = f.type_tests
    if tt is None:
        return
    for t in tt.tests:
        if t.result_id is None or not t.checks:
            continue
        mr = _sub(mrs, "measurementResult", id=f"typeTest{t.position}", refType="dynerr_typeTest")
        ru, en = test_name(t.test)
        _text(mr, "name", f"Типовое испытание: {ru}", f"Type test: {en}")
        ums = _sub(mr, "usedMethods")
        um = _sub(ums, "usedMethod", refType="dynerr_typeTestClause")
        _text(um, "name", f"{t.standard} {t.clause}".strip() or t.preset)
        rule_ru, rule_en = RULE_TEXT.get(t.rule, (t.rule, t.rule))
        _text(um, "description", f"Пресет {t.preset}; {rule_ru}", f"Preset {t.preset}; {rule_en}")
        _sub(um, "norm", t.clause_text)
        if t.lab_clause.strip():
            _sub(um, "reference", " ".join(t.lab_clause.split()))
        results = _sub(mr, "results")
        for n, c in enumerate(t.checks, start=1):
            name = c.name + (f" ({c.band})" if c.band else "")
            r = _sub(
                results, "result", id=f"typeTest{t.position}_{n}", refType="dynerr_typeTestCheck"
            )
            _text(r, "name", name, name)
            data = _sub(r, "data")
            q = _sub(data, "quantity", refType="dynerr_typeTestValue")
            _text(q, "name", name, name)
            _real(
                q,
                math.nan if c.value is None else c.value,
                TYPE_TEST_UNITS.get(c.unit, ONE),
                label=c.source,
                expanded=None if c.U is None else (c.U, 2.0, 0.95),
            )
            if c.verdict in CONFORMITY:
                meta = _sub(q, "measurementMetaData")
                md = _sub(meta, "metaData", refId="typeTestRule", refType="basic_conformity")
                v_ru, v_en = VERDICT_TEXT[c.verdict]
                limit = (
                    "—" if c.limit is None else f"{'≥' if c.sense == 'min' else '≤'} {c.limit!r}"
                )
                _text(md, "declaration", f"{v_ru}; допуск {limit}", f"{v_en}; limit {limit}")
                _sub(md, "conformity", CONFORMITY[c.verdict])
        meta = _sub(mr, "measurementMetaData")
        md = _sub(meta, "metaData", refType="dynerr_typeTestResult")
        _text(md, "name", f"Результат № {t.result_id}", f"Result no. {t.result_id}")
        _text(md, "description", f"{t.made_on or '—'}, dynerr {t.analysis_version or '—'}")
        for raw in t.raw_files:
            md = _sub(meta, "metaData", refType="dynerr_rawFile")
            _text(md, "name", raw.name)
            _text(md, "description", f"{raw.role}, {raw.size} B, SHA-256 {raw.sha256}")


def _administrative(root, cert, f: CertificateFigures, country: str) -> None:
    adm = _sub(root, "administrativeData")
    _software(adm, f)
    _core(adm, cert, f, country)
    _items(adm, f)
    _lab(adm, f, country)
    _persons(adm, cert, f)
    _customer(adm, f, country)
    sts = _sub(adm, "statements")
    _rule_statement(sts, cert, f)
    _verdict_statement(sts, cert)
    _validation_statement(sts, f)
    _type_test_statement(sts, f)


def _methods(parent, f: CertificateFigures) -> None:
    m = f.method
    methods = _sub(parent, "usedMethods")
    um = _sub(methods, "usedMethod", id="method", refType="dynerr_method")
    kind = f.run.method or "spectral"
    _text(um, "name", f"Оценка σ, метод {kind}", f"Estimate of σ, method {kind}")
    details = ", ".join(
        x for x in (m.estimator, m.window, f"ν = {real_text(m.dof)}" if m.dof else None) if x
    )
    _text(um, "description", details or "—")
    if m.reference.strip():
        _sub(um, "reference", " ".join(m.reference.split()))


def _equipment(parent, f: CertificateFigures) -> None:
    b = f.bench
    eq = _sub(parent, "measuringEquipments")
    bench = _sub(eq, "measuringEquipment", id="bench", refType="dynerr_bench")
    _text(bench, "name", b.name)
    _text(bench, "description", f"Стенд, ось {b.axis}", f"Motion bench, axis {b.axis}")
    ids = _sub(bench, "identifications")
    _ident(ids, "calibrationLaboratory", b.code, "Код стенда", "Bench code")
    _ident(ids, "other", b.calibration_certificate, "Свидетельство о калибровке",
           "Calibration certificate")  # fmt: skip
    if not len(ids):
        bench.remove(ids)
    if b.reference_sensor.strip():
        ref = _sub(eq, "measuringEquipment", id="referenceSensor", refType="dynerr_reference")
        _text(ref, "name", b.reference_sensor)
        _text(ref, "description", "Эталонный датчик стенда", "The bench's reference sensor")


def _conditions(parent, f: CertificateFigures) -> None:
    conds = _sub(parent, "influenceConditions")
    p = f.profile
    motion = _sub(conds, "influenceCondition", id="motion", refType="dynerr_motion")
    _text(motion, "name", f"Качка стенда: {p.name}", f"Bench motion: {p.name}")
    data = _sub(motion, "data")
    if p.sigma_deg is not None:
        _quantity(
            data, "dynerr_motionSigma", "σ качки", "σ of the motion", value=p.sigma_deg, unit=DEGREE
        )
    _hertz_list(data, "dynerr_motionBand", "Полоса частот качки", "Motion frequency band",
                p.band_hz)  # fmt: skip
    for row in f.environment.items if f.environment is not None else ():
        if row.value is None or row.name not in ENV_UNITS:
            continue
        c = _sub(conds, "influenceCondition", refType=f"dynerr_{row.name}")
        _text(c, "name", row.label)
        _quantity(_sub(c, "data"), f"dynerr_{row.name}", row.label, row.label,
                  value=row.value, unit=ENV_UNITS[row.name])  # fmt: skip


def _conformity(q: ET.Element, criterion: dict | None) -> None:
    """The criterion's verdict on a quantity, pointing at the decision rule."""
    if criterion is None or criterion.get("verdict") not in CONFORMITY:
        return
    meta = _sub(q, "measurementMetaData")
    md = _sub(meta, "metaData", refId="decisionRule", refType="basic_conformity")
    ru, en = VERDICT_TEXT[criterion["verdict"]]
    _text(md, "declaration", ru, en)
    _sub(md, "conformity", CONFORMITY[criterion["verdict"]])


def _result(parent, rid: str, ru: str, en: str) -> ET.Element:
    r = _sub(parent, "result", id=rid, refType=f"dynerr_{rid}")
    _text(r, "name", ru, en)
    return _sub(r, "data")


def _results(parent, cert, f: CertificateFigures) -> None:
    crit = _criteria(cert.decision)
    res = f.result
    results = _sub(parent, "results")
    data = _result(results, "sigma", *_CRITERION_NAMES["sigma"])
    expanded, interval = _sigma_uncertainty(f)
    q = _quantity(data, "dynerr_sigma", *_CRITERION_NAMES["sigma"], qid="sigmaValue",
                  value=res.sigma_deg, unit=DEGREE, expanded=expanded)  # fmt: skip
    _conformity(q, crit.get("sigma"))
    if interval is not None:
        _interval(data, "dynerr_sigmaInterval", *interval,
                  "Интервал охвата σ", "Coverage interval of σ")  # fmt: skip
    if res.mean_deg is not None:
        data = _result(results, "mean", *_CRITERION_NAMES["mean"])
        q = _quantity(data, "dynerr_mean", *_CRITERION_NAMES["mean"], qid="meanValue",
                      value=res.mean_deg, unit=DEGREE, standard=res.mean_u_deg)  # fmt: skip
        _conformity(q, crit.get("mean"))
        if res.mean_ci95_deg is not None:
            _interval(data, "dynerr_meanInterval", *res.mean_ci95_deg,
                      "95 % интервал среднего", "95 % interval of the mean")  # fmt: skip
    band = res.band
    if band and band.get("sigma_deg") is not None:
        data = _result(results, "bandSigma", *_CRITERION_NAMES["band_sigma"])
        ci = band.get("ci95_deg") or (None, None)
        expanded = (ci[1] - band["sigma_deg"], None, 0.95) if ci[1] is not None else None
        q = _quantity(data, "dynerr_bandSigma", *_CRITERION_NAMES["band_sigma"],
                      qid="bandSigmaValue", value=band["sigma_deg"], unit=DEGREE,
                      expanded=expanded)  # fmt: skip
        _conformity(q, crit.get("band_sigma"))
        if ci[0] is not None and ci[1] is not None:
            _interval(data, "dynerr_bandSigmaInterval", ci[0], ci[1],
                      "95 % интервал σ в полосе", "95 % interval of σ in the band")  # fmt: skip
        _hertz_list(data, "dynerr_band", "Полоса частот", "Frequency band",
                    (band.get("f1_hz"), band.get("f2_hz")))  # fmt: skip


def _raw_files(parent, raw_files: Iterable) -> None:
    files = list(raw_files)
    if not files:
        return
    meta = _sub(parent, "measurementMetaData")
    for r in files:
        md = _sub(meta, "metaData", refType="dynerr_rawFile")
        _text(md, "name", r.name)
        _text(md, "description", f"{r.role}, {r.size} B, SHA-256 {r.sha256}")


def _measurement(root, cert, f: CertificateFigures) -> None:
    mrs = _sub(root, "measurementResults")
    mr = _sub(mrs, "measurementResult", id="dynamicError", refType="dynerr_dynamicError")
    _text(mr, "name", "Погрешность в динамическом режиме", "Error in the dynamic mode")
    _methods(mr, f)
    us = _sub(mr, "usedSoftware")
    s = _sub(us, "software")
    _text(s, "name", "dynerr analysis")
    _sub(s, "release", f.method.analysis_version or "—")
    _sub(s, "type", "application")
    _equipment(mr, f)
    _conditions(mr, f)
    _results(mr, cert, f)
    _raw_files(mr, f.raw_files)
    _type_test_measurements(mrs, f)


def dcc_xml(certificate) -> bytes:
    """The DCC of a numbered certificate (issued, or being signed), as UTF-8 XML bytes.

    Parameters
    ----------
    certificate : Certificate
        With ``number``, ``issued_at``, ``signed_name`` and the frozen ``figures`` and
        ``decision`` (what :func:`..services.certificate_sign` sets before the PDF).

    Raises
    ------
    ValueError
        The certificate has no number yet (a draft), or a stated value is infinite.
    """
    if not certificate.number or certificate.issued_at is None:
        raise ValueError("a DCC is made for a numbered certificate only")
    f = CertificateFigures.from_dict(certificate.figures)
    country = settings.LAB_COUNTRY_CODE
    root = ET.Element(DCC + "digitalCalibrationCertificate", {"schemaVersion": DCC_VERSION})
    _administrative(root, certificate, f, country)
    _measurement(root, certificate, f)
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)
