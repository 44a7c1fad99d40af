"""Wording, in the user's language, of texts the analysis and the system write in English.

:mod:`analysis` writes English sentences (the command line prints them, the stored results and
the audit trail keep them byte for byte). The pages word them here from their values: the
motion check's verdict, how the motion band was chosen, the spectral window's name, the
system's audit reasons and the standard device-type names. What is not
recognised is shown as written; in English every text is shown as stored.
"""

from __future__ import annotations

import re

from django.utils.translation import get_language, pgettext
from django.utils.translation import gettext as _

from .findings import _n

__all__ = [
    "audit_reason_text",
    "device_type_name",
    "log_format_text",
    "motion_band_source_text",
    "motion_check_text",
    "signature_meaning_text",
    "type_name_text",
    "unit_text",
    "window_name",
]


def _english() -> bool:
    return (get_language() or "en").split("-")[0] == "en"


def _num(text: str, digits: int = 4) -> str:
    """A number the analysis printed, in the active locale (kept as written if it is not one)."""
    try:
        return _n(float(text), digits)
    except ValueError:
        return text


def _db(text: str) -> str:
    """A level in dB with its sign (``+0.12``, ``−3``)."""
    try:
        v = float(text)
    except ValueError:
        return text
    sign = "−" if text.strip().startswith("-") else "+"  # as printed (−0.00 stays −0)
    return sign + _n(abs(v), 3)


# ---- the bench's motion check (analysis.program.check_motion) ------------------------------

_F = r"[0-9][0-9.e+\-]*?"
_WHERE = (
    rf"(?P<lo>{_F})-(?P<hi>{_F}) Hz at (?P<db>[+\-][0-9.]+) dB"
    rf"(?: \(a weak band, (?P<pct>[0-9.e+\-]+) % of the target variance, merged into "
    rf"(?P<mlo>{_F})-(?P<mhi>{_F}) Hz at (?P<mdb>[+\-][0-9.]+) dB\))?"
)
_MOTION = {
    "ok": re.compile(
        rf"motion matches the target: worst band {_WHERE} \(alarm (?P<alarm>[0-9.]+) dB, "
        r"abort (?P<abort>[0-9.]+) dB\); total (?P<total>[+\-][0-9.]+) dB"
    ),
    "alarm": re.compile(
        rf"ALARM: band {_WHERE} is beyond the alarm level (?P<alarm>[0-9.]+) dB; the run is "
        r"valid but the bench's reproduction should be checked"
    ),
    "abort": re.compile(
        rf"ABORT: band {_WHERE} is beyond the abort level (?P<abort>[0-9.]+) dB; the run is "
        r"invalid"
    ),
}


def _where(m: re.Match) -> str:
    text = _("%(lo)s–%(hi)s Hz at %(db)s dB") % {
        "lo": _num(m["lo"]),
        "hi": _num(m["hi"]),
        "db": _db(m["db"]),
    }
    if m["pct"] is not None:
        text += " " + _(
            "(a weak band, %(pct)s %% of the target variance, merged into %(lo)s–%(hi)s Hz at "
            "%(db)s dB)"
        ) % {
            "pct": _num(m["pct"], 2),
            "lo": _num(m["mlo"]),
            "hi": _num(m["mhi"]),
            "db": _db(m["mdb"]),
        }
    return text


def motion_check_text(message: str | None) -> str:
    """The motion check's message (:func:`analysis.program.check_motion`) in the active
    language, worded from the numbers it holds; as written when it is not recognised."""
    text = str(message or "")
    if _english() or not text:
        return text
    for status, pattern in _MOTION.items():
        m = pattern.fullmatch(text)
        if m is None:
            continue
        if status == "ok":
            return _(
                "the motion matches the target: the worst band %(where)s (alarm %(alarm)s dB, "
                "abort %(abort)s dB); in total %(total)s dB"
            ) % {
                "where": _where(m),
                "alarm": _num(m["alarm"]),
                "abort": _num(m["abort"]),
                "total": _db(m["total"]),
            }
        if status == "alarm":
            return _(
                "ALARM: the band %(where)s is beyond the alarm level %(alarm)s dB; the run is "
                "valid, but the bench's reproduction should be checked"
            ) % {"where": _where(m), "alarm": _num(m["alarm"])}
        return _(
            "ABORT: the band %(where)s is beyond the abort level %(abort)s dB; the run is invalid"
        ) % {"where": _where(m), "abort": _num(m["abort"])}
    return text


# ---- how the motion band was chosen (analysis.spectral: a summary's motion_band_source) -----

_GIVEN_WIDENED = re.compile(
    rf"given (?P<lo>{_F})–(?P<hi>{_F}) Hz, widened by (?P<k>[0-9.]+) resolution bandwidths "
    r"for the estimate's leakage"
)
_ESTIMATED = re.compile(
    r"estimated: where the reference's (?P<method>[\w\-]+) PSD is within (?P<db>[0-9.]+) dB "
    r"of its peak, above (?P<k>[0-9.]+) resolution bandwidths \((?P<f>[0-9.e+\-]+) Hz\)"
    r"(?P<widened>, widened by (?P<w>[0-9.]+) resolution bandwidths for the error's leakage)?"
)


def motion_band_source_text(source: str | None) -> str:
    """How the motion band was chosen, in the active language (``"given"``: from the profile)."""
    text = str(source or "")
    if text == "given":
        return _("from the profile")
    if _english() or not text:
        return text
    m = _GIVEN_WIDENED.fullmatch(text)
    if m:
        return _(
            "the profile's %(lo)s–%(hi)s Hz, widened by %(k)s resolution bandwidths for the "
            "estimate's leakage"
        ) % {"lo": _num(m["lo"]), "hi": _num(m["hi"]), "k": _num(m["k"])}
    m = _ESTIMATED.fullmatch(text)
    if m:
        out = _(
            "estimated: where the reference's PSD is within %(db)s dB of its peak, above "
            "%(k)s resolution bandwidths (%(f)s Hz)"
        ) % {"db": _num(m["db"]), "k": _num(m["k"]), "f": _num(m["f"], 3)}
        if m["widened"]:
            out += ", " + _("widened by %(w)s resolution bandwidths for the error's leakage") % {
                "w": _num(m["w"])
            }
        return out
    if text == "the reference has no variance: the whole band":
        return _("the reference has no variance: the whole band")
    return text


# ---- names -----------------------------------------------------------------------------------


def window_name(name: str | None) -> str:
    """A lag or data window's name (``parzen``, ``hann``…) in the active language."""
    key = str(name or "").strip().lower()
    names = {
        "parzen": pgettext("window", "Parzen"),
        "hann": pgettext("window", "Hann"),
        "hanning": pgettext("window", "Hann"),
        "hamming": pgettext("window", "Hamming"),
        "bartlett": pgettext("window", "Bartlett"),
        "tukey": pgettext("window", "Tukey"),
        "boxcar": pgettext("window", "rectangular"),
        "rectangular": pgettext("window", "rectangular"),
        "blackman": pgettext("window", "Blackman"),
    }
    return str(names.get(key, str(name or "").capitalize()))


#: The standard device types: kind -> the names the demo and a fresh install give them; their
#: labels are :class:`dynerr_web.registry.models.DeviceType.Kind`'s own (the same msgids).
_STANDARD_TYPES = {
    "inclinometer": ("electronic inclinometer", "inclinometer"),
    "magnetic_compass": ("magnetic compass",),
    "gyrocompass": ("gyrocompass", "gyro-compass"),
    "attitude_sensor": ("attitude and heading sensor", "attitude sensor"),
}


def _kind_label(kind: str) -> str:
    labels = {
        "inclinometer": _("electronic inclinometer"),
        "magnetic_compass": _("magnetic compass"),
        "gyrocompass": _("gyrocompass"),
        "attitude_sensor": _("attitude and heading sensor"),
    }
    return str(labels.get(kind, kind))


def type_name_text(name: str | None, kind: str | None) -> str:
    """A device type's name from its stored ``name`` and ``kind`` (a certificate's frozen
    figures keep both in English): a standard one in the active language, a name the lab
    gave as it was given."""
    text = str(name or "")
    if not kind or _english():
        return text
    if text.strip().lower() in _STANDARD_TYPES.get(str(kind), ()):
        label = _kind_label(str(kind))
        return label[:1].upper() + label[1:]
    return text


def device_type_name(device_type) -> str:
    """A device type's name; a standard one (its kind's own name, as the demo and a fresh
    install write it) in the active language, a name the lab gave as it was given."""
    return type_name_text(getattr(device_type, "name", ""), getattr(device_type, "kind", None))


def unit_text(unit: str | None) -> str:
    """A unit as stored (``deg``, ``s``) as the page's language writes it; others as stored."""
    labels = {
        "deg": pgettext("unit", "deg"),
        "rad": pgettext("unit", "rad"),
        "s": pgettext("unit", "s"),
    }
    key = str(unit or "")
    return str(labels.get(key, key))


def log_format_text(fmt: str | None, delimiter: str | None, decimal: str | None) -> str:
    """A log's format as the reader detected it (``csv``, ``semicolon``, ``,``) in words:
    ``CSV, semicolon, decimal “,”``."""
    delimiters = {
        "comma": pgettext("delimiter", "comma"),
        "semicolon": pgettext("delimiter", "semicolon"),
        "tab": pgettext("delimiter", "tab"),
        "whitespace": pgettext("delimiter", "whitespace"),
    }
    parts = [str(fmt or "").upper()]
    if delimiter:
        parts.append(str(delimiters.get(str(delimiter), delimiter)))
    if decimal:
        parts.append(f"{_('decimal')} “{decimal}”")
    return ", ".join(p for p in parts if p)


def signature_meaning_text(meaning: str | None) -> str:
    """A signature's stored meaning code (``approved``) as the page's language words it."""
    text = str(meaning or "")
    if text == "approved":
        return str(pgettext("signature meaning", "approved"))
    return text


# ---- the system's audit reasons --------------------------------------------------------------

_CAPTURED = re.compile(
    r"captured by a database trigger: a (?P<verb>INSERT|UPDATE|DELETE) of (?P<table>\S+) made "
    r"outside the application's audit \(bulk write or raw SQL\) by database user (?P<user>\S+)"
)
_RUN_RULE = re.compile(r"control-chart run rule (?P<rule>.+)")


def audit_reason_text(reason: str | None) -> str:
    """An audit entry's reason as shown: those the system writes (in English, kept so in the
    hash-chained trail) in the active language; a reason a person typed as typed."""
    text = str(reason or "")
    if _english() or not text:
        return text
    fixed = {
        "analysis by worker": _("analysis by worker"),
        "control-chart run rules": _("control-chart run rules"),
        "calibration reminder": _("calibration reminder"),
        "stale analysis re-queued": _("stale analysis re-queued"),
        "daily audit head": _("daily audit head"),
        "demo data": _("demo data"),
        "certificate prepared": _("certificate prepared"),
        "replacement prepared anew": _("replacement prepared anew"),
        "customer registered": _("customer registered"),
        "customer assigned": _("customer assigned"),
        "certificate signed: approved": _("certificate signed: %(m)s")
        % {"m": pgettext("signature meaning", "approved")},
    }
    if text in fixed:
        return str(fixed[text])
    m = _CAPTURED.fullmatch(text)
    if m:
        return _(
            "captured by a database trigger: %(verb)s of %(table)s made outside the "
            "application's audit (bulk write or raw SQL) by database user %(user)s"
        ) % {"verb": m["verb"], "table": m["table"], "user": m["user"]}
    m = _RUN_RULE.fullmatch(text)
    if m:
        return _("control-chart run rule %(rule)s") % {"rule": m["rule"]}
    return text
