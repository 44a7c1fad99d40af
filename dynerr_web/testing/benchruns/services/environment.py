"""A run's recorded environment (temperature, humidity, …): cleaning and the late record."""

from __future__ import annotations

import math

from django.core.exceptions import PermissionDenied, ValidationError
from django.db import transaction
from django.utils.translation import gettext as _

from dynerr_web.core import roles
from dynerr_web.core.audit import audit_context
from dynerr_web.testing.benchruns.environment import QUANTITIES as ENV_QUANTITIES
from dynerr_web.testing.benchruns.models import (
    BenchRun,
)

_ENV_FIELDS = {name: field for name, field, *_rest in ENV_QUANTITIES}


def _clean_environment(environment: dict | None) -> dict[str, float | None]:
    """``{"temperature", "humidity", "supply_voltage"}`` as floats or None; unknown keys and
    values that are not finite numbers are refused (code ``environment``)."""
    env = dict(environment or {})
    unknown = set(env) - set(_ENV_FIELDS)
    if unknown:
        raise ValidationError(
            {
                "environment": ValidationError(
                    _("Unknown environmental quantities: %(q)s")
                    % {"q": ", ".join(sorted(unknown))},
                    code="unknown_quantity",
                )
            },
            code="environment",
        )
    out: dict[str, float | None] = {}
    for name in _ENV_FIELDS:
        v = env.get(name)
        if v is None or v == "":
            out[name] = None
            continue
        try:
            f = float(v)
        except (TypeError, ValueError):
            f = math.nan
        if not math.isfinite(f):
            raise ValidationError(
                {
                    name: ValidationError(
                        _("%(v)r is not a number.") % {"v": v}, code="environment_not_a_number"
                    )
                },
                code="environment",
            )
        out[name] = f
    return out


def _environment_fields(env: dict) -> dict:
    return {_ENV_FIELDS[k]: v for k, v in env.items() if k in _ENV_FIELDS}


@transaction.atomic
def bench_run_record_environment(
    *,
    run: BenchRun,
    operator,
    temperature: float | None = None,
    humidity: float | None = None,
    supply_voltage: float | None = None,
    reason: str = "",
) -> BenchRun:
    """Record (or correct) the environmental conditions of a run (QA, audited).

    Parameters
    ----------
    run : BenchRun
    operator : User
        A QA operator or lead.
    temperature, humidity, supply_voltage : float or None
        Ambient temperature (°C), relative humidity (%), supply voltage (V).
    reason : str
        Why: required when a value recorded before is changed.

    Raises
    ------
    PermissionDenied
        Not QA.
    ValidationError
        A value is not a number or outside its physical range (code ``environment``), or a
        correction has no reason (code ``reason_required``).
    """
    if not roles.has_role(operator, roles.QA):
        raise PermissionDenied(_("Your role does not allow you to record conditions."))
    env = _clean_environment(
        {"temperature": temperature, "humidity": humidity, "supply_voltage": supply_voltage}
    )
    run = BenchRun.objects.select_for_update().get(pk=run.pk)
    fields = _environment_fields(env)
    changed = [f for f, v in fields.items() if getattr(run, f) is not None and getattr(run, f) != v]
    if changed and not reason.strip():
        raise ValidationError(_("Say why recorded conditions are changed."), code="reason_required")
    log = dict(run.environment_log or {})
    for name, f in _ENV_FIELDS.items():  # an entered value replaces the log column's
        if getattr(run, f) != fields[f]:
            log.pop(name, None)
    for f, v in fields.items():
        setattr(run, f, v)
    run.environment_log = log
    try:
        run.full_clean(exclude=["motion_valid", "bench_in_calibration"])
    except ValidationError as exc:
        raise ValidationError(exc.error_dict) from exc
    with audit_context(actor=operator, reason=reason.strip() or _("conditions recorded")):
        run.save(update_fields=[*fields, "environment_log"])
    return run
