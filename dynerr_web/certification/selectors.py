"""Reads for tolerances, certificates, the certification conditions and the audit trail.

List pages load each row's relations in one query (``select_related``) and never the large
JSON fields; :func:`certification_conditions` (the named checks of :mod:`.conditions`, named
here too) says, for a run, which of the conditions of a certificate hold.
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass

from django.db.models import Case, CharField, IntegerField, Q, QuerySet, Subquery, Value, When
from django.db.models.functions import Cast

from dynerr_web.core.models import AuditEntry
from dynerr_web.testing.benchruns import integrity
from dynerr_web.testing.benchruns.models import BenchRun, Status

from .conditions import (
    BAND_EDGE_RTOL,
    Condition,
    certification_conditions,
    result_band_for,
    run_profile_id,
)
from .decision import decide_frozen, freeze_budget
from .models import Certificate, Tolerance
from .standing import PASSING_VERDICTS, RECORD_CONDITIONS, counts_as_passed, run_failures
from .standing import standing_verdict as _standing_verdict

__all__ = [
    "BAND_EDGE_RTOL",
    "PASSING_VERDICTS",
    "Condition",
    "Outlook",
    "audit_entry_list",
    "certificate_by_number",
    "certificate_get",
    "certificate_list",
    "certificates_of_device",
    "certification_conditions",
    "certification_outlook",
    "drafts_awaiting_signature",
    "predicted_decision",
    "result_band_for",
    "run_for_certification",
    "run_standing",
    "runs_awaiting_certificate",
    "tolerance_list",
    "tolerances_for_run",
    "valid_certificates_of_device",
]

_CERT_RELATED = (
    "run",
    "run__device",
    "run__device__device_model",
    "run__device__device_model__device_type",
    "run__device__batch",
    "run__bench",
    "tolerance",
    "prepared_by",
    "signed_by",
    "revoked_by",
    "supersedes",
)


def _date(value) -> dt.date | None:
    if value in (None, ""):
        return None
    if isinstance(value, dt.datetime):
        return value.date()
    if isinstance(value, dt.date):
        return value
    return dt.date.fromisoformat(str(value))


# ---- tolerances ----------------------------------------------------------------------------


def tolerance_list(*, filters: dict | None = None) -> QuerySet[Tolerance]:
    """Tolerances with model and profile. Filters: ``device_model``, ``profile`` (ids),
    ``active`` (bool), ``preset``."""
    f = filters or {}
    qs = Tolerance.objects.select_related(
        "device_model", "device_model__device_type", "profile"
    ).defer("profile__spectrum")
    for key in ("device_model", "profile"):
        if f.get(key):
            qs = qs.filter(**{f"{key}_id": f[key]})
    if f.get("preset"):
        qs = qs.filter(preset=f["preset"])
    if f.get("active") not in (None, ""):
        qs = qs.filter(active=f["active"] in (True, "true", "1", 1))
    return qs.order_by(
        "device_model__manufacturer", "device_model__name", "profile__name", "name", "pk"
    )


def tolerances_for_run(*, run: BenchRun) -> QuerySet[Tolerance]:
    """Active tolerances of the run's device model under the run's profile."""
    return tolerance_list(filters={"active": True}).filter(
        device_model_id=run.device.device_model_id, profile_id=run_profile_id(run)
    )


# ---- certificates --------------------------------------------------------------------------


def certificate_list(*, filters: dict | None = None) -> QuerySet[Certificate]:
    """Certificates, newest first, with run, device, tolerance and people in one query.

    Filters (all optional): ``state``, ``verdict``, ``year``; ``device_model``, ``device``,
    ``tolerance``, ``run`` (ids); ``q`` (number or serial contains); ``issued_from`` /
    ``issued_to`` (dates, inclusive).
    """
    f = filters or {}
    qs = Certificate.objects.select_related(*_CERT_RELATED).defer(
        "figures", "decision", "run__params", "supersedes__figures", "supersedes__decision"
    )
    for key in ("state", "verdict", "year"):
        if f.get(key):
            qs = qs.filter(**{key: f[key]})
    for key in ("device", "tolerance", "run"):
        if f.get(key):
            qs = qs.filter(**{f"run__{key}_id" if key == "device" else f"{key}_id": f[key]})
    if f.get("device_model"):
        qs = qs.filter(run__device__device_model_id=f["device_model"])
    if f.get("q"):
        q = str(f["q"]).strip()
        qs = qs.filter(Q(number__icontains=q) | Q(run__device__serial__icontains=q))
    if _date(f.get("issued_from")):
        qs = qs.filter(issued_at__date__gte=_date(f["issued_from"]))
    if _date(f.get("issued_to")):
        qs = qs.filter(issued_at__date__lte=_date(f["issued_to"]))
    if f.get("drafts_first"):
        # The QA lead's queue: drafts awaiting signature before every issued certificate.
        qs = qs.annotate(
            _is_draft=Case(
                When(state=Certificate.State.DRAFT, then=Value(0)),
                default=Value(1),
                output_field=IntegerField(),
            )
        )
        return qs.order_by("_is_draft", "-issued_at", "-prepared_at", "-pk")
    return qs.order_by("-issued_at", "-prepared_at", "-pk")


def drafts_awaiting_signature(*, limit: int = 20) -> list[Certificate]:
    """Open drafts, oldest first (the queue a QA lead works through), with their people."""
    return list(
        Certificate.objects.filter(state=Certificate.State.DRAFT)
        .select_related(*_CERT_RELATED)
        .defer("figures", "decision", "run__params", "supersedes__figures", "supersedes__decision")
        .order_by("prepared_at", "pk")[:limit]
    )


def valid_certificates_of_device(
    *, device_id: int, exclude_pk: int | None = None
) -> list[Certificate]:
    """Issued (not revoked) certificates of the device, newest first."""
    qs = (
        Certificate.objects.filter(state=Certificate.State.ISSUED, run__device_id=device_id)
        .only("pk", "number", "issued_at", "run_id", "state", "verdict")
        .order_by("-issued_at")
    )
    if exclude_pk is not None:
        qs = qs.exclude(pk=exclude_pk)
    return list(qs)


def certificates_of_device(*, device_id: int) -> list[Certificate]:
    """Every certificate of the device but discarded drafts, newest first."""
    return list(
        Certificate.objects.filter(run__device_id=device_id)
        .exclude(state=Certificate.State.DISCARDED)
        .select_related("tolerance", "supersedes", "run")
        .defer("figures", "decision", "run__params", "supersedes__figures", "supersedes__decision")
        .order_by("-issued_at", "-prepared_at", "-pk")
    )


def certificate_get(*, pk: int) -> Certificate:
    return Certificate.objects.select_related(*_CERT_RELATED).get(pk=pk)


def certificate_by_number(*, number: str) -> Certificate:
    return Certificate.objects.select_related(*_CERT_RELATED).get(number=number)


def run_for_certification(*, run_id: int) -> BenchRun:
    return (
        BenchRun.objects.select_related(
            "device__device_model__device_type",
            "device__batch",
            "bench",
            "program",
            "profile",
            "operator",
            "result",
        )
        .prefetch_related("file_links__raw_file")
        .get(pk=run_id)
    )


def runs_awaiting_certificate(*, limit: int = 50) -> QuerySet[BenchRun]:
    """Finished runs with neither an issued certificate nor an open draft, newest first."""
    taken = Certificate.objects.filter(
        state__in=[Certificate.State.ISSUED, Certificate.State.DRAFT]
    ).values("run_id")
    return (
        BenchRun.objects.filter(status=Status.DONE)
        .exclude(pk__in=taken)
        .select_related("device__device_model", "bench", "profile", "program")
        .defer("params", "profile__spectrum", "program__program")
        .order_by("-tested_at", "-pk")[:limit]
    )


# ---- the conditions of certification: see .conditions -----------------------------------

# ---- what a certificate would say, before preparing it --------------------------------------


@dataclass(frozen=True)
class Outlook:
    """How a finished run stands against one tolerance, before a draft is prepared.

    Attributes
    ----------
    tolerance : Tolerance
    conditions : list of Condition
        :func:`certification_conditions` against the tolerance (all of them).
    blocking : list of Condition
        The failing ones: while any fails, "Prepare the draft" is refused.
    decision : dict or None
        The verdict and criteria the draft would freeze (:func:`decision.decide`, same inputs
        as :func:`services.certificate_prepare`); None when the result has no finite σ
        interval.
    k_sigma_deg, limit_deg, k_sigma_hi_deg : float or None
        k·σ, the limit L, and k·σ at the upper end of σ's 95 % interval (deg).

    ``verdict`` is the run's standing (:mod:`.standing`, the one definition of "passed"):
    ``fail`` when a condition of the run fails, else the decision's verdict.
    """

    tolerance: Tolerance
    conditions: list
    blocking: list
    decision: dict | None
    k_sigma_deg: float | None
    limit_deg: float
    k_sigma_hi_deg: float | None

    @property
    def verdict(self) -> str | None:
        return _standing_verdict(self.decision, self.conditions)

    @property
    def decision_verdict(self) -> str | None:
        """The decision's own verdict (σ against the limit), before the run's conditions."""
        return (self.decision or {}).get("verdict")

    @property
    def run_failures(self) -> tuple:
        """The failing conditions of the run itself: they make the verdict a fail."""
        return run_failures(self.conditions)

    @property
    def can_pass(self) -> bool:
        """No condition fails and the predicted verdict is a pass (plain or conditional)."""
        return not self.blocking and counts_as_passed(self.verdict)

    @property
    def can_prepare(self) -> bool:
        return not self.blocking and self.decision is not None


def predicted_decision(*, run: BenchRun, tolerance: Tolerance) -> dict | None:
    """The decision a draft of ``run`` against ``tolerance`` would freeze, computed now.

    Same inputs as :func:`dynerr_web.certification.services.certificate_prepare`: σ, its 95 %
    interval, ν, the uncertainty budget when the result has one, the mean and the band σ.
    """
    result = getattr(run, "result", None) if run.status == Status.DONE else None
    if result is None or result.sigma_deg is None:
        return None
    lo, hi = result.sigma_ci_low_deg, result.sigma_ci_high_deg
    if not all(v is not None and math.isfinite(v) for v in (lo, hi)):
        return None
    band = result_band_for(result, tolerance) if tolerance.band_sigma_limit_deg else None
    if tolerance.band_sigma_limit_deg and band is None:
        return None
    figures = {"uncertainty": freeze_budget(result), "result": {"band": band}}
    try:
        return decide_frozen(tolerance, result, figures)
    except (ValueError, TypeError):
        return None


def run_standing(*, run: BenchRun, tolerance: Tolerance) -> str | None:
    """The verdict of ``run`` against ``tolerance`` (:func:`.standing.standing_verdict`):
    what the statistics count, the pages show and a certificate prepared now would state.

    The checks of the certificate records (:data:`.standing.RECORD_CONDITIONS`) are not
    evaluated: they do not decide the verdict (and the integrity check reads every raw file).
    """
    conditions = certification_conditions(run=run, tolerance=tolerance, skip=RECORD_CONDITIONS)
    return _standing_verdict(predicted_decision(run=run, tolerance=tolerance), conditions)


def certification_outlook(
    *, run: BenchRun, integrity_failures: list | None = None, limit: int = 3
) -> list[Outlook]:
    """For each active tolerance of the run's model and profile (at most ``limit``), the
    conditions, the blocking ones and the predicted verdict."""
    if run.status != Status.DONE:
        return []
    if integrity_failures is None:
        integrity_failures = integrity.check_run(run)
    result = getattr(run, "result", None)
    out = []
    for tol in list(tolerances_for_run(run=run)[:limit]):
        conds = certification_conditions(
            run=run, tolerance=tol, integrity_failures=integrity_failures
        )
        k = float(tol.sigma_factor or 1.0)
        sigma = getattr(result, "sigma_deg", None)
        hi = getattr(result, "sigma_ci_high_deg", None)
        out.append(
            Outlook(
                tolerance=tol,
                conditions=conds,
                blocking=[c for c in conds if not c.ok],
                decision=predicted_decision(run=run, tolerance=tol),
                k_sigma_deg=None if sigma is None else k * sigma,
                limit_deg=tol.sigma_limit_deg,
                k_sigma_hi_deg=None if hi is None or not math.isfinite(hi) else k * hi,
            )
        )
    return out


# ---- audit trail ---------------------------------------------------------------------------


def audit_entry_list(*, filters: dict | None = None) -> QuerySet[AuditEntry]:
    """Audit entries, newest first. Filters: ``model`` (app_label.modelname), ``action``,
    ``actor`` (username, exact), ``object_pk``, ``since`` / ``until`` (dates, inclusive),
    ``q`` (in the object's name or the reason), ``order`` ("asc" for oldest first)."""
    f = filters or {}
    qs = AuditEntry.objects.all()
    if f.get("model"):
        qs = qs.filter(model=f["model"])
    if f.get("action"):
        qs = qs.filter(action=f["action"])
    if f.get("actor"):
        qs = qs.filter(actor_username=f["actor"])
    if f.get("object_pk"):
        qs = qs.filter(object_pk=str(f["object_pk"]))
    if _date(f.get("since")):
        qs = qs.filter(at__date__gte=_date(f["since"]))
    if _date(f.get("until")):
        qs = qs.filter(at__date__lte=_date(f["until"]))
    if f.get("q"):
        # A certificate number also finds the entries of its draft (written before the
        # number existed, named "draft <pk>"): match the certificates by number, then their
        # entries by primary key.
        numbered = (
            Certificate.objects.filter(number__icontains=f["q"])
            .annotate(pk_text=Cast("pk", CharField()))
            .values("pk_text")
        )
        qs = qs.filter(
            Q(object_repr__icontains=f["q"])
            | Q(reason__icontains=f["q"])
            | Q(model="certificates.certificate", object_pk__in=Subquery(numbered))
        )
    return qs.select_related("actor").order_by("seq" if f.get("order") == "asc" else "-seq")
