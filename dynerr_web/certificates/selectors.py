"""Reads for tolerances, certificates, the certification conditions and the audit trail.

List pages load each row's relations in one query (``select_related``) and never the large
JSON fields; :func:`certification_conditions` says, for a run, which of the conditions of a
certificate hold.
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass

from django.db.models import Case, CharField, IntegerField, Q, QuerySet, Subquery, Value, When
from django.db.models.functions import Cast
from django.utils import timezone
from django.utils.translation import gettext as _

from dynerr_web.benchruns import integrity
from dynerr_web.benchruns.environment import environment_check
from dynerr_web.benchruns.models import BenchRun, Status
from dynerr_web.benchruns.selectors import shared_log
from dynerr_web.core.models import AuditEntry

from .models import Certificate, Tolerance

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
    "runs_awaiting_certificate",
    "tolerance_list",
    "tolerances_for_run",
    "valid_certificates_of_device",
]

#: Relative tolerance when matching the analysed band with a tolerance's band edges.
BAND_EDGE_RTOL = 0.01

_CERT_RELATED = ("run", "run__device", "run__device__device_model",
                 "run__device__device_model__device_type", "run__device__batch", "run__bench",
                 "tolerance", "prepared_by", "signed_by", "revoked_by", "supersedes")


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
    qs = Tolerance.objects.select_related("device_model", "device_model__device_type",
                                          "profile").defer("profile__spectrum")
    for key in ("device_model", "profile"):
        if f.get(key):
            qs = qs.filter(**{f"{key}_id": f[key]})
    if f.get("preset"):
        qs = qs.filter(preset=f["preset"])
    if f.get("active") not in (None, ""):
        qs = qs.filter(active=f["active"] in (True, "true", "1", 1))
    return qs.order_by("device_model__manufacturer", "device_model__name", "profile__name",
                       "name", "pk")


def _run_profile_id(run: BenchRun):
    if run.profile_id:
        return run.profile_id
    return run.program.profile_id if run.program_id else None


def tolerances_for_run(*, run: BenchRun) -> QuerySet[Tolerance]:
    """Active tolerances of the run's device model under the run's profile."""
    return (tolerance_list(filters={"active": True})
            .filter(device_model_id=run.device.device_model_id, profile_id=_run_profile_id(run)))


# ---- certificates --------------------------------------------------------------------------

def certificate_list(*, filters: dict | None = None) -> QuerySet[Certificate]:
    """Certificates, newest first, with run, device, tolerance and people in one query.

    Filters (all optional): ``state``, ``verdict``, ``year``; ``device_model``, ``device``,
    ``tolerance``, ``run`` (ids); ``q`` (number or serial contains); ``issued_from`` /
    ``issued_to`` (dates, inclusive).
    """
    f = filters or {}
    qs = Certificate.objects.select_related(*_CERT_RELATED).defer(
        "figures", "decision", "run__params", "supersedes__figures", "supersedes__decision")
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
        qs = qs.annotate(_is_draft=Case(When(state=Certificate.State.DRAFT, then=Value(0)),
                                        default=Value(1), output_field=IntegerField()))
        return qs.order_by("_is_draft", "-issued_at", "-prepared_at", "-pk")
    return qs.order_by("-issued_at", "-prepared_at", "-pk")


def drafts_awaiting_signature(*, limit: int = 20) -> list[Certificate]:
    """Open drafts, oldest first (the queue a QA lead works through), with their people."""
    return list(Certificate.objects.filter(state=Certificate.State.DRAFT)
                .select_related(*_CERT_RELATED)
                .defer("figures", "decision", "run__params", "supersedes__figures",
                       "supersedes__decision")
                .order_by("prepared_at", "pk")[:limit])


def valid_certificates_of_device(*, device_id: int, exclude_pk: int | None = None
                                 ) -> list[Certificate]:
    """Issued (not revoked) certificates of the device, newest first."""
    qs = (Certificate.objects.filter(state=Certificate.State.ISSUED, run__device_id=device_id)
          .only("pk", "number", "issued_at", "run_id", "state", "verdict")
          .order_by("-issued_at"))
    if exclude_pk is not None:
        qs = qs.exclude(pk=exclude_pk)
    return list(qs)


def certificates_of_device(*, device_id: int) -> list[Certificate]:
    """Every certificate of the device but discarded drafts, newest first."""
    return list(Certificate.objects.filter(run__device_id=device_id)
                .exclude(state=Certificate.State.DISCARDED)
                .select_related("tolerance", "supersedes", "run")
                .defer("figures", "decision", "run__params", "supersedes__figures",
                       "supersedes__decision")
                .order_by("-issued_at", "-prepared_at", "-pk"))


def certificate_get(*, pk: int) -> Certificate:
    return Certificate.objects.select_related(*_CERT_RELATED).get(pk=pk)


def certificate_by_number(*, number: str) -> Certificate:
    return Certificate.objects.select_related(*_CERT_RELATED).get(number=number)


def run_for_certification(*, run_id: int) -> BenchRun:
    return (BenchRun.objects.select_related("device__device_model__device_type", "device__batch",
                                            "bench", "program", "profile", "operator", "result")
            .prefetch_related("raw_files").get(pk=run_id))


def runs_awaiting_certificate(*, limit: int = 50) -> QuerySet[BenchRun]:
    """Finished runs with neither an issued certificate nor an open draft, newest first."""
    taken = Certificate.objects.filter(state__in=[Certificate.State.ISSUED,
                                                  Certificate.State.DRAFT]).values("run_id")
    return (BenchRun.objects.filter(status=Status.DONE).exclude(pk__in=taken)
            .select_related("device__device_model", "bench", "profile", "program")
            .defer("params", "profile__spectrum", "program__program")
            .order_by("-tested_at", "-pk")[:limit])


# ---- the conditions of certification -------------------------------------------------------

@dataclass(frozen=True)
class Condition:
    """One condition a run must meet to be certified.

    Attributes
    ----------
    code : str
        ``done``, ``calibration``, ``motion``, ``record_length``, ``uncertainty``,
        ``tolerance_model``, ``tolerance_profile``, ``tolerance_active``, ``rule_before_run``,
        ``band``, ``integrity``, ``single_certificate``, ``shared_log``,
        ``reference_standard``.
    ok : bool
    message : str
        What holds, or what fails and what to do (in the current language).
    """

    code: str
    ok: bool
    message: str


def _fmt_date(d) -> str:
    return d.isoformat() if d else "—"


def result_band_for(result, tolerance: Tolerance) -> dict | None:
    """The analysed band of ``result`` that matches the tolerance's band, or None.

    The band must have been asked for when the run was analysed (``params['band']``);
    edges match within :data:`BAND_EDGE_RTOL`, an open upper edge matches the Nyquist
    frequency.
    """
    band = (result.summary or {}).get("band")
    if not band or tolerance.band_lo_hz is None:
        return None
    f1, f2 = band.get("f1_hz"), band.get("f2_hz")
    if f1 is None or f2 is None:
        return None
    hi = tolerance.band_hi_hz if tolerance.band_hi_hz is not None else result.fs_hz / 2.0
    if not (math.isclose(f1, tolerance.band_lo_hz, rel_tol=BAND_EDGE_RTOL, abs_tol=1e-9)
            and math.isclose(f2, hi, rel_tol=BAND_EDGE_RTOL)):
        return None
    return band


def _record_length(run: BenchRun, result, tolerance: Tolerance | None) -> Condition:
    s = result.summary or {}
    b = s.get("resolution_hz", (result.params or {}).get("resolution_hz"))
    mb = s.get("motion_band_hz") or (result.params or {}).get("motion_band_hz")
    if b is None or not mb:
        return Condition("record_length", False,
                         _("The result does not state its resolution and motion band."))
    # The lowest frequency that must be resolved: the motion band's lower edge, and the
    # tolerance band's lower edge when a band limit applies.
    edges = [float(mb[0])]
    if tolerance is not None and tolerance.band_sigma_limit_deg and tolerance.band_lo_hz:
        edges.append(float(tolerance.band_lo_hz))
    edges = [e for e in edges if e > 0]
    duration = float(result.duration_s)
    if not edges:
        return Condition("record_length", True,
                         _("The band starts at 0 Hz; no resolution limit applies."))
    f_low = min(edges)
    if b <= f_low:
        return Condition("record_length", True,
                         _("Record of %(t).0f s: resolution %(b).3g Hz resolves the band from "
                           "%(f).3g Hz.") % {"t": duration, "b": b, "f": f_low})
    return Condition(
        "record_length", False,
        _("Record of %(t).0f s gives a resolution of %(b).3g Hz, coarser than %(f).3g Hz (the "
          "lower edge of the band assessed): record about %(need).0f s or more at the same "
          "maximum-lag fraction, or re-analyse with a longer maximum lag.")
        % {"t": duration, "b": b, "f": f_low, "need": math.ceil(duration * b / f_low)})


def _runs_text(runs) -> str:
    return ", ".join(f"#{r.pk} ({r.device.device_model} #{r.device.serial})" for r in runs)


def _shared_log_condition(run: BenchRun) -> Condition:
    """One log cannot be the error of two devices: a log attached to a run of another device
    blocks certification unless a QA lead recorded why (``SharedLogJustification``)."""
    shared = shared_log(run=run)
    if shared is None:
        return Condition("shared_log", True, _("The run's log is attached to no other run."))
    name = {"f": shared.raw_file.original_name, "h": shared.raw_file.sha256[:12]}
    if not shared.other_devices:
        return Condition("shared_log", True,
                         _("The same log (%(f)s, SHA-256 %(h)s…) is also run %(runs)s of this "
                           "device: a re-upload.")
                         % {**name, "runs": ", ".join(f"#{r.pk}" for r in shared.same_device)})
    runs = _runs_text(shared.other_devices)
    j = shared.justification
    if j is not None:
        return Condition("shared_log", True,
                         _("The same log (%(f)s, SHA-256 %(h)s…) is also attached to run "
                           "%(runs)s; %(who)s recorded why on %(when)s: “%(reason)s”")
                         % {**name, "runs": runs,
                            "who": j.recorded_by.get_full_name() or j.recorded_by.username,
                            "when": f"{timezone.localtime(j.recorded_at):%Y-%m-%d %H:%M}",
                            "reason": j.reason})
    return Condition("shared_log", False,
                     _("The same log (%(f)s, SHA-256 %(h)s…) is also attached to run %(runs)s "
                       "of another device: one record cannot certify two devices. A QA lead "
                       "must record why on the run page before this run can be certified.")
                     % {**name, "runs": runs})


def _env_label(name: str) -> str:
    return {"temperature": _("ambient temperature"), "humidity": _("relative humidity"),
            "supply_voltage": _("supply voltage")}[name]


def _environment_condition(run: BenchRun) -> Condition:
    """The run was made within its device model's environmental limits (§6.3.3)."""
    check = environment_check(run)
    if check.ok:
        if not check.limited:
            return Condition("environment", True,
                             _("The device model sets no environmental limits."))
        return Condition("environment", True,
                         _("The environmental conditions were within the device model's "
                           "limits."))
    parts = []
    for i in check.problems:
        lim = {"lo": "—" if i.low is None else f"{i.low:g}",
               "hi": "—" if i.high is None else f"{i.high:g}", "u": i.unit,
               "q": _env_label(i.name)}
        if i.status == "missing":
            parts.append(_("the %(q)s was not recorded (limits %(lo)s … %(hi)s %(u)s)") % lim)
        else:
            parts.append(_("the %(q)s was %(v)g %(u)s, outside %(lo)s … %(hi)s %(u)s")
                         % {**lim, "v": i.value})
    return Condition("environment", False,
                     _("The run was outside the device model's environmental conditions: "
                       "%(p)s.") % {"p": "; ".join(parts)})


def certification_conditions(*, run: BenchRun, tolerance: Tolerance | None = None,
                             draft: Certificate | None = None,
                             integrity_failures: list | None = None) -> list[Condition]:
    """Which conditions for certifying ``run`` (against ``tolerance``) hold.

    The run must be done, its bench in calibration on the test date, the motion the bench
    achieved within the program's tolerance bands, the record long enough for the
    resolution the band needs, and σ's interval known. Against a tolerance, it must belong to
    the run's device model and profile, be active, have been fixed before the run was
    recorded (ILAC-G8: the decision rule is chosen beforehand), and a band limit needs the
    band in the result. The run must not hold another valid certificate or open draft
    (``draft``: the draft being signed, which does not count). The result's content hash and
    the raw files' SHA-256 are recomputed and must match (:mod:`dynerr_web.benchruns.integrity`,
    :mod:`dynerr_web.rawfiles.integrity`).

    Returns
    -------
    list of Condition
        All of them, failing ones included, in a fixed order.
    """
    out: list[Condition] = []
    result = getattr(run, "result", None) if run.status == Status.DONE else None
    if run.status != Status.DONE:
        out.append(Condition("done", False, _("The run is %(s)s, not done.")
                             % {"s": run.get_status_display()}))
    elif result is None:
        out.append(Condition("done", False, _("The run has no analysis result.")))
    else:
        out.append(Condition("done", True, _("The analysis is done.")))

    bench = run.bench
    test_date = timezone.localdate(run.tested_at)
    if bench.in_calibration(test_date):
        out.append(Condition("calibration", True,
                             _("Bench %(b)s was in calibration on %(d)s (due %(due)s).")
                             % {"b": bench.code, "d": test_date,
                                "due": _fmt_date(bench.calibration_due)}))
    else:
        out.append(Condition(
            "calibration", False,
            _("Bench %(b)s was not in calibration on the test date %(d)s (calibrated "
              "%(on)s, due %(due)s).")
            % {"b": bench.code, "d": test_date, "on": _fmt_date(bench.calibrated_on),
               "due": _fmt_date(bench.calibration_due)}))

    from dynerr_web.standards.selectors import reference_conditions  # issue 12

    out.extend(reference_conditions(run))

    if run.motion_valid is True:
        out.append(Condition("motion", True, _("The bench motion matched its program within "
                                               "the program's tolerance bands.")))
    elif run.motion_valid is False:
        detail = ((result.motion_check or {}).get("message", "") if result else "")
        out.append(Condition("motion", False,
                             _("The motion the bench achieved did not match its program within "
                               "the program's tolerance bands. %(m)s") % {"m": detail}))
    else:
        out.append(Condition("motion", False, _("The bench motion was not checked against a "
                                                "program or profile.")))

    out.append(_environment_condition(run))

    if result is not None:
        out.append(_record_length(run, result, tolerance))
        lo, hi = result.sigma_ci_low_deg, result.sigma_ci_high_deg
        dof = (result.summary or {}).get("dof_sigma")
        finite = all(v is not None and math.isfinite(v) for v in (lo, hi)) and dof
        out.append(Condition("uncertainty", bool(finite),
                             _("σ has a 95 %% interval [%(lo).3g, %(hi).3g]° (ν = %(n).0f).")
                             % {"lo": lo, "hi": hi, "n": dof} if finite
                             # xgettext:no-python-format
                             else _("The result gives no finite 95 % interval of σ.")))

    if tolerance is not None:
        device_model_id = run.device.device_model_id
        out.append(Condition(
            "tolerance_model", tolerance.device_model_id == device_model_id,
            _("Tolerance “%(t)s” is for this device model.") % {"t": tolerance.name}
            if tolerance.device_model_id == device_model_id
            else _("Tolerance “%(t)s” is for another device model.") % {"t": tolerance.name}))
        same_profile = tolerance.profile_id == _run_profile_id(run)
        out.append(Condition(
            "tolerance_profile", same_profile,
            _("The tolerance is for the profile the bench ran.") if same_profile
            else _("The tolerance is for another sea-state profile than the run's.")))
        out.append(Condition("tolerance_active", tolerance.active,
                             _("The tolerance is active.") if tolerance.active
                             else _("The tolerance is retired.")))
        fixed = tolerance.fixed_at <= run.created_at
        when = {"t": f"{timezone.localtime(tolerance.fixed_at):%Y-%m-%d %H:%M:%S}",
                "r": f"{timezone.localtime(run.created_at):%Y-%m-%d %H:%M:%S}"}
        out.append(Condition(
            "rule_before_run", fixed,
            _("The tolerance and its decision rule were fixed on %(t)s, before the run was "
              "recorded (%(r)s).") % when if fixed else
            _("The tolerance was created or changed on %(t)s, after the run was recorded "
              "(%(r)s): the decision rule must be chosen before the run.") % when))
        if tolerance.band_sigma_limit_deg is not None and result is not None:
            band = result_band_for(result, tolerance)
            hi = (f"{tolerance.band_hi_hz:g}" if tolerance.band_hi_hz is not None
                  else _("the Nyquist frequency"))
            ok = band is not None and band.get("ci95_deg") and None not in band["ci95_deg"]
            out.append(Condition(
                "band", bool(ok),
                _("σ in the band %(lo)g Hz – %(hi)s is in the result.")
                % {"lo": tolerance.band_lo_hz, "hi": hi} if ok
                else _("The tolerance limits σ in the band %(lo)g Hz – %(hi)s, but the run was "
                       "not analysed in that band: re-analyse it with that band.")
                % {"lo": tolerance.band_lo_hz, "hi": hi}))

    # The result's content hash and the raw files' SHA-256, recomputed now (audited).
    failures = integrity.check_run(run) if integrity_failures is None else integrity_failures
    out.append(Condition(
        "integrity", not failures,
        _("The result and the raw files still match their SHA-256.") if not failures
        else " ".join(c.message() for c in failures)))
    out.append(_shared_log_condition(run))

    others = Certificate.objects.filter(run=run, state__in=[Certificate.State.ISSUED,
                                                            Certificate.State.DRAFT])
    if draft is not None:
        others = others.exclude(pk=draft.pk)
    clash = others.order_by("pk").first()
    if clash is None:
        out.append(Condition("single_certificate", True,
                             _("The run holds no other valid certificate or open draft.")))
    elif clash.state == Certificate.State.ISSUED:
        out.append(Condition("single_certificate", False,
                             _("The run already holds certificate %(n)s: revoke it to issue a "
                               "replacement.") % {"n": clash.number}))
    else:
        out.append(Condition("single_certificate", False,
                             _("The run already has an open draft (#%(pk)s): sign or discard "
                               "it first.") % {"pk": clash.pk}))
    return out


# ---- what a certificate would say, before preparing it --------------------------------------

# Verdicts a certificate can be issued with as a conformity statement the device passes.
PASSING_VERDICTS = ("pass", "conditional_pass")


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
        return (self.decision or {}).get("verdict")

    @property
    def can_pass(self) -> bool:
        """No condition fails and the predicted verdict is a pass (plain or conditional)."""
        return not self.blocking and self.verdict in PASSING_VERDICTS

    @property
    def can_prepare(self) -> bool:
        return not self.blocking and self.decision is not None


def predicted_decision(*, run: BenchRun, tolerance: Tolerance) -> dict | None:
    """The decision a draft of ``run`` against ``tolerance`` would freeze, computed now.

    Same inputs as :func:`dynerr_web.certificates.services.certificate_prepare`: σ, its 95 %
    interval, ν, the uncertainty budget when the result has one, the mean and the band σ.
    """
    from .services import _decide, _freeze_budget

    result = getattr(run, "result", None) if run.status == Status.DONE else None
    if result is None or result.sigma_deg is None:
        return None
    lo, hi = result.sigma_ci_low_deg, result.sigma_ci_high_deg
    if not all(v is not None and math.isfinite(v) for v in (lo, hi)):
        return None
    band = result_band_for(result, tolerance) if tolerance.band_sigma_limit_deg else None
    if tolerance.band_sigma_limit_deg and band is None:
        return None
    figures = {"uncertainty": _freeze_budget(result), "result": {"band": band}}
    try:
        return _decide(tolerance, result, figures)
    except (ValueError, TypeError):
        return None


def certification_outlook(*, run: BenchRun, integrity_failures: list | None = None,
                          limit: int = 3) -> list[Outlook]:
    """For each active tolerance of the run's model and profile (at most ``limit``), the
    conditions, the blocking ones and the predicted verdict."""
    if run.status != Status.DONE:
        return []
    if integrity_failures is None:
        integrity_failures = integrity.check_run(run)
    result = getattr(run, "result", None)
    out = []
    for tol in list(tolerances_for_run(run=run)[:limit]):
        conds = certification_conditions(run=run, tolerance=tol,
                                         integrity_failures=integrity_failures)
        k = float(tol.sigma_factor or 1.0)
        sigma = getattr(result, "sigma_deg", None)
        hi = getattr(result, "sigma_ci_high_deg", None)
        out.append(Outlook(
            tolerance=tol, conditions=conds, blocking=[c for c in conds if not c.ok],
            decision=predicted_decision(run=run, tolerance=tol),
            k_sigma_deg=None if sigma is None else k * sigma, limit_deg=tol.sigma_limit_deg,
            k_sigma_hi_deg=None if hi is None or not math.isfinite(hi) else k * hi))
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
        numbered = (Certificate.objects.filter(number__icontains=f["q"])
                    .annotate(pk_text=Cast("pk", CharField())).values("pk_text"))
        qs = qs.filter(Q(object_repr__icontains=f["q"]) | Q(reason__icontains=f["q"])
                       | Q(model="certificates.certificate", object_pk__in=Subquery(numbered)))
    return qs.select_related("actor").order_by("seq" if f.get("order") == "asc" else "-seq")
