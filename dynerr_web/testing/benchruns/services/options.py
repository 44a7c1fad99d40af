"""The analysis options of a bench run (form, API and worker alike) and its test time.

The options are :class:`analysis.options.AnalysisOptions`, checked once there; this module
turns its refusals into the web's: a ``ValidationError`` on ``max_lag_s`` (or ``params``) with
the analysis' code and the words in the active language.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Callable, Mapping
from typing import Any

from django.core.exceptions import ValidationError
from django.utils import timezone
from django.utils.translation import gettext as _

from analysis.errors import OptionError
from analysis.estimators import ESTIMATORS
from analysis.options import AnalysisOptions
from analysis.spectral import check_options
from dynerr_web.registry.models import Device

# ---- bench runs ------------------------------------------------------------------------------


def _quantity(device: Device) -> str:
    return device.device_model.device_type.quantity


def run_options(params: Mapping[str, Any] | AnalysisOptions | None) -> AnalysisOptions:
    """The options of a new run: `params` checked (:meth:`AnalysisOptions.from_params
    <analysis.options.AnalysisOptions.from_params>`) and stating the estimator (the default
    when none is given), or ``ValidationError`` (:func:`option_error`)."""
    if isinstance(params, AnalysisOptions):
        return params.with_estimator()
    try:
        return AnalysisOptions.from_params(params).with_estimator()
    except OptionError as err:
        raise option_error(err) from err


def _clean_params(params: Mapping[str, Any] | None) -> dict:
    """The ``params`` a new run stores (:func:`run_options`)."""
    return run_options(params).to_params()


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


def option_field(err: OptionError) -> str:
    """The field a refused option is shown on: ``max_lag_s`` (the API's and the form's field of
    that name), else ``params``."""
    return "max_lag_s" if err.option == "max_lag_s" else "params"


def option_error(err: OptionError) -> ValidationError:
    """`err` as the web's refusal: on :func:`option_field`, worded by :func:`option_text`,
    with the analysis' code."""
    return ValidationError({option_field(err): ValidationError(option_text(err), code=err.code)})


def _name(err: OptionError) -> str:
    """The option's name in the user's words (its key when it has none)."""
    return {
        "max_lag_s": _("The maximum lag"),
        "band": _("The band of interest"),
        "resolution_hz": _("The resolution"),
        "nperseg": _("The segment length"),
    }.get(err.option, err.option)


def _wrong_type(err: OptionError) -> str:
    words = {
        "integer": _("%(name)s must be a whole number, not %(v)s."),
        "boolean": _("%(name)s must be true or false, not %(v)s."),
    }.get(str(err.params.get("expected")), _("%(name)s must be a number, not %(v)s."))
    return words % {"name": _name(err), "v": err.params.get("value")}


def _conflict(err: OptionError) -> str:
    if "resolution_hz" in err.params.get("options", []):
        return _("%(name)s and the resolution exclude each other: give one.") % {"name": _name(err)}
    return _("%(name)s applies to the %(m)s estimator only.") % {
        "name": _name(err),
        "m": err.params.get("applies_to"),
    }


def _too_long(err: OptionError) -> str:
    p = err.params
    return _(
        "The maximum lag of %(v)s s is longer than a fifth of the record "
        "(%(limit)s s of %(t)s s); give at most %(limit)s s or leave it empty."
    ) % {
        "v": f"{p.get('value', 0):.4g}",
        "limit": f"{p.get('limit', 0):.4g}",
        "t": f"{p.get('duration_s', 0):.4g}",
    }


#: The words of each refusal code of :class:`~analysis.options.AnalysisOptions` and
#: :func:`analysis.spectral.check_options` (their values in ``err.params``).
_OPTION_WORDING: dict[str, Callable[[OptionError], str]] = {
    "unknown_parameter": lambda e: (
        _("Unknown analysis parameters: %(p)s.") % {"p": ", ".join(e.params.get("names", []))}
    ),
    "column_not_text": lambda e: (
        _("%(k)s names a column: a text, not %(v)s.") % {"k": e.option, "v": e.params.get("value")}
    ),
    "unknown_on_gap": lambda e: (
        _("on_gap must be “refuse” or “split”, not %(v)s.") % {"v": e.params.get("value")}
    ),
    "unknown_estimator": lambda e: (
        _("Estimator must be one of %(e)s, not %(v)s.")
        % {"e": ", ".join(ESTIMATORS), "v": e.params.get("value")}
    ),
    "band_malformed": lambda e: _("A band is two frequencies [f1, f2] in Hz."),
    "band_order": lambda e: _("The band must satisfy 0 ≤ f1 < f2."),
    "not_finite": lambda e: _("%(name)s must be a finite number.") % {"name": _name(e)},
    "not_positive": lambda e: _("%(name)s must be positive.") % {"name": _name(e)},
    "wrong_type": _wrong_type,
    "unknown_detrend": lambda e: (
        _("detrend must be “constant” or “linear”, not %(v)s.") % {"v": e.params.get("value")}
    ),
    "unknown_window": lambda e: (
        _("The window must be one of %(e)s with %(m)s, not %(v)s.")
        % {
            "e": ", ".join(e.params.get("expected", [])),
            "m": e.params.get("estimator"),
            "v": e.params.get("value"),
        }
    ),
    "option_conflict": _conflict,
    "max_lag_too_long": _too_long,
    "band_above_nyquist": lambda e: (
        _(
            "The band of interest reaches above %(limit)s Hz, the Nyquist frequency of a "
            "record sampled at %(fs)s Hz."
        )
        % {
            "limit": f"{e.params.get('limit', 0):.4g}",
            "fs": f"{e.params.get('fs_hz', 0):.4g}",
        }
    ),
    "record_too_short": lambda e: (
        _("The record is too short for this resolution: %(why)s") % {"why": str(e)}
    ),
}


def option_text(err: OptionError) -> str:
    """The user's words for a refused option (analysis' code and values); ``str(err)`` for a
    code without words."""
    word = _OPTION_WORDING.get(err.code or "")
    return word(err) if word is not None else str(err)


def check_run_options(pair, options: AnalysisOptions) -> None:
    """Refuse, at upload, the analysis options the aligned `pair` cannot take — what the
    worker would otherwise accept and then fail on (``analysis.spectral.check_options``):
    ``ValidationError`` on ``max_lag_s`` (or ``params`` for the band, resolution and
    segment) with the analysis' code."""
    try:
        check_options(len(pair.t), pair.fs, options)
    except OptionError as err:
        raise option_error(err) from err


def _refusals(err: ValidationError) -> list[dict]:
    """A ``ValidationError`` as the upload check's refusals (``code``, ``field``, ``text``)."""
    return [
        {"code": e.code, "field": field, "text": " ".join(e.messages)}
        for field, errors in err.error_dict.items()
        for e in errors
    ]


def _option_refusals(pair, options: AnalysisOptions) -> list[dict]:
    """:func:`check_run_options` as the upload check's refusals (``code``, ``field``, ``text``)."""
    try:
        check_run_options(pair, options)
    except ValidationError as err:
        return _refusals(err)
    return []
