"""Writes for motion benches. Changes are audited (the model signals record every field)."""

from __future__ import annotations

import datetime as dt

from django.core.exceptions import ValidationError
from django.db import transaction
from django.utils.translation import gettext as _

from analysis.program import bench_limit_problems
from dynerr_web.core.audit import audit_context

from .models import Bench

__all__ = ["bench_create", "bench_update"]

_EDITABLE = (
    "name",
    "max_angle_deg",
    "max_rate_dps",
    "max_accel_dps2",
    "f_min_hz",
    "f_max_hz",
    "reference_sensor",
    "calibration_certificate",
    "calibrated_on",
    "calibration_due",
    "ref_uncertainty_deg",
    "ref_uncertainty_k",
    "ref_scale_error",
    "timing_uncertainty_s",
)


def _limit_messages() -> dict[str, str]:
    """The user's wording of each :func:`analysis.program.bench_limit_problems` problem."""
    return {
        "not_positive": _("Must be positive."),
        "negative": _("Must not be negative."),
        "empty_range": _("The frequency range must end above where it starts."),
    }


def _check(bench: Bench) -> None:
    # The limits' rule is analysis.program.bench_limit_problems (also what BenchLimits and so
    # program synthesis refuse); this only words it.
    words = _limit_messages()
    errors: dict = {
        name: ValidationError(words[problem], code=problem)
        for name, problem in bench_limit_problems(**bench.limits_dict()).items()
    }
    if (
        bench.calibrated_on
        and bench.calibration_due
        and bench.calibration_due < bench.calibrated_on
    ):
        errors["calibration_due"] = _("Calibration cannot fall due before it was done.")
    for name in ("ref_uncertainty_deg", "ref_scale_error", "timing_uncertainty_s"):
        if getattr(bench, name, None) is not None and getattr(bench, name) < 0:
            errors[name] = ValidationError(_("Must not be negative."), code="negative")
    if getattr(bench, "ref_uncertainty_k", None) is not None and bench.ref_uncertainty_k <= 0:
        errors["ref_uncertainty_k"] = ValidationError(_("Must be positive."), code="not_positive")
    if errors:
        raise ValidationError(errors)


@transaction.atomic
def bench_create(
    *,
    code: str,
    name: str,
    axis: str,
    max_angle_deg: float,
    max_rate_dps: float,
    max_accel_dps2: float,
    f_min_hz: float,
    f_max_hz: float,
    reference_sensor: str,
    calibration_due: dt.date,
    calibration_certificate: str = "",
    calibrated_on: dt.date | None = None,
    ref_uncertainty_deg: float | None = None,
    ref_uncertainty_k: float = 2.0,
    ref_scale_error: float | None = None,
    timing_uncertainty_s: float | None = None,
    user=None,
) -> Bench:
    """Register a bench with its limits and calibration interval (angles in °, rates in °/s)."""
    bench = Bench(
        code=code,
        name=name,
        axis=axis,
        max_angle_deg=max_angle_deg,
        max_rate_dps=max_rate_dps,
        max_accel_dps2=max_accel_dps2,
        f_min_hz=f_min_hz,
        f_max_hz=f_max_hz,
        reference_sensor=reference_sensor,
        calibration_certificate=calibration_certificate,
        calibrated_on=calibrated_on,
        calibration_due=calibration_due,
        ref_uncertainty_deg=ref_uncertainty_deg,
        ref_uncertainty_k=ref_uncertainty_k,
        ref_scale_error=ref_scale_error,
        timing_uncertainty_s=timing_uncertainty_s,
    )
    _check(bench)
    with audit_context(actor=user):
        bench.full_clean()
        bench.save()
    return bench


@transaction.atomic
def bench_update(*, bench: Bench, user=None, reason: str = "", **changes) -> Bench:
    """Change a bench's limits or calibration; the code and axis stay (programs rely on them).

    Raises
    ------
    ValidationError
        For a field that cannot be changed or an inconsistent value.
    """
    unknown = set(changes) - set(_EDITABLE)
    if unknown:
        raise ValidationError(
            _("These bench fields cannot be changed: %(f)s.") % {"f": ", ".join(sorted(unknown))},
            code="not_editable",
        )
    bench = Bench.objects.select_for_update().get(pk=bench.pk)
    for key, value in changes.items():
        setattr(bench, key, value)
    _check(bench)
    with audit_context(actor=user, reason=reason):
        bench.full_clean()
        bench.save()
    return bench
