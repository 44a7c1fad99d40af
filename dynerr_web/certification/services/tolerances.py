"""Tolerances: create (also from a clause-cited preset) and update."""

from __future__ import annotations

from django.core.exceptions import ValidationError
from django.db import transaction
from django.utils.translation import gettext as _

from dynerr_web.certification.models import (
    Tolerance,
)
from dynerr_web.certification.presets import TOLERANCE_PRESETS, preset_values
from dynerr_web.core import roles
from dynerr_web.core.audit import audit_context

from .common import _require

# ---- tolerances ----------------------------------------------------------------------------

_TOLERANCE_FIELDS = (
    "name",
    "preset",
    "source_clause",
    "sigma_limit_deg",
    "mean_limit_deg",
    "band_lo_hz",
    "band_hi_hz",
    "band_sigma_limit_deg",
    "sigma_factor",
    "comparison_note",
    "decision_rule",
    "active",
)


@transaction.atomic
def tolerance_create(
    *,
    actor,
    device_model,
    profile,
    name: str,
    sigma_limit_deg: float,
    decision_rule: str,
    sigma_factor: float = 1.0,
    mean_limit_deg: float | None = None,
    band_lo_hz: float | None = None,
    band_hi_hz: float | None = None,
    band_sigma_limit_deg: float | None = None,
    preset: str = "",
    source_clause: str = "",
    comparison_note: str = "",
    reason: str = "",
) -> Tolerance:
    """A tolerance of ``device_model`` under ``profile`` (QA lead or admin)."""
    _require(actor, roles.LEADS, _("define tolerances"))
    tol = Tolerance(
        device_model=device_model,
        profile=profile,
        name=name,
        sigma_limit_deg=sigma_limit_deg,
        decision_rule=decision_rule,
        sigma_factor=sigma_factor,
        mean_limit_deg=mean_limit_deg,
        band_lo_hz=band_lo_hz,
        band_hi_hz=band_hi_hz,
        band_sigma_limit_deg=band_sigma_limit_deg,
        preset=preset,
        source_clause=source_clause,
        comparison_note=comparison_note,
    )
    tol.full_clean()
    with audit_context(actor=actor, reason=reason):
        tol.save()
    return tol


def tolerance_create_from_preset(
    *,
    actor,
    preset: str,
    device_model,
    profile,
    decision_rule: str,
    error_model: str = "gaussian",
    latitude_deg: float | None = None,
    mean_limit_deg: float | None = None,
    name: str = "",
    reason: str = "",
) -> Tolerance:
    """A tolerance with a standard's limit (:data:`~.presets.TOLERANCE_PRESETS`).

    The profile's motion σ is the "reading" of limits relative to it (inclinometers).
    """
    try:
        values = preset_values(
            preset,
            error_model=error_model,
            latitude_deg=latitude_deg,
            motion_sigma_deg=profile.sigma_deg,
        )
    except ValueError as exc:
        raise ValidationError(str(exc), code="preset_invalid") from exc
    kind = device_model.device_type.kind
    if kind not in TOLERANCE_PRESETS[preset].device_kinds:
        raise ValidationError(
            _("Preset “%(p)s” is for %(kinds)s, not for a %(kind)s.")
            % {
                "p": TOLERANCE_PRESETS[preset].name,
                "kinds": ", ".join(TOLERANCE_PRESETS[preset].device_kinds),
                "kind": device_model.device_type.get_kind_display(),
            },
            code="preset_wrong_kind",
        )
    title = name or f"{TOLERANCE_PRESETS[preset].name} — {profile.name} v{profile.version}"
    return tolerance_create(
        actor=actor,
        device_model=device_model,
        profile=profile,
        name=title[:160],
        decision_rule=decision_rule,
        mean_limit_deg=mean_limit_deg,
        reason=reason,
        **values,
    )


@transaction.atomic
def tolerance_update(*, tolerance: Tolerance, actor, reason: str = "", **changes) -> Tolerance:
    """Change a tolerance; refused once a certificate names it (make a new one then)."""
    _require(actor, roles.LEADS, _("change tolerances"))
    unknown = set(changes) - set(_TOLERANCE_FIELDS)
    if unknown:
        raise ValidationError(
            _("Unknown tolerance fields: %(f)s") % {"f": ", ".join(unknown)}, code="not_editable"
        )
    tolerance = Tolerance.objects.select_for_update().get(pk=tolerance.pk)
    for k, v in changes.items():
        setattr(tolerance, k, v)
    tolerance.full_clean()
    with audit_context(actor=actor, reason=reason):
        tolerance.save()
    return tolerance
