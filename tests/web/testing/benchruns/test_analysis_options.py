"""The web app's analysis options go through ``analysis.options.AnalysisOptions`` and store,
refuse and word exactly what they did before (issue 20, item 2).

``_before`` is the check of commit f7ac4d4 (``services/options._clean_params`` at once, then the
record-free part of ``analysis.spectral.check_options`` after the log was read), rewritten
without Django: what it stored, the code, field and English words of what it refused, or
``"crash"`` for what it let through to an exception that was not a refusal. Over every pair of
options, good and bad, the service now (``run_options`` at once, ``check_run_options`` with a
record of 10 minutes at 20 Hz) stores the same object (type for type) and refuses with the same
code, field and words; where it refuses what was let through before (and then failed in the
worker, or crashed) the input has one of the problems listed in ``_new_problem``.

One order changed and is left out of the pairs: a ``max_lag_s`` whose product with fs overflows
(1e308 s) is now found with the record, after every record-free refusal (an infinite band edge
beside it is refused first).
"""

from __future__ import annotations

import itertools
import json
import math
import numbers
from types import SimpleNamespace

import pytest
from django.core.exceptions import ValidationError

from analysis.options import AnalysisOptions
from dynerr_web.testing.benchruns.services.options import (
    _clean_params,
    check_run_options,
    run_options,
)

FS = 20.0  # any record rate: the record-bound checks are check_options' (tested elsewhere)
_KEYS = {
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
_NAME = {
    "max_lag_s": "The maximum lag",
    "band": "The band of interest",
    "resolution_hz": "The resolution",
    "nperseg": "The segment length",
}
#: A record of 10 minutes at FS (what check_run_options reads of the aligned pair).
PAIR = SimpleNamespace(t=range(12000), fs=FS)


class _Refused(Exception):
    def __init__(self, code, field, text):
        super().__init__(text)
        self.code, self.field, self.text = code, field, text


def _before(p: dict):
    """f7ac4d4: ``("stored", params)``, ``("refused", code, field, text)`` or ``("crash",)``."""
    try:
        return ("stored", _before_checks(p))
    except _Refused as r:
        return ("refused", r.code, r.field, r.text)
    except (TypeError, ValueError, OverflowError, ArithmeticError):
        return ("crash",)


def _before_checks(p: dict) -> dict:  # noqa: C901 - the old code, branch for branch
    params = dict(p)
    unknown = set(params) - _KEYS
    if unknown:
        text = "Unknown analysis parameters: {}.".format(", ".join(sorted(unknown)))
        raise _Refused("unknown_parameter", "params", text)
    for k in ("time_col", "reference_col", "device_col"):
        value = params.get(k)
        if value is None or (isinstance(value, str) and not value.strip()):
            params.pop(k, None)
        elif not isinstance(value, str):
            text = f"{k} names a column: a text, not {value}."
            raise _Refused("column_not_text", "params", text)
        else:
            params[k] = value.strip()
    on_gap = params.get("on_gap")
    if on_gap in (None, "refuse"):
        params.pop("on_gap", None)
    elif on_gap != "split":
        text = f"on_gap must be “refuse” or “split”, not {on_gap}."
        raise _Refused("unknown_on_gap", "params", text)
    est = params.setdefault("estimator", "blackman-tukey")
    if est not in ("blackman-tukey", "welch"):
        text = f"Estimator must be one of blackman-tukey, welch, not {est}."
        raise _Refused("unknown_estimator", "params", text)
    band = params.get("band")
    if band is not None:
        try:
            lo, hi = (float(v) for v in band)
        except (TypeError, ValueError):
            raise _Refused(
                "band_malformed", "params", "A band is two frequencies [f1, f2] in Hz."
            ) from None
        if not 0 <= lo < hi:
            raise _Refused("band_order", "params", "The band must satisfy 0 ≤ f1 < f2.")
        params["band"] = [lo, hi]
    # check_options, after the log was read (its record-free part)
    for name in ("max_lag_s", "resolution_hz"):
        value = params.get(name)
        if value is None:
            continue
        field = "max_lag_s" if name == "max_lag_s" else "params"
        v = float(value)
        if not math.isfinite(v) or not math.isfinite(v * FS):
            raise _Refused("not_finite", field, f"{_NAME[name]} must be a finite number.")
        if not v > 0:
            raise _Refused("not_positive", field, f"{_NAME[name]} must be positive.")
    nperseg = params.get("nperseg")
    if nperseg is not None and int(nperseg) < 8:
        raise _Refused("not_positive", "params", "The segment length must be positive.")
    if params.get("band"):
        f1, f2 = params["band"]
        if not (math.isfinite(f1) and math.isfinite(f2)):
            raise _Refused("not_finite", "params", "The band of interest must be a finite number.")
    if params.get("max_lag_s") is not None and not params["max_lag_s"] > 0:  # the engine's
        raise AssertionError("unreachable: refused above")  # (a text raised TypeError here)
    return params


def _is_real(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _new_problem(p: dict) -> bool:
    """An option the worker refused (or crashed on) after the upload had been accepted."""
    method = p.get("estimator") if p.get("estimator") in ("blackman-tukey", "welch") else None
    method = method or "blackman-tukey"
    windows = {"blackman-tukey": ("parzen", "tukey-hanning", "bartlett"), "welch": ("hann",)}
    checks = [
        any(p.get(k) is not None and not _is_real(p[k]) for k in ("max_lag_s", "resolution_hz")),
        p.get("nperseg") is not None
        and not (_is_real(p["nperseg"]) and float(p["nperseg"]).is_integer()),
        p.get("max_gap_s") is not None
        and not (_is_real(p["max_gap_s"]) and 0 < p["max_gap_s"] < math.inf),
        p.get("compensate_latency") is not None and not isinstance(p["compensate_latency"], bool),
        p.get("detrend") is not None and p["detrend"] not in ("constant", "linear"),
        p.get("window") is not None and p["window"] not in windows[method],
        p.get("max_lag_s") is not None and method != "blackman-tukey",
        p.get("nperseg") is not None and method != "welch",
        p.get("resolution_hz") is not None
        and (p.get("max_lag_s") is not None or p.get("nperseg") is not None),
    ]
    return any(checks)


def _now(p: dict):
    """The service today: ``("stored", params)`` or ``("refused", code, field, text)``."""
    try:
        stored = _clean_params(p)
        check_run_options(PAIR, AnalysisOptions.from_params(stored))
        return ("stored", stored)
    except ValidationError as err:
        (field, errors), *_ = err.error_dict.items()
        return ("refused", errors[0].code, field, " ".join(errors[0].messages))


#: Good and bad values of each key (absent is one more).
VALUES: dict[str, list] = {
    "estimator": ["blackman-tukey", "welch", "bt", None, 5],
    "max_lag_s": [12.0, 60, None, -5, 0, math.nan, math.inf, "10", True],
    "resolution_hz": [0.05, None, -1.0],
    "nperseg": [256, 64.0, None, 4, 256.5, "x"],
    "band": [
        [0.05, 2.0],
        (0, 1),
        "12",
        None,
        [2.0, 1.0],
        [1, 1],
        "x",
        [math.nan, 1],
        [0, math.inf],
    ],
    "detrend": ["linear", "constant", None, "quadratic", ""],
    "window": ["parzen", "hann", None, "kaiser"],
    "compensate_latency": [True, False, None, 1],
    "max_gap_s": [5.0, 2, None, -1.0],
    "on_gap": ["split", "refuse", None, "ignore"],
    "time_col": ["t", "  Roll (deg) ", "", None, 7],
    "reference_col": ["x"],
    "device_col": ["y"],
    "frobnicate": [1],
}
_ABSENT = object()


def _inputs():
    yield {}
    keys = list(VALUES)
    for a, b in itertools.combinations(keys, 2):
        for va, vb in itertools.product([_ABSENT, *VALUES[a]], [_ABSENT, *VALUES[b]]):
            yield {k: v for k, v in ((a, va), (b, vb)) if v is not _ABSENT}


def _same(a: dict, b: dict) -> bool:
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def test_every_pair_of_options_is_stored_or_refused_as_before():
    tally = {"same store": 0, "same refusal": 0, "refused at upload now": 0}
    for p in _inputs():
        before, now = _before(p), _now(p)
        if before[0] == "stored" and now[0] == "stored":
            assert _same(now[1], before[1]), (p, before, now)  # type for type
            tally["same store"] += 1
        elif now == before:  # the code, the field and the words
            tally["same refusal"] += 1
        else:  # accepted, or crashed, or refused for another of its problems, before
            assert now[0] == "refused" and _new_problem(p), (p, before, now)
            tally["refused at upload now"] += 1
    assert min(tally.values()) > 50, tally


def test_an_overflowing_lag_is_still_refused_with_the_record():
    assert _before({"max_lag_s": 1e308}) == _now({"max_lag_s": 1e308})
    assert _now({"max_lag_s": 1e308})[1:3] == ("not_finite", "max_lag_s")


def test_what_is_stored_reads_back_through_the_options_unchanged():
    n = 0
    for p in _inputs():
        now = _now(p)
        if now[0] == "stored":
            stored = now[1]
            assert _same(AnalysisOptions.from_params(stored).to_params(), stored), p
            n += 1
    assert n > 500


def test_a_new_run_states_its_estimator_as_it_always_did():
    assert _clean_params(None) == {"estimator": "blackman-tukey"}
    assert _clean_params({"max_lag_s": 12}) == {"max_lag_s": 12, "estimator": "blackman-tukey"}
    assert run_options({"estimator": "welch"}).to_params() == {"estimator": "welch"}
    assert run_options(AnalysisOptions()).estimator == "blackman-tukey"


@pytest.mark.parametrize(
    ("params", "field", "code"),
    [
        ({"max_lag_s": -5}, "max_lag_s", "not_positive"),
        ({"estimator": "welch", "max_lag_s": 10.0}, "max_lag_s", "option_conflict"),
        ({"band": [2, 1]}, "params", "band_order"),
        ({"nperseg": 256}, "params", "option_conflict"),
    ],
)
def test_a_refused_option_is_shown_on_the_field_of_its_name(params, field, code):
    with pytest.raises(ValidationError) as info:
        run_options(params)
    assert [(f, e[0].code) for f, e in info.value.error_dict.items()] == [(field, code)]


def test_the_new_refusals_are_worded_in_russian_too():
    from django.utils import translation

    with translation.override("ru"):
        now = _now({"estimator": "welch", "max_lag_s": 10.0})
        assert now[1] == "option_conflict"
        assert now[3] == "Максимальный сдвиг: только для метода blackman-tukey."
        assert _now({"max_lag_s": "10"})[3] == "Максимальный сдвиг: нужно число, а не 10."
