"""Writes for tolerances and certificates: prepare, sign (issue), revoke, discard.

* A QA operator (or lead) **prepares** a draft for a finished run against a tolerance: the
  conditions of :func:`~.selectors.certification_conditions` must hold, and every figure the
  certificate will print is frozen into the draft together with the decision
  (:mod:`.decision`). A draft has no number.
* A QA lead other than the preparer **signs** it by re-entering their password. In one
  transaction the year's counter row is locked (``SELECT … FOR UPDATE``) and advanced, the
  PDF is rendered and signed with the lab's key (PAdES), stored, and the record hash and the
  signature hash (over the record hash and the PDF's SHA-256) written. Nothing is consumed
  if any step fails, so numbers ``DE-YYYY-NNNNNN`` are unique and gap-free per year.
* An issued certificate never changes (this module, ``Certificate.save`` and database
  triggers refuse). A correction **revokes** it with a reason (lead, password again) and
  issues a replacement that names it (ISO/IEC 17025 §7.8.8); the old PDF stays available.
"""

from __future__ import annotations

import hashlib
import logging
from dataclasses import dataclass

from django.conf import settings
from django.contrib.auth import authenticate
from django.core.exceptions import PermissionDenied, ValidationError
from django.core.files.base import ContentFile
from django.db import transaction
from django.utils import timezone
from django.utils.translation import gettext as _

from dynerr_web.benchruns import integrity
from dynerr_web.benchruns.environment import environment_check
from dynerr_web.benchruns.models import AnalysisResult, BenchRun
from dynerr_web.benchruns.selectors import deterministic_table_for
from dynerr_web.core import canonical, roles
from dynerr_web.core.audit import audit_context, audit_event, chain_head
from dynerr_web.core.canonical import canonical_json
from dynerr_web.core.lockout import is_locked, lockout_message
from dynerr_web.devices.models import customer_of
from dynerr_web.notifications.events import notify
from dynerr_web.rawfiles.integrity import MESSAGES, IntegrityCheck, IntegrityFailure, audit_failure
from dynerr_web.rawfiles.services import stored_files_guard
from dynerr_web.references.selectors import sea_trial_for

from . import decision as rules
from . import figures as fig
from . import pdf as pdf_mod
from . import records, signing
from .models import (
    Certificate,
    CertificateCounter,
    ImmutableCertificateError,
    Tolerance,
)
from .presets import TOLERANCE_PRESETS, preset_values
from .selectors import certification_conditions, result_band_for

__all__ = [
    "MEANING",
    "CertificationError",
    "Integrity",
    "SignatureRefused",
    "certificate_discard",
    "certificate_integrity",
    "certificate_mac_failure",
    "certificate_pdf_open",
    "certificate_prepare",
    "certificate_revoke",
    "certificate_sign",
    "certificate_update",
    "number_format",
    "record_hash",
    "tolerance_create",
    "tolerance_create_from_preset",
    "tolerance_update",
]

log = logging.getLogger(__name__)

#: The meaning of the signature, printed with it (21 CFR 11.50-style manifestation).
MEANING = "approved"
PREPARE_ROLES = roles.QA
SIGN_ROLES = (roles.QA_LEAD,)
REVOKE_ROLES = (roles.QA_LEAD,)


class CertificationError(ValidationError):
    """The run cannot be certified; ``conditions`` lists those that fail."""

    def __init__(self, conditions):
        self.conditions = [c for c in conditions if not c.ok]
        super().__init__([c.message for c in self.conditions])


class SignatureRefused(ValidationError):
    """Wrong password, wrong role, or the signer prepared the draft."""


def number_format(year: int, seq: int) -> str:
    """``DE-YYYY-NNNNNN``."""
    return f"DE-{year:04d}-{seq:06d}"


def _canonical(payload) -> str:
    return canonical_json(payload, **canonical.RECORD).decode()


def _sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def _require(user, allowed, what: str) -> None:
    if not roles.has_role(user, allowed):
        raise PermissionDenied(_("Your role does not allow you to %(w)s.") % {"w": what})


# ---- tolerances ----------------------------------------------------------------------------

_TOLERANCE_FIELDS = (
    "name",
    "preset",
    "source_clause",
    "sigma_limit_deg",
    "mean_limit_deg",
    "band_lo_hz",
    "band_hi_hz",
    "band_sigma_limit_deg",
    "sigma_factor",
    "comparison_note",
    "decision_rule",
    "active",
)


@transaction.atomic
def tolerance_create(
    *,
    actor,
    device_model,
    profile,
    name: str,
    sigma_limit_deg: float,
    decision_rule: str,
    sigma_factor: float = 1.0,
    mean_limit_deg: float | None = None,
    band_lo_hz: float | None = None,
    band_hi_hz: float | None = None,
    band_sigma_limit_deg: float | None = None,
    preset: str = "",
    source_clause: str = "",
    comparison_note: str = "",
    reason: str = "",
) -> Tolerance:
    """A tolerance of ``device_model`` under ``profile`` (QA lead or admin)."""
    _require(actor, roles.LEADS, _("define tolerances"))
    tol = Tolerance(
        device_model=device_model,
        profile=profile,
        name=name,
        sigma_limit_deg=sigma_limit_deg,
        decision_rule=decision_rule,
        sigma_factor=sigma_factor,
        mean_limit_deg=mean_limit_deg,
        band_lo_hz=band_lo_hz,
        band_hi_hz=band_hi_hz,
        band_sigma_limit_deg=band_sigma_limit_deg,
        preset=preset,
        source_clause=source_clause,
        comparison_note=comparison_note,
    )
    tol.full_clean()
    with audit_context(actor=actor, reason=reason):
        tol.save()
    return tol


def tolerance_create_from_preset(
    *,
    actor,
    preset: str,
    device_model,
    profile,
    decision_rule: str,
    error_model: str = "gaussian",
    latitude_deg: float | None = None,
    mean_limit_deg: float | None = None,
    name: str = "",
    reason: str = "",
) -> Tolerance:
    """A tolerance with a standard's limit (:data:`~.presets.TOLERANCE_PRESETS`).

    The profile's motion σ is the "reading" of limits relative to it (inclinometers).
    """
    try:
        values = preset_values(
            preset,
            error_model=error_model,
            latitude_deg=latitude_deg,
            motion_sigma_deg=profile.sigma_deg,
        )
    except ValueError as exc:
        raise ValidationError(str(exc), code="preset_invalid") from exc
    kind = device_model.device_type.kind
    if kind not in TOLERANCE_PRESETS[preset].device_kinds:
        raise ValidationError(
            _("Preset “%(p)s” is for %(kinds)s, not for a %(kind)s.")
            % {
                "p": TOLERANCE_PRESETS[preset].name,
                "kinds": ", ".join(TOLERANCE_PRESETS[preset].device_kinds),
                "kind": device_model.device_type.get_kind_display(),
            },
            code="preset_wrong_kind",
        )
    title = name or f"{TOLERANCE_PRESETS[preset].name} — {profile.name} v{profile.version}"
    return tolerance_create(
        actor=actor,
        device_model=device_model,
        profile=profile,
        name=title[:160],
        decision_rule=decision_rule,
        mean_limit_deg=mean_limit_deg,
        reason=reason,
        **values,
    )


@transaction.atomic
def tolerance_update(*, tolerance: Tolerance, actor, reason: str = "", **changes) -> Tolerance:
    """Change a tolerance; refused once a certificate names it (make a new one then)."""
    _require(actor, roles.LEADS, _("change tolerances"))
    unknown = set(changes) - set(_TOLERANCE_FIELDS)
    if unknown:
        raise ValidationError(
            _("Unknown tolerance fields: %(f)s") % {"f": ", ".join(unknown)}, code="not_editable"
        )
    tolerance = Tolerance.objects.select_for_update().get(pk=tolerance.pk)
    for k, v in changes.items():
        setattr(tolerance, k, v)
    tolerance.full_clean()
    with audit_context(actor=actor, reason=reason):
        tolerance.save()
    return tolerance


# ---- freezing the figures ------------------------------------------------------------------


def _iso(v):
    return v.isoformat() if v else None


def _person(user) -> str:
    if user is None:
        return ""
    return user.get_full_name() or user.get_username()


def _latency_text(summary: dict) -> str:
    lat = summary.get("latency") or {}
    if lat.get("latency_s") is None:
        return ""
    return f"{lat['latency_s']:.4g} s, " + (
        "compensated" if lat.get("compensated") else "not compensated"
    )


def _customer_figures(device) -> fig.Customer | None:
    """The customer who ordered the test and the order number (§7.8.2.1 e), or None."""
    customer, order = customer_of(device)
    if customer is None:
        return (
            fig.Customer(name="", address="", contact="", order_reference=order) if order else None
        )
    contact = ", ".join(
        x for x in (customer.contact_name, customer.contact_email, customer.contact_phone) if x
    )
    return fig.Customer(
        id=customer.pk,
        name=customer.name,
        address=customer.address,
        contact=contact,
        order_reference=order,
    )


def _device_figures(device) -> fig.DeviceFigures:
    dm = device.device_model
    dtype = dm.device_type
    return fig.DeviceFigures(
        id=device.pk,
        type=dtype.name,
        kind=dtype.kind,
        quantity=dtype.quantity,
        manufacturer=dm.manufacturer,
        model=dm.name,
        serial=device.serial,
        firmware=device.firmware,
        batch=device.batch.code if device.batch else "",
        received_on=_iso(device.received_on),
    )


def _bench_figures(run: BenchRun) -> fig.BenchFigures:
    b = run.bench
    return fig.BenchFigures(
        code=b.code,
        name=b.name,
        axis=b.axis,
        reference_sensor=b.reference_sensor,
        calibration_certificate=b.calibration_certificate,
        calibrated_on=_iso(b.calibrated_on),
        calibration_due=_iso(b.calibration_due),
        in_calibration=b.in_calibration(timezone.localdate(run.tested_at)),
    )


def _profile_figures(profile) -> fig.ProfileFigures:
    return fig.ProfileFigures(
        id=profile.pk,
        name=profile.name,
        family=profile.family,
        version=profile.version,
        axis=profile.axis,
        source=profile.source,
        vessel=profile.vessel,
        band_hz=(profile.band_lo_hz, profile.band_hi_hz),
        sigma_deg=profile.sigma_deg,
    )


def _program_figures(program) -> fig.ProgramFigures | None:
    if program is None:
        return None
    return fig.ProgramFigures(
        code=program.code,
        seed=program.seed,
        duration_s=program.duration_s,
        n_components=program.n_components,
        scale=program.scale,
        alarm_db=program.alarm_db,
        abort_db=program.abort_db,
    )


def _method_figures(result: AnalysisResult) -> fig.MethodFigures:
    s = result.summary or {}
    params = result.params or {}
    band = s.get("motion_band_hz") or params.get("motion_band_hz")
    return fig.MethodFigures(
        reference=pdf_mod.METHOD_REFERENCE,
        analysis_version=result.analysis_version,
        estimator=s.get("method", params.get("method")),
        window=s.get("window", params.get("window")),
        max_lag_s=s.get("max_lag_s", params.get("max_lag_s")),
        nperseg=s.get("nperseg", params.get("nperseg")),
        resolution_hz=s.get("resolution_hz", params.get("resolution_hz")),
        dof=s.get("dof", result.dof),
        dof_sigma=s.get("dof_sigma"),
        motion_band_hz=None if band is None else tuple(band),
        detrend=params.get("detrend"),
        latency_text=_latency_text(s),
    )


def _result_figures(result: AnalysisResult, tolerance: Tolerance) -> fig.ResultFigures:
    s = result.summary or {}
    band = result_band_for(result, tolerance) if tolerance.band_sigma_limit_deg else s.get("band")
    return fig.ResultFigures(
        sigma_deg=result.sigma_deg,
        sigma_time_deg=result.sigma_time_deg,
        mean_deg=result.mean_deg,
        rms_deg=result.rms_deg,
        sigma_ci95_deg=(result.sigma_ci_low_deg, result.sigma_ci_high_deg),
        n=result.n,
        fs_hz=result.fs_hz,
        duration_s=result.duration_s,
        bands=fig.freeze(
            [s["bands"][k] for k in ("drift", "motion", "noise") if k in (s.get("bands") or {})]
        ),
        band=fig.freeze(band),
        findings=fig.freeze(list(s.get("findings") or [])),
        content_sha256=result.content_sha256,
        **_mean_interval(s),
    )


def _mean_interval(summary: dict) -> dict:
    """The mean's ``mean_u_deg``, ``mean_dof``, ``mean_ci95_deg`` when the result states them."""
    u, ci = summary.get("mean_u_deg"), summary.get("mean_ci95_deg")
    if u is None or not ci or None in ci:
        return {}
    nu = summary.get("mean_dof")
    return {
        "mean_u_deg": float(u),
        "mean_dof": None if nu is None else float(nu),
        "mean_ci95_deg": (float(ci[0]), float(ci[1])),
    }


def _motion_check_figures(mc: dict | None) -> fig.MotionCheck | None:
    if not mc:
        return None
    return fig.MotionCheck(
        valid=mc.get("valid"),
        status=mc.get("status"),
        message=mc.get("message"),
        total_level_db=mc.get("total_level_db"),
    )


def _deterministic_figures(device) -> fig.Deterministic | None:
    det = deterministic_table_for(device=device)
    if det is None or not det.table:
        return None
    t = fig.freeze(det.table)
    return fig.Deterministic(
        series_id=det.pk,
        tested_at=_iso(det.tested_at),
        amplitudes_deg=t.get("amplitudes_deg"),
        periods_s=t.get("periods_s"),
        rms_deg=t.get("rms_deg"),
        worst=t.get("worst"),
    )


def _sea_trial_figures(device_model, profile) -> tuple[fig.SeaTrial, ...]:
    trial = sea_trial_for(device_model=device_model, profile=profile)
    if trial is None or trial.sigma_deg is None:
        return ()
    return (
        fig.SeaTrial(
            id=trial.pk,
            name=trial.name,
            vessel=trial.vessel,
            date=_iso(trial.trial_date),
            reference_instrument=trial.reference_instrument,
            sigma_deg=trial.sigma_deg,
            mean_deg=trial.mean_deg,
        ),
    )


def _tolerance_figures(tolerance: Tolerance) -> fig.ToleranceFigures:
    return fig.ToleranceFigures(
        id=tolerance.pk,
        name=tolerance.name,
        preset=tolerance.preset,
        source_clause=tolerance.source_clause,
        limit_deg=tolerance.sigma_limit_deg,
        k=tolerance.sigma_factor,
        comparison_note=tolerance.comparison_note,
        mean_limit_deg=tolerance.mean_limit_deg,
        band_hz=None
        if tolerance.band_lo_hz is None
        else (tolerance.band_lo_hz, tolerance.band_hi_hz),
        band_limit_deg=tolerance.band_sigma_limit_deg,
        rule=tolerance.decision_rule,
        fixed_at=_iso(tolerance.fixed_at),
    )


def _freeze_figures(
    run: BenchRun, tolerance: Tolerance, result: AnalysisResult
) -> fig.CertificateFigures:
    """Every value the certificate prints (frozen into the draft as ``to_dict()``)."""
    device = run.device
    if run.profile is not None:
        profile = run.profile
    elif run.program is not None:
        profile = run.program.profile
    else:  # the bench-run services give every run a profile or a program
        raise ValueError(f"run {run.pk} names neither a profile nor a program")
    psd = (result.curves or {}).get("psd") or {}
    return fig.CertificateFigures(
        schema_version=fig.SCHEMA_VERSION,
        lab=fig.Lab(name=settings.LAB_NAME, address=settings.LAB_ADDRESS),
        device=_device_figures(device),
        run=fig.RunFigures(
            id=run.pk,
            tested_at=_iso(run.tested_at),
            created_at=_iso(run.created_at),
            operator=_person(run.operator),
            heading=run.heading,
            method=run.method,
        ),
        bench=_bench_figures(run),
        environment=fig.Environment.from_dict(
            environment_check(run, device.device_model).to_dict()
        ),
        customer=_customer_figures(device),
        profile=_profile_figures(profile),
        program=_program_figures(run.program),
        method=_method_figures(result),
        result=_result_figures(result, tolerance),
        uncertainty=fig.Uncertainty.from_dict(_freeze_budget(result)),
        motion_check=_motion_check_figures(result.motion_check),
        psd=fig.Psd(f_hz=tuple(psd.get("f") or ()), G=tuple(psd.get("G") or ())),
        deterministic=_deterministic_figures(device),
        sea_trials=_sea_trial_figures(device.device_model, profile),
        raw_files=tuple(
            # as the run names its files (its links): the bytes may be another run's too
            fig.RawFileFigures(
                id=link.raw_file_id,
                name=link.name,
                role=link.file_role,
                size=link.size,
                sha256=link.sha256,
            )
            for link in sorted(run.file_links.all(), key=lambda link: link.raw_file_id)
        ),
        tolerance=_tolerance_figures(tolerance),
        absent=fig.SIGNING_KEYS,  # added when the draft is signed
    )


def _freeze_budget(result: AnalysisResult) -> dict:
    """The uncertainty of σ the certificate states and decides with (frozen with the figures).

    ``{"basis": "budget", "budget": {…}}`` with the result's GUM budget
    (:mod:`analysis.uncertainty`), or ``{"basis": "chi-square", "reason": …, "U_deg": σ_hi − σ}``
    when the result has none (the bench states no reference data, or an older result).
    """
    s = result.summary or {}
    budget = s.get("budget")
    if budget:
        keep = (
            "sigma_deg",
            "rows",
            "u_c_deg",
            "dof_eff",
            "coverage",
            "k",
            "k_t",
            "k_method",
            "U_deg",
            "shift_deg",
            "interval_deg",
            "u_plus_deg",
            "u_minus_deg",
            "u_type_a_deg",
            "reference",
            "findings",
            "sigma_corrected_deg",
            "reference_noise",
        )
        return {"basis": "budget", "budget": {k: budget.get(k) for k in keep if k in budget}}
    reason = s.get("budget_reason")
    if isinstance(reason, dict):
        reason = reason.get("text")
    return {
        "basis": "chi-square",
        "reason": reason or "The analysis result carries no uncertainty budget.",
        "U_deg": result.sigma_ci_high_deg - result.sigma_deg,
    }


def _decide(tolerance: Tolerance, result: AnalysisResult, figures: dict) -> dict:
    s = result.summary or {}
    unc = figures.get("uncertainty") or {}
    return rules.decide(
        budget=unc.get("budget") if unc.get("basis") == "budget" else None,
        rule=tolerance.decision_rule,
        k=tolerance.sigma_factor,
        sigma=result.sigma_deg,
        ci_low=result.sigma_ci_low_deg,
        ci_high=result.sigma_ci_high_deg,
        dof=s.get("dof_sigma"),
        sigma_limit=tolerance.sigma_limit_deg,
        mean=result.mean_deg,
        mean_limit=tolerance.mean_limit_deg,
        mean_u=s.get("mean_u_deg"),
        mean_dof=s.get("mean_dof"),
        band=figures["result"]["band"] if tolerance.band_sigma_limit_deg is not None else None,
        band_sigma_limit=tolerance.band_sigma_limit_deg,
    ).to_dict()


# ---- prepare -------------------------------------------------------------------------------


def _check(run: BenchRun, tolerance: Tolerance, draft: Certificate | None = None) -> None:
    conditions = certification_conditions(run=run, tolerance=tolerance, draft=draft)
    if not all(c.ok for c in conditions):
        raise CertificationError(conditions)


def _integrity_gate(
    run: BenchRun, tolerance: Tolerance | None, draft: Certificate | None = None
) -> None:
    """Refuse a run whose result or raw files fail their hash, *before* the transaction.

    The failure's audit entry is written here, outside the service's transaction, so the
    refusal (which rolls that transaction back) does not take the entry with it.
    """
    run = (
        BenchRun.objects.select_related("result", "bench", "device")
        .prefetch_related("file_links__raw_file")
        .get(pk=run.pk)
    )
    if integrity.check_run(run):
        raise CertificationError(
            certification_conditions(run=run, tolerance=tolerance, draft=draft)
        )


def certificate_prepare(
    *,
    run: BenchRun,
    tolerance: Tolerance,
    prepared_by,
    remarks: str = "",
    supersedes: Certificate | None = None,
) -> Certificate:
    """Prepare a draft certificate (see :func:`_prepare`); a tampered run is refused first."""
    _require(prepared_by, PREPARE_ROLES, _("prepare certificates"))
    _integrity_gate(run, tolerance)
    return _prepare(
        run=run,
        tolerance=tolerance,
        prepared_by=prepared_by,
        remarks=remarks,
        supersedes=supersedes,
    )


@transaction.atomic
def _prepare(
    *,
    run: BenchRun,
    tolerance: Tolerance,
    prepared_by,
    remarks: str = "",
    supersedes: Certificate | None = None,
) -> Certificate:
    """Prepare a draft certificate: conditions checked, figures and decision frozen.

    Parameters
    ----------
    run : BenchRun
        A finished run.
    tolerance : Tolerance
        Of the run's device model and profile, fixed before the run was recorded.
    prepared_by : User
        A QA operator or lead.
    remarks : str
        Printed nowhere; kept with the draft for the reviewer.
    supersedes : Certificate, optional
        A revoked certificate this one replaces (of the same device, not yet replaced).

    Raises
    ------
    CertificationError
        A condition fails (the exception lists them).
    PermissionDenied
        ``prepared_by`` holds no QA role.
    """
    _require(prepared_by, PREPARE_ROLES, _("prepare certificates"))
    run = BenchRun.objects.select_for_update().get(pk=run.pk)  # one draft per run at a time
    run = (
        BenchRun.objects.select_related(
            "device__device_model__device_type",
            "device__batch",
            "bench",
            "program__profile",
            "profile",
            "operator",
            "result",
        )
        .prefetch_related("file_links__raw_file")
        .get(pk=run.pk)
    )
    if supersedes is not None:
        supersedes = Certificate.objects.select_for_update().get(pk=supersedes.pk)
        if supersedes.state != Certificate.State.REVOKED:
            raise ValidationError(
                _("Only a revoked certificate can be replaced; revoke %(n)s first.")
                % {"n": supersedes.number},
                code="not_revoked",
            )
        if (
            Certificate.objects.filter(supersedes=supersedes)
            .exclude(state=Certificate.State.DISCARDED)
            .exists()
        ):
            raise ValidationError(
                _("Certificate %(n)s already has a replacement.") % {"n": supersedes.number},
                code="already_replaced",
            )
        if supersedes.run.device_id != run.device_id:
            raise ValidationError(
                _("A replacement must be for the same device as %(n)s.") % {"n": supersedes.number},
                code="replacement_other_device",
            )
        # A discarded replacement draft keeps the one-to-one link: free it for the new one.
        for old in Certificate.objects.filter(
            supersedes=supersedes, state=Certificate.State.DISCARDED
        ):
            old.supersedes = None
            with audit_context(actor=prepared_by, reason=_("replacement prepared anew")):
                old.save(update_fields=["supersedes"])
    _check(run, tolerance)
    result = run.result
    figures = _freeze_figures(run, tolerance, result).to_dict()
    decision = _decide(tolerance, result, figures)
    cert = Certificate(
        run=run,
        tolerance=tolerance,
        state=Certificate.State.DRAFT,
        verdict=decision["verdict"],
        decision=decision,
        figures=figures,
        remarks=remarks,
        prepared_by=prepared_by,
        supersedes=supersedes,
    )
    cert.full_clean()
    with audit_context(actor=prepared_by, reason=_("certificate prepared")):
        cert.save()
    notify("certificate.draft", cert)
    return cert


@transaction.atomic
def certificate_update(*, certificate: Certificate, actor, remarks: str) -> Certificate:
    """Change a draft's remarks. An issued or revoked certificate is refused."""
    cert = Certificate.objects.select_for_update().get(pk=certificate.pk)
    if cert.state != Certificate.State.DRAFT:
        raise ImmutableCertificateError(
            _(
                "Certificate %(n)s is %(s)s and cannot be changed; revoke it and issue a "
                "replacement."
            )
            % {"n": cert.number or cert.pk, "s": cert.get_state_display()}
        )
    _require(actor, PREPARE_ROLES, _("edit certificates"))
    cert.remarks = remarks
    cert.full_clean()
    with audit_context(actor=actor):
        cert.save(update_fields=["remarks"])
    return cert


@transaction.atomic
def certificate_discard(*, certificate: Certificate, actor, reason: str) -> Certificate:
    """Set a draft aside (it never had a number, so numbering stays gap-free)."""
    _require(actor, PREPARE_ROLES, _("discard drafts"))
    cert = Certificate.objects.select_for_update().get(pk=certificate.pk)
    if cert.state != Certificate.State.DRAFT:
        raise ImmutableCertificateError(
            _("Only a draft can be discarded; %(n)s is %(s)s.")
            % {"n": cert.number or cert.pk, "s": cert.get_state_display()}
        )
    if not reason.strip():
        raise ValidationError(_("Say why the draft is discarded."), code="reason_required")
    cert.state = Certificate.State.DISCARDED
    with audit_context(actor=actor, reason=reason):
        cert.save(update_fields=["state"])
    return cert


# ---- sign ----------------------------------------------------------------------------------


def _check_password(user, password: str, *, certificate: Certificate, what: str) -> None:
    if is_locked(user.get_username()):
        audit_event(
            certificate, f"{what} refused", actor=user, reason=_("too many wrong passwords")
        )
        raise SignatureRefused(lockout_message())
    who = authenticate(username=user.get_username(), password=password or "")
    if who is None or who.pk != user.pk:
        # Outside the caller's transaction, so the refusal itself stays in the trail.
        audit_event(certificate, f"{what} refused", actor=user, reason=_("wrong password"))
        raise SignatureRefused(_("The password is not correct; nothing was signed."))


def record_hash(cert: Certificate) -> str:
    """SHA-256 over what the signature approves: number, run, result, figures, decision,
    tolerance, signer, time, meaning and the superseded number (canonical JSON)."""
    return _sha256_text(
        _canonical(
            {
                "number": cert.number,
                "certificate": cert.pk,
                "run": cert.run_id,
                "result_sha256": cert.figures.get("result", {}).get("content_sha256"),
                "figures_sha256": _sha256_text(_canonical(cert.figures)),
                "decision": cert.decision,
                "verdict": cert.verdict,
                "tolerance": cert.tolerance_id,
                "signer": {"id": cert.signed_by_id, "name": cert.signed_name},
                "signed_at": _iso(cert.signed_at),
                "meaning": cert.signature_meaning,
                "supersedes": cert.supersedes.number if cert.supersedes is not None else None,
            }
        )
    )


def _signature_hash(record_sha256: str, pdf_sha256: str) -> str:
    return _sha256_text(record_sha256 + pdf_sha256)


def _next_number(year: int) -> tuple[int, str]:
    """Advance the year's counter under a row lock (concurrent signers queue here)."""
    # get_or_create (its own savepoint; a concurrent first signer's row is waited for and
    # then read) rather than a bulk INSERT … ON CONFLICT: a new year's counter is saved, so it
    # is in the audit trail like every other row (core.capture finds bulk writes).
    CertificateCounter.objects.get_or_create(year=year, defaults={"last": 0})
    counter = CertificateCounter.objects.select_for_update().get(year=year)
    counter.last += 1
    counter.save(update_fields=["last"])
    return counter.last, number_format(year, counter.last)


def certificate_sign(
    *, certificate: Certificate, signer, password: str, now=None, function: str = ""
) -> Certificate:
    """Review and sign a draft: it becomes an issued certificate with a number and a PDF.

    Parameters
    ----------
    certificate : Certificate
        A draft.
    signer : User
        A QA lead who did not prepare the draft.
    password : str
        The signer's password, re-entered: the act of signing (checked with
        ``django.contrib.auth.authenticate``).
    now : datetime, optional
        Signing time (tests); default now.
    function : str
        The signatory's function printed under the signature (ISO/IEC 17025 §7.8.2.1 o);
        default the signer's role ("QA lead").

    Returns
    -------
    Certificate
        Issued, with ``number``, ``pdf``, ``pdf_sha256``, ``record_sha256`` and
        ``signature_hash``.

    Raises
    ------
    SignatureRefused
        Wrong password, or the signer prepared the draft.
    PermissionDenied
        The signer is not a QA lead.
    CertificationError
        A condition no longer holds.
    """
    _require(signer, SIGN_ROLES, _("sign certificates"))
    _check_password(signer, password, certificate=certificate, what="signature")
    issue_refusal = records.issue_refusal()
    if issue_refusal is not None:
        raise ValidationError(issue_refusal, code="site_url_default")
    _integrity_gate(certificate.run, certificate.tolerance, draft=certificate)
    return _sign(
        certificate_id=certificate.pk,
        signer=signer,
        now=now or timezone.now(),
        function=records.signatory_function(signer, function),
    )


@transaction.atomic
def _sign(*, certificate_id: int, signer, now, function: str = "") -> Certificate:
    cert = Certificate.objects.select_for_update().get(pk=certificate_id)
    if cert.state != Certificate.State.DRAFT:
        raise ImmutableCertificateError(
            _("Certificate %(n)s is %(s)s, not a draft.")
            % {"n": cert.number or cert.pk, "s": cert.get_state_display()}
        )
    if cert.prepared_by_id == signer.pk:
        raise SignatureRefused(
            _("The reviewer who signs must not be the one who prepared the certificate.")
        )
    cert = Certificate.objects.select_related(
        "run__device__device_model",
        "run__bench",
        "run__program",
        "run__profile",
        "run__result",
        "tolerance",
        "prepared_by",
        "supersedes",
    ).get(pk=certificate_id)
    _check(cert.run, cert.tolerance, draft=cert)
    year = timezone.localtime(now).year
    seq, number = _next_number(year)
    cert.number, cert.year, cert.seq = number, year, seq
    cert.signed_by, cert.signed_name = signer, _person(signer)
    cert.signed_at = cert.issued_at = now
    cert.signature_meaning = MEANING
    # The audit chain's head, printed and signed: a later truncation of the trail is found by
    # comparing with it (core.audit.published_heads).
    signing_items = records.signing_figures(function=function)
    figures = fig.CertificateFigures.from_dict(cert.figures).signed(
        audit_head=chain_head(),
        signatory=fig.Signatory.from_dict(signing_items["signatory"]),
        accreditation=fig.Accreditation.from_dict(signing_items["accreditation"]),
        signature=fig.SignatureLevel.from_dict(signing_items["signature"]),
    )
    cert.figures = figures.to_dict()
    cert.record_sha256 = record_hash(cert)
    sup = cert.supersedes
    data = pdf_mod.render_certificate_pdf(
        number=number,
        figures=figures,
        decision=cert.decision,
        signature={
            "prepared_by": _person(cert.prepared_by),
            "prepared_at": _iso(cert.prepared_at),
            "signed_name": cert.signed_name,
            "signed_at": _iso(now),
            "meaning": MEANING,
            "record_sha256": cert.record_sha256,
            "issued_on": timezone.localdate(now).isoformat(),
            "function": function,
        },
        verify_url=cert.verify_url(),
        supersedes=None
        if sup is None
        else {
            "number": sup.number,
            "revoked_at": _iso(sup.revoked_at),
            "reason": sup.revoke_reason,
        },
    )
    signed = signing.sign_pdf(
        data,
        reason=f"{number}: {MEANING} by {cert.signed_name}",
        location=settings.LAB_ADDRESS,
        name=cert.signed_name,
    )
    cert.pdf_sha256 = hashlib.sha256(signed).hexdigest()
    cert.signature_hash = _signature_hash(cert.record_sha256, cert.pdf_sha256)
    cert.signing_cert_sha256 = signing.lab_certificate_sha256()
    cert.content_mac = cert.expected_mac()
    cert.state = Certificate.State.ISSUED
    cert.state_mac = cert.expected_state_mac()
    # A failure after the file was written must not leave it behind.
    with stored_files_guard() as created:
        cert.pdf.save(f"{number}.pdf", ContentFile(signed), save=False)
        created.append(cert.pdf.name)
        cert.full_clean()
        with audit_context(actor=signer, reason=_("certificate signed: %(m)s") % {"m": MEANING}):
            cert.save()
            audit_event(
                cert,
                "signed",
                actor=signer,
                meaning=MEANING,
                number=number,
                pdf_sha256=cert.pdf_sha256,
                signature_hash=cert.signature_hash,
            )
            notify("certificate.issued", cert)
    return cert


# ---- revoke --------------------------------------------------------------------------------


def certificate_revoke(
    *,
    certificate: Certificate,
    actor,
    password: str,
    reason: str,
    prepare_replacement: bool = False,
    replacement_tolerance=None,
    replacement_run=None,
) -> tuple[Certificate, Certificate | None]:
    """Revoke an issued certificate (QA lead, password re-entered, reason required).

    With ``prepare_replacement`` a draft naming it is prepared in the same transaction, for
    ``replacement_run`` (default: the same run) against ``replacement_tolerance`` (default:
    the same tolerance); it is signed like any draft and gets a new number.

    Returns
    -------
    (revoked, replacement draft or None)
    """
    _require(actor, REVOKE_ROLES, _("revoke certificates"))
    if not (reason or "").strip():
        raise ValidationError(_("A revocation needs its reason."), code="reason_required")
    _check_password(actor, password, certificate=certificate, what="revocation")
    return _revoke(
        certificate_id=certificate.pk,
        actor=actor,
        reason=reason.strip(),
        prepare_replacement=prepare_replacement,
        replacement_tolerance=replacement_tolerance,
        replacement_run=replacement_run,
    )


@transaction.atomic
def _revoke(
    *, certificate_id, actor, reason, prepare_replacement, replacement_tolerance, replacement_run
):
    cert = Certificate.objects.select_for_update().get(pk=certificate_id)
    if cert.state != Certificate.State.ISSUED:
        raise ImmutableCertificateError(
            _("Only an issued certificate can be revoked; %(n)s is %(s)s.")
            % {"n": cert.number or cert.pk, "s": cert.get_state_display()}
        )
    cert.state = Certificate.State.REVOKED
    cert.revoked_at = timezone.now()
    cert.revoked_by = actor
    cert.revoke_reason = reason
    # The new standing under the key (the triggers let a revocation change only these).
    cert.state_mac = cert.expected_state_mac()
    with audit_context(actor=actor, reason=reason):
        cert.save(update_fields=["state", "revoked_at", "revoked_by", "revoke_reason", "state_mac"])
        audit_event(cert, "revoked", actor=actor, number=cert.number)
        notify("certificate.revoked", cert)
    replacement = None
    if prepare_replacement:
        replacement = certificate_prepare(
            run=replacement_run or cert.run,
            tolerance=replacement_tolerance or cert.tolerance,
            prepared_by=actor,
            supersedes=cert,
            remarks=_("Replaces %(n)s: %(r)s") % {"n": cert.number, "r": reason},
        )
    return cert, replacement


# ---- reading the stored PDF ----------------------------------------------------------------


def certificate_pdf_open(*, certificate: Certificate, user, via: str = "web"):
    """Open the issued PDF (binary) and record the download in the audit trail.

    Raises
    ------
    IntegrityFailure
        The certificate's record does not match its MAC (``certificate_mac_mismatch``: it
        was rewritten without the key), or its standing does not match its state MAC
        (``certificate_state_mac_mismatch``: revoked, un-revoked or its reason rewritten
        without the key); nothing is served and the failure is audited.
    """
    if not certificate.is_final or not certificate.pdf:
        raise ValidationError(_("A draft has no PDF yet."), code="no_pdf")
    check = certificate_mac_failure(certificate)
    if check is not None:
        raise IntegrityFailure(check)
    fh = certificate.pdf.open("rb")
    audit_event(certificate, "download", actor=user, via=via, sha256=certificate.pdf_sha256)
    return fh


CERTIFICATE_MAC_MISMATCH = "certificate_mac_mismatch"
CERTIFICATE_HASH_MISMATCH = "certificate_hash_mismatch"
CERTIFICATE_STATE_MAC_MISMATCH = "certificate_state_mac_mismatch"


def _certificate_label(check: IntegrityCheck) -> str:
    """The certificate's number as its reader knows it (``DE-2026-000123``), else its record key."""
    number = (
        Certificate.objects.filter(pk=check.object_pk).values_list("number", flat=True).first()
        if str(check.object_pk).isdigit()
        else None
    )
    return number or _("record %(pk)s") % {"pk": check.object_pk}


def _certificate_mac_changed(check: IntegrityCheck) -> str:
    return _(
        "Certificate %(n)s was changed in the database: its record, PDF and signature "
        "hashes do not carry the lab's key (rewritten with recomputed hashes). Do not rely "
        "on it; tell the quality manager."
    ) % {"n": _certificate_label(check)}


def _certificate_hash_changed(check: IntegrityCheck) -> str:
    return _(
        "Certificate %(n)s no longer matches its hashes (%(what)s). Do not rely on it; "
        "tell the quality manager."
    ) % {"n": _certificate_label(check), "what": check.actual}


def _certificate_state_mac_changed(check: IntegrityCheck) -> str:
    return _(
        "Certificate %(n)s: its standing (issued or revoked, when, by whom and why) "
        "was changed in the database and does not carry the lab's key. Do not rely on it, "
        'neither on "valid" nor on "revoked"; tell the quality manager.'
    ) % {"n": _certificate_label(check)}


MESSAGES[CERTIFICATE_MAC_MISMATCH] = _certificate_mac_changed
MESSAGES[CERTIFICATE_HASH_MISMATCH] = _certificate_hash_changed
MESSAGES[CERTIFICATE_STATE_MAC_MISMATCH] = _certificate_state_mac_changed


def _mac_check(cert: Certificate) -> IntegrityCheck:
    return IntegrityCheck(
        False,
        CERTIFICATE_MAC_MISMATCH,
        "certificates.certificate",
        str(cert.pk),
        expected=cert.record_sha256,
        actual=cert.content_mac or "(no MAC)",
        text=f"certificate {cert.number} ({cert.pk}): its number and record, PDF and "
        "signature hashes do not match its MAC (rewritten without the key)",
    )


def _state_mac_check(cert: Certificate) -> IntegrityCheck:
    at = "" if cert.revoked_at is None else cert.revoked_at.isoformat()
    return IntegrityCheck(
        False,
        CERTIFICATE_STATE_MAC_MISMATCH,
        "certificates.certificate",
        str(cert.pk),
        expected=cert.state_mac or "(no MAC)",
        # The MAC the stored standing calls for: one audit event per tampered standing.
        actual=cert.expected_state_mac(),
        text=f"certificate {cert.number} ({cert.pk}): its standing (state {cert.state}, "
        f"revoked_at {at or '-'}, revoked_by {cert.revoked_by_id or '-'}, reason "
        f"{cert.revoke_reason!r}) does not match its state MAC (changed without the key)",
    )


def certificate_mac_failure(certificate: Certificate, *, audit: bool = True):
    """The first of the certificate's two MACs that fails (record, then standing), audited;
    ``None`` when both hold. Cheap (no file is read): for the public verification page and
    the PDF download."""
    if not certificate.mac_ok():
        check = _mac_check(certificate)
    elif not certificate.state_mac_ok():
        check = _state_mac_check(certificate)
    else:
        return None
    if audit:
        audit_failure(certificate, check)
    return check


@dataclass(frozen=True)
class Integrity:
    """Whether a certificate's stored record still agrees with itself and with its MAC."""

    pdf_matches: bool
    record_matches: bool
    signature_matches: bool
    mac_matches: bool = True
    state_matches: bool = True

    @property
    def ok(self) -> bool:
        return (
            self.pdf_matches
            and self.record_matches
            and self.signature_matches
            and self.mac_matches
            and self.state_matches
        )


def certificate_integrity(certificate: Certificate, *, audit: bool = True) -> Integrity:
    """Recompute the stored PDF's SHA-256, the record hash and the signature hash, and
    check the record's MAC and the standing's MAC; a failure is audited (once per
    certificate and code)."""
    if not certificate.is_final:
        return Integrity(False, False, False, False, False)
    try:
        with certificate.pdf.open("rb") as fh:
            digest = hashlib.file_digest(fh, "sha256").hexdigest()
    except (OSError, ValueError):
        digest = ""
    rec = record_hash(certificate)
    result = Integrity(
        pdf_matches=digest == certificate.pdf_sha256,
        record_matches=rec == certificate.record_sha256,
        signature_matches=_signature_hash(rec, certificate.pdf_sha256)
        == certificate.signature_hash,
        mac_matches=certificate.mac_ok(),
        state_matches=certificate.state_mac_ok(),
    )
    if audit and not result.state_matches:
        audit_failure(certificate, _state_mac_check(certificate))
    if audit and not result.mac_matches:
        audit_failure(certificate, _mac_check(certificate))
    elif audit and not (result.pdf_matches and result.record_matches and result.signature_matches):
        what = [
            name
            for name, ok in (
                ("pdf", result.pdf_matches),
                ("record", result.record_matches),
                ("signature", result.signature_matches),
            )
            if not ok
        ]
        audit_failure(
            certificate,
            IntegrityCheck(
                False,
                CERTIFICATE_HASH_MISMATCH,
                "certificates.certificate",
                str(certificate.pk),
                expected=certificate.record_sha256,
                actual=", ".join(what),
                text=f"certificate {certificate.number} ({certificate.pk}): "
                f"{', '.join(what)} hash(es) do not recompute",
            ),
        )
    return result
