"""Template helpers shared by every page: role checks, number formatting, badges, paging links.

Load with ``{% load dynerr_ui %}``.
"""

from __future__ import annotations

import math

from django import template
from django.utils.formats import get_format, number_format
from django.utils.html import format_html
from django.utils.translation import gettext as _
from django.utils.translation import gettext_lazy, pgettext, pgettext_lazy

from dynerr_web.core import roles as _roles
from dynerr_web.core.audit import model_of_audit_label
from dynerr_web.core.findings import finding_texts
from dynerr_web.core.numbers import risk_percent

__all__ = [
    "audit_change_lines",
    "bool_badge",
    "can",
    "change_lines",
    "findings",
    "fixed_like",
    "nav_class",
    "param",
    "pct",
    "query",
    "risk",
    "sig",
    "sort_th",
    "status_badge",
]

register = template.Library()

_ROLE_SETS = {
    "everyone": _roles.EVERYONE,
    "qa": _roles.QA,
    "leads": _roles.LEADS,
    "admins": _roles.ADMINS,
    "management": _roles.MANAGEMENT,
    "stats_readers": _roles.STATS_READERS,
    "audit_readers": _roles.AUDIT_READERS,
}


@register.filter
def can(user, roles: str) -> bool:
    """``{% if user|can:"qa" %}``: True when the user holds one of the named roles.

    ``roles`` is a role set name (everyone, qa, leads, admins, management,
    stats_readers, audit_readers) or a comma-separated
    list of role names (``"qa_lead,auditor"``).
    """
    wanted: list[str] = []
    for name in str(roles).split(","):
        name = name.strip()
        wanted.extend(_ROLE_SETS.get(name, (name,)))
    return _roles.has_role(user, wanted)


def _decimals(value: float, digits: int) -> int:
    if value == 0 or not math.isfinite(value):
        return digits - 1
    return max(0, digits - 1 - math.floor(math.log10(abs(value))))


def _unsigned_zero(v: float) -> float:
    """-0.0 → 0.0: a value that rounds to zero is printed without a sign ("0.0000", never
    "-0.0000", which reads as a measured negative)."""
    return v + 0.0 if v == 0 else v


@register.filter
def sig(value, digits: int = 3) -> str:
    """A measured value to ``digits`` significant figures, in the page's number format.

    Trailing zeros are kept (0.360, not 0.36): they state the precision. None gives "—".
    """
    if value is None or value == "":
        return "—"
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    if not math.isfinite(v):
        return "—" if math.isnan(v) else ("∞" if v > 0 else "−∞")
    places = _decimals(v, int(digits))
    # Rounding can carry into the next decade (0.9996 → 1.00): recompute on the rounded value.
    places = _decimals(round(v, places), int(digits)) if round(v, places) != 0 else places
    return number_format(_unsigned_zero(round(v, places)), decimal_pos=places)


@register.filter
def fixed_like(value, reference) -> str:
    """``value`` with one decimal more than ``reference`` shows at 3 significant figures.

    A mean error beside its σ: ``-0.0000664|fixed_like:0.260`` gives ``-0.0001``, the
    precision σ supports, instead of three meaningless significant figures.
    """
    if value is None or value == "":
        return "—"
    try:
        v, ref = float(value), float(reference)
    except (TypeError, ValueError):
        return sig(value)
    if not (math.isfinite(v) and math.isfinite(ref)) or ref == 0:
        return sig(value)
    places = _decimals(ref, 3) + 1
    return number_format(_unsigned_zero(round(v, places)), decimal_pos=places)


@register.filter
def pct(fraction, places: int = 1) -> str:
    """A fraction 0…1 as a percentage with ``places`` decimals."""
    if fraction is None or fraction == "":
        return "—"
    try:
        # number_format cuts extra decimals; round first so 2/3 reads 66.7 %, not 66.6 %.
        value = round(100.0 * float(fraction), int(places))
        return number_format(value, decimal_pos=int(places)) + " %"
    except (TypeError, ValueError):
        return str(fraction)


@register.filter
def risk(probability) -> str:
    """A false-accept / false-reject risk (0…1) exactly as the certificate PDF prints it
    (:func:`dynerr_web.core.numbers.risk_percent`), with the page's decimal separator."""
    return risk_percent(probability, decimal_separator=get_format("DECIMAL_SEPARATOR"))


_STATUS_LABELS = {
    "queued": lambda: _("queued"),
    "running": lambda: _("running"),
    "done": lambda: _("done"),
    "failed": lambda: _("failed"),
}


@register.simple_tag
def status_badge(status: str, label: str | None = None, element_id: str | None = None):
    """A coloured badge for a queued/running/done/failed state."""
    text = label or (_STATUS_LABELS[status]() if status in _STATUS_LABELS else status)
    if element_id:
        return format_html(
            '<span class="badge {}" id="{}" data-status="{}">{}</span>',
            status,
            element_id,
            status,
            text,
        )
    return format_html('<span class="badge {}" data-status="{}">{}</span>', status, status, text)


@register.simple_tag
def bool_badge(value, yes: str, no: str, unknown: str = "—"):
    """``ok``/``bad`` badge for a True/False check; ``unknown`` when it is None."""
    if value is None:
        return format_html('<span class="badge neutral">{}</span>', unknown)
    if value:
        return format_html('<span class="badge ok">{}</span>', yes)
    return format_html('<span class="badge bad">{}</span>', no)


@register.simple_tag(takes_context=True)
def query(context, **changes) -> str:
    """The current query string with ``changes`` applied (a value of None removes the key).

    Used by paging links so the filters survive: ``href="?{% query page=3 %}"``.
    """
    request = context.get("request")
    params = request.GET.copy() if request is not None else None
    if params is None:
        from django.http import QueryDict

        params = QueryDict(mutable=True)
    for key, value in changes.items():
        if value is None or value == "":
            params.pop(key, None)
        else:
            params[key] = value
    return params.urlencode()


@register.simple_tag(takes_context=True)
def sort_th(context, key: str, label, css: str = "") -> str:
    """A sortable column header: ``{% sort_th "sigma" _("σ, °") "num" %}``.

    The link sorts by ``key`` ascending, or descending when the list is already sorted by it
    ascending; ``aria-sort`` tells assistive technology the current order. The filters stay,
    the page number goes.
    """
    from django.utils.html import format_html

    cls = format_html(' class="{}"', css) if css else ""
    if key not in (context.get("sort_keys") or ()):
        return format_html("<th{}>{}</th>", cls, label)  # this table is not sortable here
    current = context.get("sort") or ""
    if current == key:
        target, state, mark = f"-{key}", "ascending", " ▲"
    elif current == f"-{key}":
        target, state, mark = key, "descending", " ▼"
    else:
        target, state, mark = key, None, ""
    href = "?" + query(context, sort=target, page=None)
    aria = format_html(' aria-sort="{}"', state) if state else ""
    return format_html(
        '<th{}{}><a class="sort" href="{}">{}{}</a></th>', cls, aria, href, label, mark
    )


@register.simple_tag(takes_context=True)
def nav_class(context, *namespaces: str) -> str:
    """``active`` when the current page belongs to one of the URL namespaces (or url names)."""
    request = context.get("request")
    match = getattr(request, "resolver_match", None)
    if match is None:
        return ""
    here = {match.namespace, match.url_name, match.view_name}
    return "active" if here & set(namespaces) else ""


@register.filter
def findings(summary) -> list[str]:
    """The findings of an analysis summary (a ``benchruns.summary.ResultSummary``, or None)
    in the page's language.

    ``analysis`` words its findings in English and also gives each as a code with values
    (``finding_details``); those are worded here through the translation catalogue. A result
    stored before the codes existed keeps its English sentences.
    """
    if summary is None:
        return []
    return finding_texts(summary.findings, summary.finding_details)


#: The data keys of audit events (``audit_event(..., since=…)``), named in the page's language.
EVENT_KEYS = {
    "event": pgettext_lazy("audit", "event"),
    "via": pgettext_lazy("audit", "via"),
    "sha256": "SHA-256",
    "pdf_sha256": pgettext_lazy("audit", "PDF SHA-256"),
    "signature_hash": pgettext_lazy("audit", "signature hash"),
    "meaning": pgettext_lazy("audit", "meaning of the signature"),
    "number": pgettext_lazy("audit", "number"),
    "since": pgettext_lazy("audit", "since"),
    "runs": pgettext_lazy("audit", "runs concerned"),
    "decision": pgettext_lazy("audit", "decision"),
    "standard": pgettext_lazy("audit", "reference standard"),
    "out_of_tolerance_since": pgettext_lazy("audit", "out of tolerance since"),
    "code": pgettext_lazy("audit", "code"),
    "expected": pgettext_lazy("audit", "expected"),
    "actual": pgettext_lazy("audit", "actual"),
    "text": pgettext_lazy("audit", "text"),
    "name": pgettext_lazy("audit", "name"),
    "address": pgettext_lazy("audit", "address"),
    "format": pgettext_lazy("audit", "format"),
    "filters": pgettext_lazy("audit", "filters"),
    "fs_hz": pgettext_lazy("audit", "sample rate, Hz"),
    "seq": pgettext_lazy("audit", "entry"),
    "hash": pgettext_lazy("audit", "hash"),
    "file": pgettext_lazy("audit", "file"),
    "captured": pgettext_lazy("audit", "captured in the database"),
    "status": pgettext_lazy("audit", "status"),
    "json_sha256": pgettext_lazy("audit", "JSON SHA-256"),
    "software_sha256": pgettext_lazy("audit", "software identity SHA-256"),
    "content_sha256": pgettext_lazy("audit", "SHA-256 of the content"),
}
#: The values of an event's ``event`` key and of its coded values, in the page's language.
EVENT_VALUES = {
    "signed": pgettext_lazy("audit", "signed"),
    "validated": pgettext_lazy("audit", "software validated"),
    "revoked": pgettext_lazy("audit", "revoked"),
    "download": pgettext_lazy("audit", "downloaded"),
    "download_csv": pgettext_lazy("audit", "CSV downloaded"),
    "export": pgettext_lazy("audit", "exported"),
    "head_published": pgettext_lazy("audit", "chain head published"),
    "login failed": pgettext_lazy("audit", "login failed"),
    "login refused (locked)": pgettext_lazy("audit", "login refused (locked)"),
    "signature refused": pgettext_lazy("audit", "signature refused"),
    "revocation refused": pgettext_lazy("audit", "revocation refused"),
    "impact review refused": pgettext_lazy("audit", "impact review refused"),
    "impact review signed": pgettext_lazy("audit", "impact review signed"),
    "found out of tolerance": pgettext_lazy("audit", "found out of tolerance"),
    "integrity_failure": pgettext_lazy("audit", "integrity check failed"),
    "integrity_healed": pgettext_lazy("audit", "integrity restored"),
    "parse_cache_rejected": pgettext_lazy("audit", "parse cache rejected"),
    "calibration_file_hash_mismatch": pgettext_lazy("audit", "calibration file changed"),
    "typetest_report": pgettext_lazy("audit", "type-test report issued"),
    "dcc_imported": pgettext_lazy("audit", "calibration imported from a DCC"),
    "web": pgettext_lazy("audit", "web"),
    "api": pgettext_lazy("audit", "API"),
    "command": pgettext_lazy("audit", "command"),
    "approved": pgettext_lazy("signature meaning", "approved"),  # the signature's meaning
    # An impact review's decision (standards.ImpactReview.Decision; core sits below it, so
    # its labels' msgids are named here; tests/web/core/test_audit_event_words.py ties them).
    "no_effect": gettext_lazy("no effect on the result"),
    "retest": gettext_lazy("re-test the device"),
    "revoke": gettext_lazy("revoke the certificate"),
}
#: Keys whose values are codes worded by EVENT_VALUES (others, free text or hashes, as stored).
_CODED_KEYS = {"event", "via", "meaning", "decision"}


@register.filter
def change_lines(changes, limit: int = 12, model: str | None = None) -> list[str]:
    """An audit entry's changes as ``field: old → new`` lines (an event as ``key: value``).

    The stored changes stay as written; shown, a field of a known ``model`` (its audit label,
    ``devices.device``) is named by its verbose name and ``True``/``False`` in the page's
    language. An event's data keys and its coded values (``event``, ``via``, ``decision``) are
    worded by :data:`EVENT_KEYS` and :data:`EVENT_VALUES`; free text and hashes as stored.
    """
    if not isinstance(changes, dict):
        return [str(changes)]
    fields = _audit_fields(model)
    choices = _audit_choices(model)
    # An event's data (``audit_event``): its keys are the event's, not the model's fields.
    event = "event" in changes
    if event:
        choices = {}

    def short(v, key: str) -> str:
        if isinstance(v, bool):
            text = pgettext("boolean", "True") if v else pgettext("boolean", "False")
        elif v is not None and str(v) in choices.get(key, {}):
            text = choices[key][str(v)]  # a choice shown by its label (western_electric …)
        elif event and key in _CODED_KEYS and str(v) in EVENT_VALUES:
            text = str(EVENT_VALUES[str(v)])  # an event's coded value ("signed", "no_effect")
        else:
            text = "∅" if v is None else str(v)
        return text if len(text) <= 80 else text[:77] + "…"

    lines = []
    for key, value in changes.items():
        if event and key in EVENT_KEYS:
            name = str(EVENT_KEYS[key])
        else:
            name = fields.get(key) or str(EVENT_KEYS.get(key, key))
        if isinstance(value, list) and len(value) == 2:
            lines.append(f"{name}: {short(value[0], key)} → {short(value[1], key)}")
        else:
            lines.append(f"{name}: {short(value, key)}")
    if len(lines) > int(limit):
        hidden = len(lines) - int(limit)
        lines = [*lines[: int(limit)], _("… and %(n)d more") % {"n": hidden}]
    return lines


def _audit_fields(model: str | None) -> dict[str, str]:
    """Field name (and its ``_id`` column) -> verbose name, for the model an audit label names."""
    if not model:
        return {}
    try:
        cls = model_of_audit_label(model)
    except LookupError:
        return {}
    out = {}
    for field in cls._meta.get_fields():
        verbose = getattr(field, "verbose_name", None)
        if verbose is None or not getattr(field, "concrete", False):
            continue
        # A verbose name Django derived from the field's name ("revoked at") is plain text:
        # looked up in the catalogue, so the trail reads in the page's language too.
        label = _(str(verbose))
        out[field.name] = label
        out.setdefault(getattr(field, "attname", field.name), label)
    return out


def _audit_choices(model: str | None) -> dict[str, dict[str, str]]:
    """Field name -> {stored value: its label in the page's language}, for fields with choices."""
    if not model:
        return {}
    try:
        cls = model_of_audit_label(model)
    except LookupError:
        return {}
    out: dict[str, dict[str, str]] = {}
    for field in cls._meta.get_fields():
        flat = getattr(field, "flatchoices", None)
        if not flat or not getattr(field, "concrete", False):
            continue
        labels = {str(value): str(label) for value, label in flat}
        out[field.name] = labels
        out.setdefault(getattr(field, "attname", field.name), labels)
    return out


@register.filter
def audit_change_lines(entry) -> list[str]:
    """``{{ e|audit_change_lines }}``: :func:`change_lines` of an audit entry, its fields named
    in the page's language."""
    return change_lines(getattr(entry, "changes", None), model=getattr(entry, "model", None))


@register.filter
def param(value):
    """A stored parameter for display: floats to 6 significant figures, others as they are."""
    if isinstance(value, float):
        return sig(value, 6)
    return "—" if value is None else value
