"""The summary of an analysis: every stored value of ``AnalysisResult.summary``, typed and frozen.

A run's analysis (:func:`.services.bench_run_analyse`) stores the spectral evaluation's
plain dict (:meth:`analysis.spectral.Evaluation.to_dict` without arrays) with the web side's
keys added (:data:`WEB_KEYS`: the aligned pair, the device latency, the predicted σ, the GUM
budget or why there is none, the software versions) as JSON in ``AnalysisResult.summary``;
the content hash of the result (``content_sha256``) covers that dict. A sea trial's analysis
stores the same shape (with its own ``pair`` and ``software``, no budget) in
``SeaTrialReference.summary``.

:meth:`ResultSummary.from_dict` reads a stored dict and :meth:`ResultSummary.to_dict` gives
it back key for key and value for value (lists as lists, mappings as dicts, the stored key
order), so the hash of a result does not depend on this module; the writer builds the dict
through :meth:`ResultSummary.build`, so the shape has this one definition. Nothing outside
this module reads a summary by string key: an SQL lookup into the JSON takes its key names
from the constants here (:data:`BANDS`, :data:`FINDINGS`, :data:`FINDING_DETAILS`, …).

Schema versions (no key is stored for the version: a key would change every new result's
hash, and results of the same log must keep hashing as they did):

1
    Today's keys (:data:`KEYS`), no ``schema`` key. Results analysed before some keys
    existed lack them (``dof_sigma``, ``dof_sigma_method``, ``mean_u_deg``, ``mean_dof``,
    ``mean_ci95_deg``, ``motion_band_source``, ``finding_details``, ``prediction``,
    ``budget``, ``budget_reason``, ``software``, …); such a key is read as absent
    (``None``), remembered in :attr:`ResultSummary.absent`, and left out by ``to_dict``
    again. A key this module does not know is kept in :attr:`ResultSummary.extra` and given
    back as it was.

Lists (at any depth) are held as tuples, so a summary holds no mutable list; mappings are
kept as the dicts they were stored as (as :mod:`dynerr_web.certification.figures` does).
:func:`thaw` gives the JSON form of a value again (for an API response or another stored
record).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, Protocol, overload


class _Analysed(Protocol):
    """An ``AnalysisResult`` or a ``SeaTrialReference``: a row with a ``summary`` JSON."""

    summary: Any


__all__ = [
    "BANDS",
    "BUDGET",
    "BUDGET_REASON",
    "EVALUATION_KEYS",
    "FIELD",
    "FINDINGS",
    "FINDING_DETAILS",
    "KEYS",
    "SCHEMA_VERSION",
    "WEB_KEYS",
    "ResultSummary",
    "freeze",
    "thaw",
]

#: The schema version of today's summaries (not stored: see the module docstring).
SCHEMA_VERSION = 1

#: The model field that holds the summary (``AnalysisResult.summary``), for SQL lookups.
FIELD = "summary"
#: Keys an SQL lookup into the JSON names (``summary__findings``, ``KeyTransform(BANDS, …)``).
BANDS = "bands"
FINDINGS = "findings"
FINDING_DETAILS = "finding_details"
BUDGET = "budget"
BUDGET_REASON = "budget_reason"

#: The keys of :meth:`analysis.spectral.Evaluation.to_dict` (``arrays=False``), in its order.
EVALUATION_KEYS = (
    "analysis_version",
    "method",
    "window",
    "unit",
    "heading",
    "n",
    "fs_hz",
    "duration_s",
    "mean_deg",
    "sigma_deg",
    "sigma_time_deg",
    "rms_deg",
    "sigma_ci95_deg",
    "dof",
    "dof_sigma",
    "dof_sigma_method",
    "mean_u_deg",
    "mean_dof",
    "mean_ci95_deg",
    "max_lag_s",
    "nperseg",
    "resolution_hz",
    "motion_band_hz",
    "motion_band_source",
    BANDS,
    "band",
    FINDINGS,
    FINDING_DETAILS,
    "latency",
    "response",
    "params",
    "notes",
    "sources",
)
#: The keys the web side adds (``latency`` it also rewrites), in the order they are added.
WEB_KEYS = ("pair", "prediction", BUDGET, BUDGET_REASON, "software")
#: Every key of schema 1.
KEYS = EVALUATION_KEYS + WEB_KEYS

#: Settings a result from before the summary stated them takes from its ``params``.
_SETTINGS = frozenset({"method", "window", "max_lag_s", "nperseg", "resolution_hz"})


def freeze(value):
    """Lists (at any depth) as tuples, mappings as new dicts of frozen values."""
    if isinstance(value, list | tuple):
        return tuple(freeze(v) for v in value)
    if isinstance(value, Mapping):
        return {k: freeze(v) for k, v in value.items()}
    return value


def thaw(value):
    """The JSON form of a frozen value again: tuples as lists, new dicts."""
    if isinstance(value, list | tuple):
        return [thaw(v) for v in value]
    if isinstance(value, Mapping):
        return {k: thaw(v) for k, v in value.items()}
    return value


@dataclass(frozen=True)
class ResultSummary:
    """The stored summary of an analysis (see the module docstring for the schema).

    Angles in deg, variances in deg², frequencies in Hz, times in s. Every attribute is
    None when the stored dict lacks its key (then it is in :attr:`absent`) or stores null.

    Attributes
    ----------
    analysis_version : str
        Version of :mod:`analysis` that evaluated the logs.
    method : str
        Estimator (``"blackman-tukey"``, ``"welch"``, …; :mod:`analysis.estimators`).
    window : str
        Lag or segment window (``"parzen"``, ``"hann"``, …).
    unit : str
        Unit of the angles, ``"deg"``.
    heading : bool
        Whether the error was wrapped into (−180°, 180°].
    n : int
        Number of samples.
    fs_hz : float
        Sample rate, Hz.
    duration_s : float
        ``n/fs``, s.
    mean_deg, sigma_deg, sigma_time_deg, rms_deg : float
        Mean error (systematic), spectral σ (formula 1), time-domain σ and RMS, deg.
    sigma_ci95_deg : tuple of (float or None)
        95 % chi-square interval of σ with ``dof_sigma`` degrees of freedom, deg.
    dof : float
        Equivalent degrees of freedom of one PSD ordinate.
    dof_sigma : float
        Equivalent degrees of freedom of the σ (variance) estimate.
    dof_sigma_method : str
        How ``dof_sigma`` was found (``"correlation"``, ``"+time-domain"`` …).
    mean_u_deg : float
        Standard uncertainty of the mean error from its long-run variance, deg.
    mean_dof : float
        Degrees of freedom of ``mean_u_deg``.
    mean_ci95_deg : tuple of (float or None)
        95 % interval of the mean error, deg.
    max_lag_s : float
        Maximum lag of the correlation estimate (Blackman–Tukey), s.
    nperseg : int
        Segment length (Welch), samples.
    resolution_hz : float
        Frequency resolution of the PSD, Hz.
    motion_band_hz : tuple of float
        The motion band [lo, hi] the bands split at, Hz.
    motion_band_source : str
        How the motion band was chosen (``core.wording.motion_band_source_text``).
    bands : dict
        ``drift``, ``motion``, ``noise`` → a band dict (``f1_hz``, ``f2_hz``,
        ``variance_deg2``, ``sigma_deg``, ``fraction``, ``dof``, ``ci95_deg``).
    band : dict
        The band of interest asked for (``params['band']``), the same shape, or None.
    findings : tuple of str
        The findings in English.
    finding_details : tuple of dict
        Each finding as ``{"code", "text", …values}`` (worded by ``core.findings``).
    latency : dict
        ``{"latency_s", "compensated"}``: the device latency, s, and whether it was
        compensated.
    response : dict
        The device response H at the motion peak (``f_peak_hz``, ``gain_at_peak``,
        ``phase_deg_at_peak``, ``coherence_at_peak`` …), or None.
    params : dict
        The estimator's parameters as the analysis used them.
    notes : tuple of str
        The analysis's technical notes (English).
    sources : tuple of str
        The references the method cites.
    pair : dict
        The aligned pair of logs (``analysis.pair.Pair.to_dict``: clock, latency, notes …).
    prediction : dict
        σ the measured response predicts for the profile (``sigma_deg``, ``profile_id`` …).
    budget : dict
        The GUM uncertainty budget of σ (:mod:`analysis.uncertainty`): rows, ``u_c_deg``,
        ``k``, ``U_deg``, ``interval_deg`` …
    budget_reason : dict
        Why there is no budget (``{"code", "text", …}``).
    software : dict
        Versions of the software that computed the result (``core.versions``).
    extra : dict
        Stored keys this module does not know, kept as they were.
    absent : frozenset of str
        Keys of :data:`KEYS` the stored dict did not have (written back absent).
    schema_version : int
        :data:`SCHEMA_VERSION` (not stored).
    """

    analysis_version: str | None = None
    method: str | None = None
    window: str | None = None
    unit: str | None = None
    heading: bool | None = None
    n: int | None = None
    fs_hz: float | None = None
    duration_s: float | None = None
    mean_deg: float | None = None
    sigma_deg: float | None = None
    sigma_time_deg: float | None = None
    rms_deg: float | None = None
    sigma_ci95_deg: tuple[float | None, float | None] | None = None
    dof: float | None = None
    dof_sigma: float | None = None
    dof_sigma_method: str | None = None
    mean_u_deg: float | None = None
    mean_dof: float | None = None
    mean_ci95_deg: tuple[float | None, float | None] | None = None
    max_lag_s: float | None = None
    nperseg: int | None = None
    resolution_hz: float | None = None
    motion_band_hz: tuple[float, float] | None = None
    motion_band_source: str | None = None
    bands: dict[str, dict[str, Any]] | None = None
    band: dict[str, Any] | None = None
    findings: tuple[str, ...] | None = None
    finding_details: tuple[dict[str, Any], ...] | None = None
    latency: dict[str, Any] | None = None
    response: dict[str, Any] | None = None
    params: dict[str, Any] | None = None
    notes: tuple[str, ...] | None = None
    sources: tuple[str, ...] | None = None
    pair: dict[str, Any] | None = None
    prediction: dict[str, Any] | None = None
    budget: dict[str, Any] | None = None
    budget_reason: dict[str, Any] | None = None
    software: dict[str, Any] | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    absent: frozenset[str] = frozenset(KEYS)
    schema_version: int = SCHEMA_VERSION
    #: The stored key order (``to_dict`` keeps it); empty: the order of :data:`KEYS`.
    key_order: tuple[str, ...] = field(default=(), compare=False, repr=False)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ResultSummary:
        """The summary of a stored ``summary`` dict (any key may be missing).

        Raises
        ------
        TypeError
            ``data`` is not a mapping.
        """
        if not isinstance(data, Mapping):
            raise TypeError(f"an analysis summary is a mapping, not {type(data).__name__}")
        known = set(KEYS)
        kw: dict[str, Any] = {k: freeze(data[k]) for k in KEYS if k in data}
        kw["extra"] = {k: freeze(v) for k, v in data.items() if k not in known}
        kw["absent"] = frozenset(k for k in KEYS if k not in data)
        kw["key_order"] = tuple(data)
        return cls(**kw)

    @overload
    @classmethod
    def of(cls, result: None) -> None: ...
    @overload
    @classmethod
    def of(cls, result: _Analysed) -> ResultSummary: ...
    @classmethod
    def of(cls, result: _Analysed | None) -> ResultSummary | None:
        """The summary of ``result`` (an ``AnalysisResult``, or a sea trial), None for None.

        A row whose summary is not a dict (null, or changed by hand: the integrity check
        reports it) reads as an empty summary.
        """
        if result is None:
            return None
        data = result.summary
        return cls.from_dict(data if isinstance(data, Mapping) else {})

    @classmethod
    def build(cls, evaluation: Mapping[str, Any], **added: Any) -> ResultSummary:
        """The summary the worker stores: ``evaluation`` (``Evaluation.to_dict(arrays=False)``)
        with the web side's keys ``added`` (:data:`WEB_KEYS`, and ``latency`` rewritten in
        its place), in the order given.

        Raises
        ------
        TypeError
            A key of ``added`` is not one of :data:`KEYS`.
        """
        unknown = sorted(set(added) - set(KEYS))
        if unknown:
            raise TypeError(f"not keys of an analysis summary: {', '.join(unknown)}")
        return cls.from_dict({**evaluation, **added})

    def to_dict(self) -> dict[str, Any]:
        """The JSON stored in ``summary`` (the inverse of :meth:`from_dict`)."""
        out: dict[str, Any] = {
            f.name: thaw(getattr(self, f.name))
            for f in fields(self)
            if f.name in _KEY_SET and f.name not in self.absent
        }
        out.update(thaw(self.extra))
        if self.key_order and set(self.key_order) == set(out):
            out = {k: out[k] for k in self.key_order}
        return out

    def stated(self, key: str) -> bool:
        """Whether the stored summary has ``key`` (one of :data:`KEYS`), null or not."""
        if key not in _KEY_SET:
            raise KeyError(key)
        return key not in self.absent

    def setting(self, key: str, params: Mapping[str, Any] | None) -> Any:
        """The estimator setting ``key`` (``method``, ``window``, ``max_lag_s``, ``nperseg``,
        ``resolution_hz``) as the summary states it, or, for a summary from before it stated
        it, as the result's ``params`` do (None when neither does)."""
        if key not in _SETTINGS:
            raise KeyError(key)
        if self.stated(key):
            return getattr(self, key)
        return (params or {}).get(key)


_KEY_SET = frozenset(KEYS)
