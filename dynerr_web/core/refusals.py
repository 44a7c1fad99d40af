"""Wording of the analysis refusals in the user's language.

:mod:`analysis` stays free of Django: its errors carry an English ``str(err)`` (what the
command line prints and the API's ``error`` text keeps) plus a stable ``code`` and the
``params`` a wording needs. This module words the common codes with gettext, as
:mod:`dynerr_web.core.findings` words the findings; an error without a code, or with a code
not worded here, keeps its English text.

Covered codes: ``not_a_number``, ``time_not_a_number``, ``time_backwards``,
``time_duplicated``, ``time_gap``, ``hole``, ``empty_file``, ``compressed``, ``binary_file``,
``binary_nul``, ``binary_control``, ``no_data_rows``, ``header_is_numbers``, ``field_count``,
``no_time_column``, ``unknown_column``, ``no_value_column``, ``missing_channels``,
``no_overlap``, ``overlap_too_short``, ``split_too_short``, ``too_few_samples``,
``record_too_short``, ``heading_step``, ``heading_error_jump``, ``ambiguous_column``,
``constant_signal``.

The readers' English texts name the command-line/API options (``reference_col=``,
``on_gap='split'``…), which the API keeps. The browser's upload form offers controls instead:
:func:`form_refusal_text` words the codes of :data:`FORM_CODES` (in every language, English
too) naming those controls — :data:`COLUMNS_CONTROL` (the column pickers) and
:data:`SPLIT_CONTROL` (the "split at the gap" choice).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from django.core.exceptions import ValidationError
from django.utils.translation import get_language, gettext_lazy, pgettext
from django.utils.translation import gettext as _

from .findings import _n

__all__ = [
    "COLUMNS_CONTROL",
    "FORM_CODES",
    "REFUSAL_CODES",
    "SPLIT_CONTROL",
    "form_refusal_text",
    "refusal_error",
    "refusal_text",
]

#: The upload form's controls a refusal may point to (their labels, one source for both).
COLUMNS_CONTROL = gettext_lazy("Columns of the log")
SPLIT_CONTROL = gettext_lazy("Split at the gap")


def _cols(names) -> str:
    return ", ".join(f"«{c}»" for c in names or [])


def _not_a_number(p: dict) -> str:
    value = p.get("value")
    if value in (None, ""):
        return _(
            "column «%(col)s»: an empty value (expected a finite number with the decimal "
            "separator «%(dec)s»)"
        ) % {"col": p.get("column", ""), "dec": p.get("decimal")}
    return _(
        "column «%(col)s»: «%(v)s» is not a number (expected a finite number with the "
        "decimal separator «%(dec)s»)"
    ) % {"col": p.get("column", ""), "v": value, "dec": p.get("decimal")}


def _time_not_a_number(p: dict) -> str:
    return _(
        "time column «%(col)s»: «%(v)s» is not a time (expected seconds, e.g. 0.125, or "
        "an ISO 8601 timestamp)"
    ) % {"col": p.get("column", ""), "v": p.get("value", "")}


def _time_backwards(p: dict) -> str:
    return _(
        "the time %(t)s s goes back from %(prev)s s on line %(line)s (expected strictly "
        "increasing time)"
    ) % {"t": _n(p.get("t_s"), 6), "prev": _n(p.get("prev_t_s"), 6), "line": p.get("prev_line")}


def _time_duplicated(p: dict) -> str:
    return _("the time %(t)s s repeats line %(line)s (expected strictly increasing time)") % {
        "t": _n(p.get("t_s"), 6),
        "line": p.get("prev_line"),
    }


def _time_gap(p: dict) -> str:
    return _(
        "a gap of %(gap)s s in time after line %(line)s (expected time steps of at most %(max)s s)"
    ) % {"gap": _n(p.get("gap_s"), 4), "line": p.get("prev_line"), "max": _n(p.get("max_gap_s"), 4)}


def _hole(p: dict) -> str:
    return _(
        "a hole in time: %(gap)s s from t = %(a)s s to %(b)s s (about %(k)s samples "
        "missing at the median step %(h)s s). Expected time steps of at most %(max)s s, "
        "or the option to evaluate the longest part between holes."
    ) % {
        "gap": _n(p.get("gap_s"), 4),
        "a": _n(p.get("from_s"), 6),
        "b": _n(p.get("to_s"), 6),
        "k": p.get("missing"),
        "h": _n(p.get("step_s")),
        "max": _n(p.get("max_gap_s")),
    }


def _empty_file(p: dict) -> str:
    return _("the file is empty (expected a header and data rows, or NMEA sentences)")


_TEXT_LOG = lambda: _("a CSV/TSV or NMEA 0183 text log")  # noqa: E731


def _kind(what: str) -> str:
    """The kind of a refused file (the readers name it in English) in the active language."""
    w = str(what or "")
    for word, fmt in (
        (" image", _("%(f)s image")),
        (" document", _("%(f)s document")),
        (" executable", _("%(f)s executable")),
        (" database", _("%(f)s database")),
        ("-compressed file", _("%(f)s-compressed file")),
        (" archive", _("%(f)s archive")),
    ):
        if word in w:
            name = w.split(word)[0]
            for article in ("an old ", "an empty ", "a ", "an "):
                name = name.removeprefix(article)
            return fmt % {"f": name}
    known = {
        "binary data": _("binary data"),
        "numpy .npy array": _("numpy .npy array"),
        "HDF5 file": _("HDF5 file"),
    }
    return str(known.get(w, w))


def _format_name(what: str) -> str:
    """ "a gzip-compressed file" → "gzip", "a 7-Zip archive" → "7-Zip"."""
    name = str(what or "")
    for article in ("an empty ", "a ", "an "):
        name = name.removeprefix(article)
    return name.removesuffix("-compressed file").removesuffix(" archive")


def _compressed(p: dict) -> str:
    what = _format_name(p.get("what", ""))
    if p.get("archive"):
        return _(
            "the file is an archive (%(what)s): extract the log and upload it (expected %(log)s)"
        ) % {"what": what, "log": _TEXT_LOG()}
    return _(
        "the file is compressed (%(what)s): decompress it and upload the log itself "
        "(expected %(log)s)"
    ) % {"what": what, "log": _TEXT_LOG()}


def _binary_file(p: dict) -> str:
    return _("not a text log: the file looks like a binary file (%(what)s) (expected %(log)s)") % {
        "what": _kind(p.get("what", "")),
        "log": _TEXT_LOG(),
    }


def _binary_at(p: dict) -> str:
    return _("not a text log: binary bytes from byte %(at)s on (expected %(log)s)") % {
        "at": p.get("byte"),
        "log": _TEXT_LOG(),
    }


def _no_data_rows(p: dict) -> str:
    return _("no data rows after the header (expected at least one data row)")


def _header_is_numbers(p: dict) -> str:
    return _(
        "the first line holds numbers, not column names (expected a header line naming "
        "the columns, e.g. t,x,y)"
    )


def _field_count(p: dict) -> str:
    return _("%(n)s fields (expected %(k)s fields as in the header on line %(line)s)") % {
        "n": p.get("fields"),
        "k": p.get("expected"),
        "line": p.get("header_line"),
    }


def _no_time_column(p: dict) -> str:
    return _(
        "no time column among %(cols)s (expected a column named t, time, time_s, t_s or "
        "timestamp, or a sample rate for a file without time)"
    ) % {"cols": _cols(p.get("columns"))}


def _unknown_column(p: dict) -> str:
    return _("no column named «%(col)s» (expected one of %(cols)s)") % {
        "col": p.get("column", ""),
        "cols": _cols(p.get("columns")),
    }


def _no_value_column(p: dict) -> str:
    return _("no numeric value column (expected a reference and/or device column)")


def _missing_channels(p: dict) -> str:
    names = {"reference": _("reference"), "device": _("device")}
    return _(
        "missing column: %(what)s (expected columns named x/ref/reference/bench and "
        "y/device/dut/output, or a separate bench log)"
    ) % {"what": ", ".join(str(names.get(m, m)) for m in p.get("missing") or [])}


def _overlap(p: dict, code: str) -> str:
    if code == "no_overlap":
        text = _("the two records do not overlap in time (they need %(need)s s in common)") % {
            "need": _n(p.get("required_s"), 4)
        }
    else:
        text = _(
            "the records overlap for %(t)s s (%(k)s samples), they need %(need)s s and 8 samples"
        ) % {
            "t": _n(p.get("duration_s"), 3),
            "k": p.get("samples"),
            "need": _n(p.get("required_s"), 4),
        }
    if p.get("one_clock"):
        text += "; " + _(
            "the two logs' relative times were taken as one clock (the option "
            "“logs start together” takes both as starting at their first samples)"
        )
    return text


def _split_too_short(p: dict) -> str:
    return _("split at %(k)s holes, the longest part lasts %(t)s s; %(need)s s are needed") % {
        "k": p.get("holes"),
        "t": _n(p.get("duration_s"), 3),
        "need": _n(p.get("required_s"), 4),
    }


def _too_few_samples(p: dict) -> str:
    return _(
        "the record of %(n)s samples is too short for a spectral estimate (expected at least %(k)s)"
    ) % {"n": p.get("samples"), "k": p.get("required")}


def _record_too_short(p: dict) -> str:
    return _(
        "the record of %(t)s s is too short for the requested analysis: it needs at least "
        "%(need)s s"
    ) % {"t": _n(p.get("duration_s"), 4), "need": _n(p.get("required_s"), 4)}


def _heading_step(p: dict) -> str:
    return _(
        "the heading changes by %(d)s° between successive samples (%(a)s° → %(b)s°): "
        "interpolating it could alias a turn by 360° (expected successive headings within "
        "%(lim)s°, or this log as the low-rate clock)"
    ) % {
        "d": _n(p.get("step_deg"), 4),
        "a": _n(p.get("from_deg"), 6),
        "b": _n(p.get("to_deg"), 6),
        "lim": _n(p.get("limit_deg")),
    }


def _heading_error_jump(p: dict) -> str:
    if p.get("from_deg") is not None:
        what = _("jumps from %(a)s° to %(b)s°") % {
            "a": _n(p.get("from_deg"), 5),
            "b": _n(p.get("to_deg"), 5),
        }
    else:
        what = _("reaches %(b)s°") % {"b": _n(p.get("to_deg"), 5)}
    return _(
        "the error y − x %(what)s (a heading across north?); expected the heading "
        "option, which wraps the error into (−180°, 180°]"
    ) % {"what": what}


def _ambiguous_column(p: dict) -> str:
    roles = {"time": pgettext("column role", "time"), "reference": _("reference")}
    roles["device"] = _("device")
    return _("%(n)s %(role)s columns: %(cols)s (expected one)") % {
        "n": len(p.get("columns") or []),
        "role": roles.get(p.get("role", ""), p.get("role", "")),
        "cols": _cols(p.get("columns")),
    }


def _constant_signal(p: dict) -> str:
    return _(
        "the channel «%(ch)s» does not vary over the record (every sample is %(v)s %(unit)s): "
        "no motion to test, or a frozen output; expected a record of the bench moving, with "
        "both signals varying"
    ) % {"ch": p.get("channel", ""), "v": _n(p.get("value"), 6), "unit": p.get("unit", "")}


_WORDING: dict[str, Callable[[dict], str]] = {
    "ambiguous_column": _ambiguous_column,
    "not_a_number": _not_a_number,
    "time_not_a_number": _time_not_a_number,
    "time_backwards": _time_backwards,
    "time_duplicated": _time_duplicated,
    "time_gap": _time_gap,
    "hole": _hole,
    "empty_file": _empty_file,
    "compressed": _compressed,
    "binary_file": _binary_file,
    "binary_nul": _binary_at,
    "binary_control": _binary_at,
    "no_data_rows": _no_data_rows,
    "header_is_numbers": _header_is_numbers,
    "field_count": _field_count,
    "no_time_column": _no_time_column,
    "unknown_column": _unknown_column,
    "no_value_column": _no_value_column,
    "missing_channels": _missing_channels,
    "no_overlap": lambda p: _overlap(p, "no_overlap"),
    "overlap_too_short": lambda p: _overlap(p, "overlap_too_short"),
    "split_too_short": _split_too_short,
    "too_few_samples": _too_few_samples,
    "record_too_short": _record_too_short,
    "heading_step": _heading_step,
    "heading_error_jump": _heading_error_jump,
    "constant_signal": _constant_signal,
}

#: The refusal codes worded here.
REFUSAL_CODES = frozenset(_WORDING)


def refusal_text(err) -> str:
    """An :class:`analysis.errors.AnalysisError` worded in the active language.

    In English, or for an error without a worded code, this is ``str(err)`` itself (the text
    the command line prints and tests pin); otherwise "<file>, line <n>: <worded message>".
    """
    code = getattr(err, "code", None)
    word = _WORDING.get(code) if code else None
    if word is None or (get_language() or "en").split("-")[0] == "en":
        return str(err)
    try:
        text = word(dict(getattr(err, "params", None) or {}))
    except (TypeError, ValueError, KeyError):
        return str(err)
    return _where(err, text)


# ---- the upload form's wording: controls, not options ----------------------------------------


def _choose_columns() -> str:
    return _(
        "choose the columns under “%(control)s” (the preview lists the columns found), or "
        "name them t/time/время, x/ref/эталон and y/device/прибор in the file"
    ) % {"control": COLUMNS_CONTROL}


def _form_no_time_column(p: dict) -> str:
    return _("no time column among %(cols)s: %(choose)s") % {
        "cols": _cols(p.get("columns")),
        "choose": _choose_columns(),
    }


def _form_missing_channels(p: dict) -> str:
    names = {"reference": _("reference"), "device": _("device")}
    what = ", ".join(str(names.get(m, m)) for m in p.get("missing") or [])
    text = _("no %(what)s column recognised") % {"what": what}
    if p.get("columns"):
        text += " " + _("among %(cols)s") % {"cols": _cols(p.get("columns"))}
    return text + ": " + _choose_columns() + "; " + _("or add the bench log as a separate file")


def _form_unknown_column(p: dict) -> str:
    return _(
        "no column named «%(col)s» (the file has %(cols)s): choose another under “%(control)s”"
    ) % {"col": p.get("column", ""), "cols": _cols(p.get("columns")), "control": COLUMNS_CONTROL}


def _form_ambiguous_column(p: dict) -> str:
    return (
        _ambiguous_column(p)
        + ": "
        + _("choose the one to use under “%(control)s”") % {"control": COLUMNS_CONTROL}
    )


def _form_hole(p: dict) -> str:
    return _(
        "a hole in time: %(gap)s s from t = %(a)s s to %(b)s s (about %(k)s samples "
        "missing at the median step %(h)s s, more than %(max)s s). Tick “%(control)s” to "
        "evaluate the longest part between holes, or upload a log without the hole."
    ) % {
        "gap": _n(p.get("gap_s"), 4),
        "a": _n(p.get("from_s"), 6),
        "b": _n(p.get("to_s"), 6),
        "k": p.get("missing"),
        "h": _n(p.get("step_s")),
        "max": _n(p.get("max_gap_s")),
        "control": SPLIT_CONTROL,
    }


_FORM_WORDING: dict[str, Callable[[dict], str]] = {
    "no_time_column": _form_no_time_column,
    "missing_channels": _form_missing_channels,
    "unknown_column": _form_unknown_column,
    "ambiguous_column": _form_ambiguous_column,
    "hole": _form_hole,
}

#: Refusal codes whose reader text names an option the upload form offers as a control.
FORM_CODES = frozenset(_FORM_WORDING)


def form_refusal_text(err) -> str:
    """:func:`refusal_text` for the browser's upload form.

    The codes of :data:`FORM_CODES` are worded in every language (English too) naming the
    form's controls ("Columns of the log", "Split at the gap") instead of the options
    ``time_col=``, ``reference_col=``, ``device_col=``, ``on_gap='split'`` the reader's
    English text names; every other refusal is :func:`refusal_text`.
    """
    code = getattr(err, "code", None)
    word = _FORM_WORDING.get(code) if code else None
    if word is None:
        return refusal_text(err)
    try:
        text = word(dict(getattr(err, "params", None) or {}))
    except (TypeError, ValueError, KeyError):
        return refusal_text(err)
    return _where(err, text)


def _where(err, text: str) -> str:
    """ "<file>, line <n>: <text>" (the text capitalised when no file is named)."""
    path = getattr(err, "path", None)
    if not path:
        return text[:1].upper() + text[1:]
    where = Path(path).name or path
    line = getattr(err, "line", None)
    if line is not None:
        where = _("%(file)s, line %(line)s") % {"file": where, "line": line}
    return f"{where}: {text}"


def refusal_error(err, wording: Callable[[Any], str] | None = None) -> ValidationError:
    """A ``ValidationError`` carrying :func:`refusal_text` (or `wording`'s text) and the
    refusal's code (``"log_refused"`` when the error has none)."""
    return ValidationError(
        (wording or refusal_text)(err),
        code=getattr(err, "code", None) or "log_refused",
        params=None,
    )
