"""The analysis options of a run: one definition for the web app (form, API, worker) and the CLI.

A bench run (or a sea trial) stores its options as a JSON object, the run's ``params``
(``{"estimator": "welch", "band": [0.05, 2.0], ...}``); the command line takes the same
options as flags. :class:`AnalysisOptions` is that object typed and checked once:
:meth:`AnalysisOptions.from_params` refuses an unknown key, a value of the wrong type or out
of range, and options that contradict each other, each with an
:class:`~analysis.errors.OptionError` carrying a stable ``code``, the option's name and the
values a wording needs; :meth:`AnalysisOptions.to_params` gives the stored object back key for
key (stored results hash it); :meth:`~AnalysisOptions.engine_kwargs`,
:meth:`~AnalysisOptions.pair_kwargs` and :meth:`~AnalysisOptions.read_kwargs` are the options of
:func:`analysis.spectral.evaluate`, :func:`analysis.prepare.load_pair` and
:func:`analysis.readers.read_log`. What needs the record (a maximum lag longer than a fifth of
it, a band above its Nyquist frequency) is :func:`analysis.spectral.check_options`'s.

Pure Python, like :mod:`analysis.estimators`: the command line's ``--help`` imports no numpy.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from analysis.errors import OptionError
from analysis.estimators import DEFAULT_ESTIMATOR, ESTIMATOR_WINDOWS, ESTIMATORS

__all__ = [
    "COLUMN_OPTIONS",
    "DETRENDS",
    "MIN_NPERSEG",
    "ON_GAP",
    "PARAM_KEYS",
    "AnalysisOptions",
]

#: The options naming the columns of a run's first log (:func:`analysis.readers.read_log`'s).
COLUMN_OPTIONS: tuple[str, ...] = ("time_col", "reference_col", "device_col")
#: What a hole in time does: refuse the log (the default) or evaluate the longest part.
ON_GAP: tuple[str, ...] = ("refuse", "split")
#: What may be removed from x and y besides their means.
DETRENDS: tuple[str, ...] = ("constant", "linear")
#: The shortest Welch segment, samples.
MIN_NPERSEG = 8
#: Every key a run's ``params`` may hold, in :class:`AnalysisOptions`' order.
PARAM_KEYS: tuple[str, ...] = (
    "estimator",
    "max_lag_s",
    "resolution_hz",
    "nperseg",
    "band",
    "detrend",
    "window",
    "compensate_latency",
    "max_gap_s",
    "on_gap",
    *COLUMN_OPTIONS,
)
#: Keys whose ``null`` is dropped, not kept (a blank column choice, ``on_gap`` not chosen).
_DROPPED_WHEN_NULL = frozenset({*COLUMN_OPTIONS, "on_gap"})
#: Options that only one estimator takes.
_ESTIMATOR_OF = {"max_lag_s": "blackman-tukey", "nperseg": "welch"}


class _Null:
    """A ``null`` estimator in the params: refused, as the web app always has (a run that
    states its estimator names one)."""

    def __repr__(self) -> str:
        return "None"


_NULL: Any = _Null()


def _refuse(option: str, message: str, code: str, **params: Any) -> OptionError:
    return OptionError(option, message, code=code, params=params)


def _is_real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _as_float(value) -> float:
    """``float(value)``; an integer too large for a float is infinite (``10**400``)."""
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf


@dataclass(frozen=True)
class AnalysisOptions:
    """The options of one analysis, checked when made (directly or by :meth:`from_params`).

    Every field left at its default is "not stated": :meth:`to_params` leaves it out and the
    engine takes its own default. Numbers keep the type they were given (an ``int`` stays an
    ``int``), so that the stored object, and every hash over it, is given back unchanged.

    Parameters
    ----------
    estimator : {"blackman-tukey", "welch"}, optional
        Estimator of the error PSD (:data:`analysis.estimators.ESTIMATORS`, canonical names
        only). Default (None): :data:`~analysis.estimators.DEFAULT_ESTIMATOR`, see
        :attr:`method`.
    max_lag_s : float, optional
        Blackman–Tukey maximum lag ``M/fs``, s; finite and positive. Default a tenth of the
        record.
    resolution_hz : float, optional
        Requested resolution bandwidth, Hz, instead of `max_lag_s` / `nperseg`; finite and
        positive.
    nperseg : int, optional
        Welch segment length, samples; a whole number of at least :data:`MIN_NPERSEG`.
    band : (float, float), optional
        Band of interest ``[f1, f2]``, Hz, in which σ is reported as well: finite,
        ``0 ≤ f1 < f2``. Given as any pair of numbers; kept as floats.
    detrend : {"constant", "linear"}, optional
        What is removed from x and y besides their means.
    window : str, optional
        The estimator's window (:data:`analysis.estimators.ESTIMATOR_WINDOWS`): a lag window
        for Blackman–Tukey (``"parzen"`` default, ``"tukey-hanning"``, ``"bartlett"``),
        ``"hann"`` for Welch.
    compensate_latency : bool, optional
        Shift the device by its estimated latency before the error is formed.
    max_gap_s : float, optional
        A time step longer than this, s, is a hole in the log; finite and positive.
    on_gap : {"refuse", "split"}
        A hole in time refuses the log (default; not stored) or the longest part between holes
        is evaluated.
    time_col, reference_col, device_col : str, optional
        The columns of the run's first log, when the reader does not recognise their names;
        surrounding blanks are removed and a blank choice is no choice.
    null_keys : frozenset of str
        Keys stated as ``null`` in the params (``{"max_lag_s": None}``): the same as not
        stated, kept so that :meth:`to_params` gives the object back.

    Raises
    ------
    OptionError
        The first option that is refused, with its code (see :meth:`from_params`).

    Examples
    --------
    >>> opts = AnalysisOptions.from_params({"estimator": "welch", "band": [0, 2]})
    >>> opts.band, opts.method
    ((0.0, 2.0), 'welch')
    >>> opts.to_params()
    {'estimator': 'welch', 'band': [0.0, 2.0]}
    """

    estimator: str | None = None
    max_lag_s: float | None = None
    resolution_hz: float | None = None
    nperseg: int | None = None
    band: tuple[float, float] | None = None
    detrend: str | None = None
    window: str | None = None
    compensate_latency: bool | None = None
    max_gap_s: float | None = None
    on_gap: str = "refuse"
    time_col: str | None = None
    reference_col: str | None = None
    device_col: str | None = None
    null_keys: frozenset[str] = field(default=frozenset(), repr=False)

    # ---- making ------------------------------------------------------------------------------

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None) -> AnalysisOptions:
        """The options a run's ``params`` state, checked.

        Parameters
        ----------
        params : mapping or None
            The stored (or submitted) object: the keys of :data:`PARAM_KEYS`, each optional.
            A ``null`` column choice or ``on_gap`` is dropped, a ``null`` estimator refused;
            any other ``null`` is kept as "not stated" (:attr:`null_keys`).

        Returns
        -------
        AnalysisOptions

        Raises
        ------
        OptionError
            The first refusal, with ``err.option`` the option's name and ``err.params`` the
            values, found in this order (the order the web app has always refused them in):
            ``unknown_parameter`` (``names``: the unknown keys); ``column_not_text``,
            ``unknown_on_gap``, ``unknown_estimator`` (``value``; ``expected``);
            ``band_malformed``, ``band_order`` (``value``); for ``max_lag_s``,
            ``resolution_hz`` then ``nperseg``: ``wrong_type`` (``value``, ``expected``:
            ``"number"``, ``"integer"``), ``not_finite``, ``not_positive`` (``value``;
            ``nperseg`` below :data:`MIN_NPERSEG`, with ``minimum``); ``not_finite`` for an
            infinite band edge; the same three for ``max_gap_s``; ``unknown_detrend``,
            ``unknown_window`` (``value``, ``expected``, ``estimator``), ``wrong_type`` for a
            ``compensate_latency`` that is not a boolean (``expected="boolean"``); and
            ``option_conflict`` (``options``; ``estimator`` and ``applies_to`` when the
            option is the other estimator's; ``max_lag_s`` or ``nperseg`` with
            ``resolution_hz``).

        Examples
        --------
        >>> AnalysisOptions.from_params({"max_lag_s": -5})
        Traceback (most recent call last):
        ...
        analysis.errors.OptionError: max_lag_s must be positive, got -5
        """
        given = dict(params or {})
        unknown = sorted(set(given) - set(PARAM_KEYS), key=str)
        if unknown:
            raise _refuse(
                str(unknown[0]),
                f"unknown analysis parameters: {', '.join(map(str, unknown))} "
                f"(expected {', '.join(PARAM_KEYS)})",
                "unknown_parameter",
                names=[str(k) for k in unknown],
            )
        if "estimator" in given and given["estimator"] is None:
            given["estimator"] = _NULL
        nulls = {k for k, v in given.items() if v is None and k not in _DROPPED_WHEN_NULL}
        values = {k: v for k, v in given.items() if v is not None}
        return cls(**values, null_keys=frozenset(nulls))

    def __post_init__(self) -> None:
        # Normalised (a frozen dataclass: object.__setattr__) and checked in the order the web
        # app has always refused them: what it refused at once (keys, columns, on_gap, the
        # estimator, the band's shape and order), then what it refused with the record read
        # (the numbers), then what only the worker used to refuse (the rest).
        self._check_choices()
        if self.band is not None:
            object.__setattr__(self, "band", _band_pair(self.band))
        _check_positive("max_lag_s", self.max_lag_s)
        _check_positive("resolution_hz", self.resolution_hz)
        _check_nperseg(self.nperseg)
        if self.band is not None and not math.isfinite(self.band[1]):
            raise _refuse(
                "band", "band edges must be finite numbers", "not_finite", value=list(self.band)
            )
        _check_positive("max_gap_s", self.max_gap_s)
        self._check_engine_choices()
        self._check_conflicts()
        stated_too = {k for k in self.null_keys if getattr(self, k, None) is not None}
        if not self.null_keys <= set(PARAM_KEYS) - _DROPPED_WHEN_NULL or stated_too:
            raise ValueError(f"null_keys {sorted(self.null_keys)} are not null options")

    def _check_choices(self) -> None:
        """The column choices (stripped; a blank one is none), ``on_gap``, the estimator."""
        for name in COLUMN_OPTIONS:
            value = getattr(self, name)
            if isinstance(value, str):
                object.__setattr__(self, name, value.strip() or None)
            elif value is not None:
                raise _refuse(
                    name,
                    f"{name} names a column: a text, not {value!r}",
                    "column_not_text",
                    value=value,
                )
        if self.on_gap is None:
            object.__setattr__(self, "on_gap", ON_GAP[0])
        if self.on_gap not in ON_GAP:
            raise _refuse(
                "on_gap",
                f"on_gap must be 'refuse' or 'split', got {self.on_gap!r}",
                "unknown_on_gap",
                value=self.on_gap,
            )
        if self.estimator is not None and self.estimator not in ESTIMATORS:
            value = None if self.estimator is _NULL else self.estimator
            raise _refuse(
                "estimator",
                f"estimator must be one of {', '.join(ESTIMATORS)}, got {value!r}",
                "unknown_estimator",
                value=value,
                expected=list(ESTIMATORS),
            )

    def _check_engine_choices(self) -> None:
        """``detrend``, the window (the estimator's), ``compensate_latency``."""
        if self.detrend is not None and self.detrend not in DETRENDS:
            raise _refuse(
                "detrend",
                f"detrend must be 'constant' or 'linear', got {self.detrend!r}",
                "unknown_detrend",
                value=self.detrend,
                expected=list(DETRENDS),
            )
        windows = ESTIMATOR_WINDOWS[self.method]
        if self.window is not None and self.window not in windows:
            raise _refuse(
                "window",
                f"window {self.window!r} is not one of {self.method}'s "
                f"(expected {', '.join(windows)})",
                "unknown_window",
                value=self.window,
                expected=list(windows),
                estimator=self.method,
            )
        if self.compensate_latency is not None and not isinstance(self.compensate_latency, bool):
            raise _refuse(
                "compensate_latency",
                f"compensate_latency must be true or false, got {self.compensate_latency!r}",
                "wrong_type",
                value=self.compensate_latency,
                expected="boolean",
            )

    def _check_conflicts(self) -> None:
        for name, owner in _ESTIMATOR_OF.items():
            if getattr(self, name) is not None and self.method != owner:
                raise _refuse(
                    name,
                    f"{name} applies to the {owner} estimator, not to {self.method}",
                    "option_conflict",
                    options=[name, "estimator"],
                    estimator=self.method,
                    applies_to=owner,
                )
        for name in ("max_lag_s", "nperseg"):
            if getattr(self, name) is not None and self.resolution_hz is not None:
                raise _refuse(
                    name,
                    f"give {name} or resolution_hz, not both",
                    "option_conflict",
                    options=[name, "resolution_hz"],
                )

    # ---- reading -----------------------------------------------------------------------------

    @property
    def method(self) -> str:
        """The estimator used: :attr:`estimator`, or the default when it is not stated."""
        return self.estimator or DEFAULT_ESTIMATOR

    def with_estimator(self) -> AnalysisOptions:
        """The same options stating the estimator (the default when none was): what a new run
        stores, so that its params name the estimator its result was computed with."""
        if self.estimator is not None:
            return self
        return dataclasses.replace(
            self, estimator=self.method, null_keys=self.null_keys - {"estimator"}
        )

    def to_params(self) -> dict[str, Any]:
        """The JSON-safe ``params`` object: the options stated, the band as a list.

        ``AnalysisOptions.from_params(p).to_params() == p`` for every ``p`` that
        :meth:`from_params` accepts and leaves as it is (columns stripped, ``on_gap`` of
        ``"refuse"`` and null choices dropped, band edges as floats).
        """
        out: dict[str, Any] = {}
        for name in PARAM_KEYS:
            value = getattr(self, name)
            if name == "on_gap":
                if value != ON_GAP[0]:
                    out[name] = value
            elif value is not None:
                out[name] = list(value) if name == "band" else value
            elif name in self.null_keys:
                out[name] = None
        return out

    def engine_kwargs(self) -> dict[str, Any]:
        """The options of :func:`analysis.spectral.evaluate` (and ``evaluate_pair``): ``method``
        always, ``max_lag_s``, ``resolution_hz``, ``nperseg``, ``band``, ``detrend`` and
        ``window`` when stated. The motion band and the heading mode are the caller's."""
        kw: dict[str, Any] = {"method": self.method}
        for name in ("max_lag_s", "resolution_hz", "nperseg", "detrend", "window", "band"):
            value = getattr(self, name)
            if value is not None:
                kw[name] = value
        return kw

    def pair_kwargs(self) -> dict[str, Any]:
        """The options of :func:`analysis.prepare.load_pair` the web app applies: ``on_gap``
        (``"split"`` only), ``compensate_latency`` (True only) and ``detrend`` when stated;
        ``max_gap_s`` goes to the reader (:meth:`read_kwargs`)."""
        kw: dict[str, Any] = {}
        if self.on_gap != ON_GAP[0]:
            kw["on_gap"] = self.on_gap
        if self.compensate_latency:
            kw["compensate_latency"] = True
        if self.detrend:
            kw["detrend"] = self.detrend
        return kw

    def read_kwargs(self, *, columns: bool = True) -> dict[str, Any]:
        """The options of :func:`analysis.readers.read_log` stated: ``max_gap_s`` (s) and, with
        `columns`, the column choices (they name the columns of the run's *first* log, so a
        second, bench log is read with ``columns=False``)."""
        kw: dict[str, Any] = {}
        if self.max_gap_s is not None:
            kw["max_gap_s"] = self.max_gap_s
        if columns:
            kw.update({k: getattr(self, k) for k in COLUMN_OPTIONS if getattr(self, k)})
        return kw


def _band_pair(band) -> tuple[float, float]:
    """The band as two floats, or the refusal: malformed, not ``0 ≤ f1 < f2`` (NaN included).
    An infinite edge is refused later, as ``not_finite``."""
    try:
        f1, f2 = (float(v) for v in band)
    except (TypeError, ValueError):
        raise _refuse(
            "band",
            f"band must be two frequencies [f1, f2] in Hz, got {band!r}",
            "band_malformed",
            value=band,
        ) from None
    if not 0.0 <= f1 < f2:
        raise _refuse(
            "band", f"band [{f1:g}, {f2:g}] Hz: expected 0 ≤ f1 < f2", "band_order", value=[f1, f2]
        )
    return (f1, f2)


def _check_positive(name: str, value) -> None:
    """A finite positive number (s or Hz), or the refusal."""
    if value is None:
        return
    if not _is_real(value):
        raise _refuse(
            name,
            f"{name} must be a number, got {value!r}",
            "wrong_type",
            value=value,
            expected="number",
        )
    v = _as_float(value)
    if not math.isfinite(v):
        raise _refuse(name, f"{name} = {v!r} is not a finite number", "not_finite", value=v)
    if not v > 0:
        raise _refuse(name, f"{name} must be positive, got {value:g}", "not_positive", value=v)


def _check_nperseg(value) -> None:
    """A whole number of at least :data:`MIN_NPERSEG` samples, or the refusal."""
    if value is None:
        return
    if not _is_real(value) or not (
        isinstance(value, numbers.Integral) or _as_float(value).is_integer()
    ):
        raise _refuse(
            "nperseg",
            f"nperseg must be a whole number of samples, got {value!r}",
            "wrong_type",
            value=value,
            expected="integer",
        )
    if int(value) < MIN_NPERSEG:
        raise _refuse(
            "nperseg",
            f"nperseg must be at least {MIN_NPERSEG} samples, got {value}",
            "not_positive",
            value=value,
            minimum=MIN_NPERSEG,
        )
