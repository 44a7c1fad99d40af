"""``{% load dynerr_wording %}``: texts written in English by the analysis or the system, worded
in the page's language (:mod:`dynerr_web.core.wording`)."""

from __future__ import annotations

from django import template

from dynerr_web.core import wording

register = template.Library()


@register.filter
def motion_text(message) -> str:
    """``{{ motion_check.message|motion_text }}``: the motion check's verdict."""
    return wording.motion_check_text(message)


@register.filter
def window_name(name) -> str:
    """``{{ summary.window|window_name }}``: Parzen, Hann… in the active language."""
    return wording.window_name(name)


@register.filter
def type_name(device_type) -> str:
    """``{{ model.device_type|type_name }}``: a standard device-type name translated."""
    return wording.device_type_name(device_type)


@register.filter
def frozen_type_name(device) -> str:
    """``{{ f.device|frozen_type_name }}``: a certificate's frozen device type (stored in
    English, kept so) in the active language."""
    if isinstance(device, dict):
        return wording.type_name_text(device.get("type"), device.get("kind"))
    return wording.type_name_text(getattr(device, "type", ""), getattr(device, "kind", None))


@register.filter
def signature_meaning(meaning) -> str:
    """``{{ cert.signature_meaning|signature_meaning }}``: the stored code's label."""
    return wording.signature_meaning_text(meaning)


@register.filter
def audit_reason(reason) -> str:
    """``{{ entry.reason|audit_reason }}``: a reason the system wrote, translated."""
    return wording.audit_reason_text(reason)


@register.filter
def unit_label(unit) -> str:
    """``{{ device_type.unit|unit_label }}``: ``deg`` as the page's language writes it."""
    return wording.unit_text(unit)
