"""The analysis options of a bench run (form, API and worker alike) and its test time."""

from __future__ import annotations

import datetime as dt

from django.core.exceptions import ValidationError
from django.utils import timezone
from django.utils.translation import gettext as _

from analysis.errors import OptionError
from analysis.spectral import ESTIMATORS, check_options
from dynerr_web.registry.models import Device

# ESTIMATORS (params["estimator"]): the estimators of the error PSD, analysis.estimators'.
_PARAM_KEYS = {
    "estimator",
    "max_lag_s",
    "resolution_hz",
    "nperseg",
    "band",
    "detrend",
    "compensate_latency",
    "max_gap_s",
    "window",
    "time_col",
    "reference_col",
    "device_col",
    "on_gap",
}
#: Parameters naming the log's columns (the reader's ``*_col=`` options; the first file only).
_COLUMN_KEYS = ("time_col", "reference_col", "device_col")

# ---- bench runs ------------------------------------------------------------------------------


def _quantity(device: Device) -> str:
    return device.device_model.device_type.quantity


def _clean_params(params: dict | None) -> dict:
    params = dict(params or {})
    unknown = set(params) - _PARAM_KEYS
    if unknown:
        raise ValidationError(
            {
                "params": ValidationError(
                    _("Unknown analysis parameters: %(p)s.") % {"p": ", ".join(sorted(unknown))},
                    code="unknown_parameter",
                )
            }
        )
    for k in _COLUMN_KEYS:
        value = params.get(k)
        if value is None or (isinstance(value, str) and not value.strip()):
            params.pop(k, None)
        elif not isinstance(value, str):
            raise ValidationError(
                {
                    "params": ValidationError(
                        _("%(k)s names a column: a text, not %(v)s.") % {"k": k, "v": value},
                        code="column_not_text",
                    )
                }
            )
        else:
            params[k] = value.strip()
    on_gap = params.get("on_gap")
    if on_gap in (None, "refuse"):
        params.pop("on_gap", None)
    elif on_gap != "split":
        raise ValidationError(
            {
                "params": ValidationError(
                    _("on_gap must be “refuse” or “split”, not %(v)s.") % {"v": on_gap},
                    code="unknown_on_gap",
                )
            }
        )
    est = params.setdefault("estimator", "blackman-tukey")
    if est not in ESTIMATORS:
        raise ValidationError(
            {
                "params": ValidationError(
                    _("Estimator must be one of %(e)s, not %(v)s.")
                    % {"e": ", ".join(ESTIMATORS), "v": est},
                    code="unknown_estimator",
                )
            }
        )
    band = params.get("band")
    if band is not None:
        try:
            lo, hi = (float(v) for v in band)
        except (TypeError, ValueError):
            raise ValidationError(
                {
                    "params": ValidationError(
                        _("A band is two frequencies [f1, f2] in Hz."), code="band_malformed"
                    )
                }
            ) from None
        if not 0 <= lo < hi:
            raise ValidationError(
                {
                    "params": ValidationError(
                        _("The band must satisfy 0 ≤ f1 < f2."), code="band_order"
                    )
                }
            )
        params["band"] = [lo, hi]
    return params


#: How far ahead of the server's clock a ``tested_at`` may be (a PC clock a little fast).
TESTED_AT_SKEW = dt.timedelta(minutes=10)
#: No run of this system can have been tested before this date.
TESTED_AT_EARLIEST = dt.datetime(1980, 1, 1, tzinfo=dt.UTC)


def clean_tested_at(tested_at: dt.datetime | None) -> dt.datetime:
    """``tested_at`` made aware (now when None), or ``ValidationError`` on ``tested_at``:
    ``tested_at_future`` beyond :data:`TESTED_AT_SKEW`, ``tested_at_too_early`` before
    1980 (9999-12-31 and 0001-01-01 are typing slips, not test dates)."""
    now = timezone.now()
    tested_at = tested_at or now
    if timezone.is_naive(tested_at):
        try:
            tested_at = timezone.make_aware(tested_at)
        except (OverflowError, ValueError):
            tested_at = tested_at.replace(tzinfo=dt.UTC)
    if tested_at > now + TESTED_AT_SKEW:
        raise ValidationError(
            {
                "tested_at": ValidationError(
                    _("The test date %(d)s is in the future; give the date the run was made.")
                    % {"d": tested_at.date().isoformat()},
                    code="tested_at_future",
                )
            }
        )
    if tested_at < TESTED_AT_EARLIEST:
        raise ValidationError(
            {
                "tested_at": ValidationError(
                    _("The test date %(d)s is before 1980; give the date the run was made.")
                    % {"d": tested_at.date().isoformat()},
                    code="tested_at_too_early",
                )
            }
        )
    return tested_at


def _option_text(err: OptionError) -> str:
    """The user's words for an option the record cannot take (analysis' code and values)."""
    p = err.params
    name = {
        "max_lag_s": _("The maximum lag"),
        "band": _("The band of interest"),
        "resolution_hz": _("The resolution"),
        "nperseg": _("The segment length"),
    }.get(err.option, err.option)
    if err.code == "not_finite":
        return _("%(name)s must be a finite number.") % {"name": name}
    if err.code == "not_positive":
        return _("%(name)s must be positive.") % {"name": name}
    if err.code == "max_lag_too_long":
        return _(
            "The maximum lag of %(v)s s is longer than a fifth of the record "
            "(%(limit)s s of %(t)s s); give at most %(limit)s s or leave it empty."
        ) % {
            "v": f"{p.get('value', 0):.4g}",
            "limit": f"{p.get('limit', 0):.4g}",
            "t": f"{p.get('duration_s', 0):.4g}",
        }
    if err.code == "band_above_nyquist":
        return _(
            "The band of interest reaches above %(limit)s Hz, the Nyquist frequency of a "
            "record sampled at %(fs)s Hz."
        ) % {"limit": f"{p.get('limit', 0):.4g}", "fs": f"{p.get('fs_hz', 0):.4g}"}
    if err.code == "band_order":
        return _("The band must satisfy 0 ≤ f1 < f2.")
    if err.code == "record_too_short":
        return _("The record is too short for this resolution: %(why)s") % {"why": str(err)}
    return str(err)


def check_run_options(pair, params: dict) -> None:
    """Refuse, at upload, the analysis options the aligned `pair` cannot take — what the
    worker would otherwise accept and then fail on (``analysis.spectral.check_options``):
    ``ValidationError`` on ``max_lag_s`` (or ``params`` for the band, resolution and
    segment) with the analysis' code."""
    try:
        check_options(
            len(pair.t),
            pair.fs,
            method=params.get("estimator", "blackman-tukey"),
            max_lag_s=params.get("max_lag_s"),
            resolution_hz=params.get("resolution_hz"),
            nperseg=params.get("nperseg"),
            band=tuple(params["band"]) if params.get("band") else None,
            window=params.get("window"),
        )
    except OptionError as err:
        field = "max_lag_s" if err.option == "max_lag_s" else "params"
        raise ValidationError({field: ValidationError(_option_text(err), code=err.code)}) from err


def _option_refusals(pair, params: dict) -> list[dict]:
    """:func:`check_run_options` as the upload check's refusals (``code``, ``field``, ``text``)."""
    try:
        check_run_options(pair, params)
    except ValidationError as err:
        return [
            {"code": e.code, "field": field, "text": " ".join(e.messages)}
            for field, errors in err.error_dict.items()
            for e in errors
        ]
    return []
