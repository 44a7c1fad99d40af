"""The frozen figures of a certificate: every value it prints, as a typed, frozen shape.

A draft freezes its figures when it is prepared (:func:`.services.certificate_prepare`) and
the signing adds the audit head and the accreditation items (:func:`.records.signing_figures`).
They are stored as plain JSON in ``Certificate.figures`` (covered by the record hash) and read
back here by :meth:`CertificateFigures.from_dict`; :meth:`CertificateFigures.to_dict` gives
the stored dict again, key for key, so the record hash of a certificate does not depend on
this module.

Schema versions (the stored key ``schema``):

1
    Today's keys. Certificates issued before some sections existed lack them (``uncertainty``,
    ``audit_head``, ``customer``, ``environment``, ``signatory``, ``accreditation``,
    ``signature``, ``validation``, ``sequential``); such a key is read as absent (``None``),
    remembered in :attr:`CertificateFigures.absent`, and left out by ``to_dict`` again.
    ``validation`` (the
    software validation report in force at signing, issue 22 item 3) is stored only by
    certificates signed since it exists, so the stored dict, and the record hash, of every
    earlier certificate is unchanged. ``sequential`` (the stopping rule of a run streamed
    live with a tolerance, issue 21 item 5) is stored only by such runs' certificates.
    ``type_tests`` (the device's type tests, issue 23 item 3: per planned test its clause,
    result, U and verdict, and the result's id and raw files' SHA-256) is stored only by
    certificates of a device whose type-test record holds a result when the draft is
    prepared.

Nested values the analysis or the decision rules produced (a band, the uncertainty budget,
the findings) are kept as the mappings they were stored as; lists become tuples.
"""

from __future__ import annotations

from dataclasses import Field, dataclass, field, fields, replace
from typing import TYPE_CHECKING, Any, ClassVar

__all__ = [
    "OPTIONAL_KEYS",
    "SCHEMA_VERSION",
    "SIGNING_KEYS",
    "Accreditation",
    "BenchFigures",
    "CertificateFigures",
    "Customer",
    "Deterministic",
    "DeviceFigures",
    "Environment",
    "EnvironmentRow",
    "Lab",
    "MethodFigures",
    "MotionCheck",
    "ProfileFigures",
    "ProgramFigures",
    "Psd",
    "RawFileFigures",
    "ResultFigures",
    "RunFigures",
    "SeaTrial",
    "SequentialStop",
    "Signatory",
    "SignatureLevel",
    "SoftwareValidation",
    "ToleranceFigures",
    "TypeTestCheck",
    "TypeTestFigures",
    "TypeTests",
    "Uncertainty",
    "freeze",
]

#: The schema version new certificates are stored with.
SCHEMA_VERSION = 1


def freeze(value):
    """Lists (at any depth) as tuples, so a frozen section holds no mutable list."""
    if isinstance(value, list | tuple):
        return tuple(freeze(v) for v in value)
    if isinstance(value, dict):
        return {k: freeze(v) for k, v in value.items()}
    return value


def _thaw(value):
    """The JSON form again: tuples as lists, sections as dicts."""
    if isinstance(value, _Section):
        return value.to_dict()
    if isinstance(value, list | tuple):
        return [_thaw(v) for v in value]
    if isinstance(value, dict):
        return {k: _thaw(v) for k, v in value.items()}
    return value


def _one(cls):
    return {"section": cls}


def _many(cls):
    return {"section": cls, "many": True}


class _Section:
    """``from_dict`` / ``to_dict`` of a frozen dataclass whose fields are the stored keys.

    A field with ``metadata={"section": cls}`` holds a nested section (``"many"``: a tuple of
    them); a field with a default may be missing from an older dict. ``_omit_if_none`` names
    keys that are stored only when they have a value.
    """

    _omit_if_none: ClassVar[frozenset[str]] = frozenset()

    if TYPE_CHECKING:
        # every section is a dataclass (what dataclasses.fields() asks of its argument)
        __dataclass_fields__: ClassVar[dict[str, Field[Any]]]

    @classmethod
    def from_dict(cls, data: dict | None):
        if data is None:
            return None
        kw = {}
        for f in fields(cls):
            if f.name not in data:
                continue
            v = data[f.name]
            sub = f.metadata.get("section")
            if sub is None or v is None:
                kw[f.name] = freeze(v)
            elif f.metadata.get("many"):
                kw[f.name] = tuple(sub.from_dict(x) for x in v)
            else:
                kw[f.name] = sub.from_dict(v)
        return cls(**kw)

    def to_dict(self) -> dict:
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if v is None and f.name in self._omit_if_none:
                continue
            out[f.name] = _thaw(v)
        return out


@dataclass(frozen=True)
class Lab(_Section):
    name: str
    address: str


@dataclass(frozen=True)
class DeviceFigures(_Section):
    id: int
    type: str
    kind: str
    quantity: str
    manufacturer: str
    model: str
    serial: str
    firmware: str = ""
    batch: str = ""
    received_on: str | None = None  # ISO date


@dataclass(frozen=True)
class RunFigures(_Section):
    id: int
    tested_at: str  # ISO date-time
    created_at: str
    operator: str = ""
    heading: bool = False
    method: str = ""


@dataclass(frozen=True)
class BenchFigures(_Section):
    code: str
    name: str
    axis: str
    reference_sensor: str = ""
    calibration_certificate: str = ""
    calibrated_on: str | None = None
    calibration_due: str | None = None
    in_calibration: bool = False


@dataclass(frozen=True)
class EnvironmentRow(_Section):
    """One quantity of :class:`dynerr_web.testing.benchruns.environment.EnvironmentItem`."""

    name: str
    label: str
    unit: str
    value: float | None
    low: float | None
    high: float | None
    status: str
    column: str = ""
    min: float | None = None
    max: float | None = None


@dataclass(frozen=True)
class Environment(_Section):
    ok: bool
    limited: bool
    items: tuple[EnvironmentRow, ...] = field(default=(), metadata=_many(EnvironmentRow))


@dataclass(frozen=True)
class Customer(_Section):
    """Who ordered the test; ``id`` is None (and not stored) for an order number alone."""

    _omit_if_none: ClassVar[frozenset[str]] = frozenset({"id"})

    name: str
    address: str
    contact: str
    order_reference: str
    id: int | None = None


@dataclass(frozen=True)
class ProfileFigures(_Section):
    id: int
    name: str
    family: str
    version: int
    axis: str
    source: str
    vessel: str
    band_hz: tuple[float, float]
    sigma_deg: float | None = None


@dataclass(frozen=True)
class ProgramFigures(_Section):
    code: str
    seed: int
    duration_s: float
    n_components: int
    scale: float | None = None
    alarm_db: float | None = None
    abort_db: float | None = None


@dataclass(frozen=True)
class MethodFigures(_Section):
    reference: str
    analysis_version: str
    estimator: str | None = None
    window: str | None = None
    max_lag_s: float | None = None
    nperseg: int | None = None
    resolution_hz: float | None = None
    dof: float | None = None
    dof_sigma: float | None = None
    motion_band_hz: tuple[float, float] | None = None
    detrend: str | None = None
    latency_text: str = ""


@dataclass(frozen=True)
class ResultFigures(_Section):
    """σ and its interval; ``bands`` and ``band`` are the analysis's band mappings.

    ``mean_u_deg``, ``mean_dof`` and ``mean_ci95_deg`` are the mean error's standard
    uncertainty, ν and 95 % interval from the error's long-run variance (issue 18); results
    from before it have none, and the certificates frozen then keep their stored dict.
    """

    _omit_if_none: ClassVar[frozenset[str]] = frozenset({"mean_u_deg", "mean_dof", "mean_ci95_deg"})

    sigma_deg: float
    sigma_time_deg: float | None
    mean_deg: float | None
    rms_deg: float | None
    sigma_ci95_deg: tuple[float | None, float | None]
    n: int
    fs_hz: float
    duration_s: float
    bands: tuple[dict, ...] = ()
    band: dict | None = None
    findings: tuple = ()
    content_sha256: str = ""
    mean_u_deg: float | None = None
    mean_dof: float | None = None
    mean_ci95_deg: tuple[float, float] | None = None


@dataclass(frozen=True)
class Uncertainty(_Section):
    """``basis`` "budget" (the GUM budget mapping) or "chi-square" (``reason``, ``U_deg``)."""

    _omit_if_none: ClassVar[frozenset[str]] = frozenset({"budget", "reason", "U_deg"})

    basis: str
    budget: dict | None = None
    reason: str | None = None
    U_deg: float | None = None


@dataclass(frozen=True)
class MotionCheck(_Section):
    valid: bool | None = None
    status: str | None = None
    message: str | None = None
    total_level_db: float | None = None


@dataclass(frozen=True)
class Psd(_Section):
    f_hz: tuple[float, ...] = ()
    G: tuple[float, ...] = ()


@dataclass(frozen=True)
class Deterministic(_Section):
    series_id: int
    tested_at: str | None = None
    amplitudes_deg: tuple[float, ...] | None = None
    periods_s: tuple[float, ...] | None = None
    rms_deg: tuple[tuple[float, ...], ...] | None = None
    worst: Any = None


@dataclass(frozen=True)
class SeaTrial(_Section):
    id: int
    name: str
    vessel: str = ""
    date: str | None = None
    reference_instrument: str = ""
    sigma_deg: float | None = None
    mean_deg: float | None = None


@dataclass(frozen=True)
class RawFileFigures(_Section):
    id: int
    name: str
    role: str
    size: int
    sha256: str


@dataclass(frozen=True)
class ToleranceFigures(_Section):
    id: int
    name: str
    preset: str
    source_clause: str
    limit_deg: float
    k: float
    comparison_note: str
    mean_limit_deg: float | None
    band_hz: tuple[float, float | None] | None
    band_limit_deg: float | None
    rule: str
    fixed_at: str


@dataclass(frozen=True)
class Signatory(_Section):
    function: str = ""


@dataclass(frozen=True)
class Accreditation(_Section):
    body: str = ""
    number: str = ""
    mark: str = ""  # path of the mark's image, "" for none


@dataclass(frozen=True)
class SignatureLevel(_Section):
    """The PAdES level planned at signing (``B-B``, ``B-T``, ``B-LT``) and the TSA."""

    level: str = "B-B"
    tsa_url: str = ""


@dataclass(frozen=True)
class SoftwareValidation(_Section):
    """The software validation report in force when the certificate was signed: its number,
    the SHA-256 of its JSON, when it ran, and the software identity signed under
    (``certification.validation``). ``number`` "" when no report was in force."""

    number: str = ""
    sha256: str = ""
    ran_at: str = ""
    software_sha256: str = ""


@dataclass(frozen=True)
class SequentialStop(_Section):
    """The stopping rule of a live run (issue 21 item 5): the design fixed when the run was
    opened (``fixed_at``, its SHA-256 ``fingerprint``), its looks and α, and where it stopped
    (``stop_s``, ``state`` "pass"/"fail"; ``stop_s`` None: no look was certain, the
    fixed-length rule decided). Stored only for runs streamed with a tolerance."""

    name: str = ""
    reference: str = ""
    alpha: float = 0.025
    looks_s: tuple = ()
    min_duration_s: float = 0.0
    min_dof: float = 0.0
    duration_s: float = 0.0
    sigma_limit_deg: float = 0.0
    k: float = 2.0
    rule: str = ""
    fingerprint: str = ""
    fixed_at: str = ""
    stop_s: float | None = None
    state: str = ""
    alpha_spent: float | None = None
    nominal_alpha: float | None = None
    stopped_by: str = ""
    stop_reason: str = ""


@dataclass(frozen=True)
class TypeTestCheck(_Section):
    """One check of a type test: the quantity (in the rate band it was judged in, ``band``
    "" for none), its value and U (k = 2), the limit and its sense, the rule, the verdict
    and the clause it was judged by (``source``)."""

    name: str
    value: float | None
    unit: str
    U: float | None
    limit: float | None
    sense: str
    rule: str
    verdict: str
    source: str
    band: str = ""


@dataclass(frozen=True)
class TypeTestFigures(_Section):
    """One planned type test of the device: the preset's standard, edition and clause(s)
    (``draft``: a limit read from a draft edition) and the lab's own clause, its status
    (``passed``/``failed``/``missing``), the latest result's id, date, verdict and checks,
    and the raw files it was made from."""

    position: int
    test: str
    preset: str
    standard: str
    edition: str
    clause: str
    status: str
    draft: bool = False
    rule: str = "simple"
    lab_clause: str = ""
    result_id: int | None = None
    made_on: str | None = None  # ISO date
    verdict: str = ""
    analysis_version: str = ""
    raw_files: tuple[RawFileFigures, ...] = field(default=(), metadata=_many(RawFileFigures))
    checks: tuple[TypeTestCheck, ...] = field(default=(), metadata=_many(TypeTestCheck))

    @property
    def clause_text(self) -> str:
        """``"<standard> (<edition>) <clause>"``, ``(draft)`` after it when it is one."""
        text = f"{self.standard} ({self.edition}) {self.clause}" if self.standard else self.clause
        return f"{text} (draft)" if self.draft else text


@dataclass(frozen=True)
class TypeTests(_Section):
    """The device's type-test record when the draft was prepared: its plan, the record's
    verdict (``pass``, ``fail``, ``incomplete``…) and one :class:`TypeTestFigures` per
    planned test."""

    record_id: int
    plan: str
    verdict: str
    tests: tuple[TypeTestFigures, ...] = field(default=(), metadata=_many(TypeTestFigures))


#: Keys added when a draft is signed (a draft does not store them).
SIGNING_KEYS = frozenset({"audit_head", "signatory", "accreditation", "signature", "validation"})

#: Keys of schema 1 an older certificate may not have stored.
OPTIONAL_KEYS = (
    "uncertainty",
    "audit_head",
    "customer",
    "environment",
    "signatory",
    "accreditation",
    "signature",
    "validation",
    "sequential",
    "type_tests",
)


@dataclass(frozen=True)
class CertificateFigures:
    """Every value a certificate prints (see the module docstring for the schema)."""

    schema_version: int
    lab: Lab
    device: DeviceFigures
    run: RunFigures
    bench: BenchFigures
    profile: ProfileFigures
    program: ProgramFigures | None
    method: MethodFigures
    result: ResultFigures
    motion_check: MotionCheck | None
    psd: Psd
    deterministic: Deterministic | None
    sea_trials: tuple[SeaTrial, ...]
    raw_files: tuple[RawFileFigures, ...]
    tolerance: ToleranceFigures
    uncertainty: Uncertainty | None = None
    environment: Environment | None = None
    customer: Customer | None = None
    sequential: SequentialStop | None = None
    type_tests: TypeTests | None = None
    # Added at signing.
    audit_head: dict | None = None  # core.audit.chain_head(): seq, hash, mac, at
    signatory: Signatory | None = None
    accreditation: Accreditation | None = None
    signature: SignatureLevel | None = None
    validation: SoftwareValidation | None = None
    #: Keys of :data:`OPTIONAL_KEYS` the stored dict did not have (written back absent).
    absent: frozenset[str] = frozenset()

    _SECTIONS: ClassVar[dict[str, tuple[type[_Section], bool]]] = {
        "lab": (Lab, False),
        "device": (DeviceFigures, False),
        "run": (RunFigures, False),
        "bench": (BenchFigures, False),
        "profile": (ProfileFigures, False),
        "program": (ProgramFigures, False),
        "method": (MethodFigures, False),
        "result": (ResultFigures, False),
        "motion_check": (MotionCheck, False),
        "psd": (Psd, False),
        "deterministic": (Deterministic, False),
        "sea_trials": (SeaTrial, True),
        "raw_files": (RawFileFigures, True),
        "tolerance": (ToleranceFigures, False),
        "uncertainty": (Uncertainty, False),
        "environment": (Environment, False),
        "customer": (Customer, False),
        "sequential": (SequentialStop, False),
        "type_tests": (TypeTests, False),
        "signatory": (Signatory, False),
        "accreditation": (Accreditation, False),
        "signature": (SignatureLevel, False),
        "validation": (SoftwareValidation, False),
    }

    @classmethod
    def from_dict(cls, data: dict) -> CertificateFigures:
        """The figures of a stored ``Certificate.figures`` dict.

        Raises
        ------
        ValueError
            The dict names a schema version this code does not know.
        """
        version = data.get("schema", 1)
        if version != 1:
            raise ValueError(f"certificate figures of schema {version!r}: only 1 is known")
        kw: dict[str, Any] = {"schema_version": version}
        for name, (section, many) in cls._SECTIONS.items():
            v = data.get(name)
            if many:
                kw[name] = tuple(section.from_dict(x) for x in v or ())
            else:
                kw[name] = section.from_dict(v)
        kw["audit_head"] = freeze(data.get("audit_head"))
        kw["absent"] = frozenset(k for k in OPTIONAL_KEYS if k not in data)
        return cls(**kw)

    def to_dict(self) -> dict:
        """The JSON stored in ``Certificate.figures`` (the inverse of :meth:`from_dict`)."""
        out: dict[str, Any] = {"schema": self.schema_version}
        for f in fields(self):
            if f.name in ("schema_version", "absent") or f.name in self.absent:
                continue
            out[f.name] = _thaw(getattr(self, f.name))
        return out

    def signed(
        self,
        *,
        audit_head: dict | None,
        signatory: Signatory,
        accreditation: Accreditation,
        signature: SignatureLevel,
        validation: SoftwareValidation | None = None,
    ) -> CertificateFigures:
        """The figures with the items frozen at signing (``validation`` None: not stored)."""
        absent = self.absent - SIGNING_KEYS
        if validation is None:
            absent |= {"validation"}
        return replace(
            self,
            audit_head=freeze(audit_head),
            signatory=signatory,
            accreditation=accreditation,
            signature=signature,
            validation=validation,
            absent=absent,
        )
