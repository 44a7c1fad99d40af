"""Read back the figures a dynerr DCC states (σ, U, k, the interval, the band σ, the verdict).

The reader looks for the ids and ``refType`` values :mod:`.build` writes; numbers are parsed
with ``float`` from their ``repr`` text, so they equal the stored doubles bit for bit.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

from django.core.exceptions import ValidationError
from django.utils.translation import gettext as _

from dynerr_web.core.dcc.schema import DCC_NAMESPACE, SI_NAMESPACE

from .build import CONFORMITY

__all__ = ["DCC_UNREADABLE", "DccFigures", "read_dcc"]

#: The error code of a document that is not a dynerr DCC.
DCC_UNREADABLE = "dcc_unreadable"
_NS = {"dcc": DCC_NAMESPACE, "si": SI_NAMESPACE}
_VERDICT = {v: k for k, v in CONFORMITY.items()}


@dataclass(frozen=True)
class DccFigures:
    """What a DCC states, in the stored vocabulary (verdicts ``pass`` … ``conditional_fail``).

    ``k`` is None when the DCC writes ``NaN`` (an uncertainty from the chi-square interval
    has no coverage factor); U, the interval, ``band_sigma_deg`` and the mean are None when
    the certificate does not state them.
    """

    number: str
    sigma_deg: float
    U_deg: float | None
    k: float | None
    coverage_probability: float | None
    interval_deg: tuple[float, float] | None
    mean_deg: float | None
    band_sigma_deg: float | None
    verdict: str
    criteria_verdicts: dict[str, str]
    #: ``{result id: (value, U or None, verdict or None)}`` of the type tests' checks
    #: (``typeTest<position>_<n>``); empty when the certificate froze none.
    type_test_checks: dict[str, tuple[float, float | None, str | None]] = field(
        default_factory=dict
    )


def _refuse(what: str) -> ValidationError:
    return ValidationError(
        _("This is not a DCC written by dynerr: %(w)s.") % {"w": what}, code=DCC_UNREADABLE
    )


def _one(root: ET.Element, path: str) -> ET.Element:
    el = root.find(path, _NS)
    if el is None:
        raise _refuse(_("%(p)s is missing") % {"p": path})
    return el


def _float(el: ET.Element, path: str) -> float:
    return float(_one(el, path).text or "nan")


def _verdict(el: ET.Element | None) -> str | None:
    if el is None:
        return None
    c = el.find(".//dcc:measurementMetaData/dcc:metaData/dcc:conformity", _NS)
    return _VERDICT.get((c.text or "").strip()) if c is not None else None


def read_dcc(data: bytes) -> DccFigures:
    """The figures of a DCC that :func:`.build.dcc_xml` wrote.

    Raises
    ------
    ValidationError
        ``dcc_unreadable``: not XML, or an element dynerr writes is missing.
    """
    try:
        root = ET.fromstring(data)  # noqa: S314 - the lab's own document, no DTD or entities
    except ET.ParseError as exc:
        raise _refuse(str(exc)) from exc
    number = (_one(root, ".//dcc:coreData/dcc:uniqueIdentifier").text or "").strip()
    sigma = _one(root, ".//dcc:quantity[@id='sigmaValue']")
    ex = sigma.find("si:real/si:measurementUncertaintyUnivariate/si:expandedMU", _NS)
    k = _float(ex, "si:coverageFactor") if ex is not None else math.nan
    values = root.find(".//dcc:quantity[@refType='dynerr_sigmaInterval']//si:valueXMLList", _NS)
    interval = None
    if values is not None:
        lo, hi = (float(x) for x in (values.text or "").split())
        interval = (lo, hi)
    mean = root.find(".//dcc:quantity[@id='meanValue']", _NS)
    band = root.find(".//dcc:quantity[@id='bandSigmaValue']", _NS)
    verdict = _one(root, ".//dcc:statement[@id='verdict']/dcc:conformity").text or ""
    criteria = {
        name: v
        for name, q in (("sigma", sigma), ("mean", mean), ("band_sigma", band))
        if (v := _verdict(q)) is not None
    }
    checks = {}
    for res in root.findall(".//dcc:result[@refType='dynerr_typeTestCheck']", _NS):
        q = _one(res, "dcc:data/dcc:quantity")
        u = q.find("si:real/si:measurementUncertaintyUnivariate/si:expandedMU", _NS)
        checks[res.get("id", "")] = (
            _float(q, "si:real/si:value"),
            _float(u, "si:valueExpandedMU") if u is not None else None,
            _verdict(q),
        )
    return DccFigures(
        number=number,
        sigma_deg=_float(sigma, "si:real/si:value"),
        U_deg=_float(ex, "si:valueExpandedMU") if ex is not None else None,
        k=None if math.isnan(k) else k,
        coverage_probability=_float(ex, "si:coverageProbability") if ex is not None else None,
        interval_deg=interval,
        mean_deg=_float(mean, "si:real/si:value") if mean is not None else None,
        band_sigma_deg=_float(band, "si:real/si:value") if band is not None else None,
        verdict=_VERDICT.get(verdict.strip(), verdict.strip()),
        criteria_verdicts=criteria,
        type_test_checks=checks,
    )
