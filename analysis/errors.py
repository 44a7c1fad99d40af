"""Exceptions raised by :mod:`analysis`.

Every error derives from :class:`AnalysisError`, itself a :class:`ValueError`, so the web layer
and the CLI catch one class and show ``str(err)`` to the operator.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "AnalysisError",
    "BenchLimitError",
    "GapError",
    "LogFormatError",
    "RecordTooShortError",
]


class AnalysisError(ValueError):
    """Base class of every error raised by :mod:`analysis`.

    Attributes
    ----------
    code : str or None
        A stable name of the refusal (e.g. ``"not_a_number"``) for a caller that words it in
        another language; None when the refusal has no code yet.
    params : dict
        The refusal's values (numbers, names) that such a wording needs.
    """

    code: str | None = None
    params: dict = {}


class LogFormatError(AnalysisError):
    """A log file that cannot be read as asked.

    Parameters
    ----------
    path : str or os.PathLike
        The file. ``str(err)`` shows its name only; the attribute keeps the full path.
    line : int or None
        1-based physical line number (a CSV header is line 1). None when the problem
        belongs to the whole file (empty file, no usable data) or to an option.
    message : str
        What is wrong, with the offending value.
    expected : str, optional
        What the reader expected instead.
    code : str, optional
        A stable name of the refusal (see :class:`AnalysisError`); ``str(err)`` ignores it.
    params : dict, optional
        The refusal's values for a wording by `code`.

    Notes
    -----
    ``str(err)`` is ``"<file>, line <n>: <message> (expected <expected>)"``; the line part is
    left out when `line` is None and the parenthesis when `expected` is None.
    """

    def __init__(
        self,
        path,
        line: int | None,
        message: str,
        expected: str | None = None,
        *,
        code: str | None = None,
        params: dict | None = None,
    ):
        self.path = str(path)
        self.line = None if line is None else int(line)
        self.message = str(message)
        self.expected = None if expected is None else str(expected)
        self.code = code
        self.params = dict(params or {})
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = Path(self.path).name or self.path
        if self.line is not None:
            where = f"{where}, line {self.line}"
        text = f"{where}: {self.message}"
        if self.expected:
            text = f"{text} (expected {self.expected})"
        return text

    def __reduce__(self):
        # Celery and multiprocessing pickle exceptions; keep the four fields, code and params.
        return (
            type(self),
            (self.path, self.line, self.message, self.expected),
            {"code": self.code, "params": self.params},
        )


class GapError(LogFormatError):
    """A hole in a record's time: a step longer than the gap limit.

    Parameters
    ----------
    path, line, message, expected
        As :class:`LogFormatError`; `line` is the line of the first sample after the hole
        (None when the reader did not keep line numbers: the message then names the sample).
    gap_s : float, optional
        The time step, s.
    t_s : float, optional
        Time of the last sample before the hole, s, on the pair's time base.
    max_gap_s : float, optional
        The limit the step exceeds, s.
    """

    def __init__(
        self,
        path,
        line: int | None,
        message: str,
        expected: str | None = None,
        *,
        gap_s: float | None = None,
        t_s: float | None = None,
        max_gap_s: float | None = None,
        code: str | None = None,
        params: dict | None = None,
    ):
        super().__init__(path, line, message, expected, code=code, params=params)
        self.gap_s = gap_s
        self.t_s = t_s
        self.max_gap_s = max_gap_s

    def __reduce__(self):
        return (type(self), (self.path, self.line, self.message, self.expected), self.__dict__)


class RecordTooShortError(AnalysisError):
    """A record (or an overlap of two records) shorter than the analysis needs.

    Parameters
    ----------
    message : str
        What was asked and what was found.
    duration_s : float, optional
        The duration available, s.
    required_s : float, optional
        The duration needed, s (e.g. the inverse of the requested frequency resolution).
    code, params : optional
        As :class:`LogFormatError`.
    """

    def __init__(
        self,
        message: str,
        *,
        duration_s: float | None = None,
        required_s: float | None = None,
        code: str | None = None,
        params: dict | None = None,
    ):
        self.message = str(message)
        self.duration_s = duration_s
        self.required_s = required_s
        self.code = code
        self.params = dict(params or {})
        super().__init__(self.message)

    def __reduce__(self):
        return (_rebuild, (type(self), self.message, self.__dict__))


class BenchLimitError(AnalysisError):
    """A motion program or a request that exceeds a bench limit (angle, rate, acceleration, band).

    Parameters
    ----------
    message : str
        Which limit, the limit's value and the value asked for.
    limit : str, optional
        Name of the limit, e.g. ``"max_rate_dps"``.
    value, allowed : float, optional
        The value asked for and the limit's value, in the limit's unit.
    """

    def __init__(
        self,
        message: str,
        *,
        limit: str | None = None,
        value: float | None = None,
        allowed: float | None = None,
    ):
        self.message = str(message)
        self.limit = limit
        self.value = value
        self.allowed = allowed
        super().__init__(self.message)

    def __reduce__(self):
        return (_rebuild, (type(self), self.message, self.__dict__))


def _rebuild(cls, message, state):
    err = cls(message)
    err.__dict__.update(state)
    return err


class OptionError(AnalysisError):
    """A refused analysis option: by :class:`analysis.options.AnalysisOptions` (its value, or
    options that contradict each other) or by ``analysis.spectral.check_options`` (what the
    record cannot take).

    Parameters
    ----------
    option : str
        The option's name, a key of a run's params (``"max_lag_s"``, ``"band"``,
        ``"resolution_hz"``, ``"nperseg"``, ``"estimator"``…).
    message : str
        What is wrong, in English.
    code : str
        The options': ``"unknown_parameter"``, ``"column_not_text"``, ``"unknown_on_gap"``,
        ``"unknown_estimator"``, ``"band_malformed"``, ``"band_order"``, ``"wrong_type"``,
        ``"not_finite"``, ``"not_positive"``, ``"unknown_detrend"``, ``"unknown_window"``,
        ``"option_conflict"``; the record's: ``"not_finite"``, ``"max_lag_too_long"``,
        ``"band_above_nyquist"``, ``"record_too_short"``.
    params : dict, optional
        The values a wording needs (``value``, ``limit``, ``fs_hz``, ``duration_s``…).
    """

    def __init__(
        self,
        option: str,
        message: str = "",
        *,
        code: str = "invalid_option",
        params: dict | None = None,
    ):
        self.option = option
        self.message = str(message)
        self.code = code
        self.params = dict(params or {})
        super().__init__(self.message)

    def __reduce__(self):
        return (_rebuild, (type(self), self.option, self.__dict__))
