"""HTML pages: certificates (list, detail, prepare, sign, revoke, PDF, raw logs), tolerances,
the DCC (XML), the audit trail with its export, and the public verification page.

Who reaches what is declared on each view (``read_roles`` for GET, ``write_roles`` for POST);
the verification page is the one public page, throttled per client address.
"""

from __future__ import annotations

import hashlib
import math
from typing import Any

from django.conf import settings
from django.contrib import messages
from django.contrib.auth.decorators import login_not_required
from django.core.exceptions import ValidationError
from django.core.paginator import Paginator
from django.http import FileResponse, Http404, HttpResponse, StreamingHttpResponse
from django.shortcuts import get_object_or_404, redirect, render
from django.urls import NoReverseMatch, reverse
from django.utils import timezone
from django.utils.decorators import method_decorator
from django.utils.translation import gettext as _
from django.utils.translation import gettext_lazy
from django.views import View
from rest_framework.settings import api_settings
from rest_framework.throttling import SimpleRateThrottle

from dynerr_web.core import roles
from dynerr_web.core.audit import (
    audit_record,
    export_csv,
    export_json,
    model_of_audit_label,
    verify_chain_report,
)
from dynerr_web.core.filters import page_filters
from dynerr_web.core.findings import _n
from dynerr_web.core.models import AuditEntry
from dynerr_web.core.permissions import RoleRequiredMixin
from dynerr_web.rawfiles.downloads import raw_file_response
from dynerr_web.rawfiles.integrity import IntegrityFailure
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.testing.benchruns import integrity as run_integrity
from dynerr_web.testing.benchruns.downloads import integrity_error_page
from dynerr_web.testing.benchruns.models import BenchRun
from dynerr_web.testing.typetests.models import TypeTestRecord

from . import selectors, services, signing
from .figures import CertificateFigures
from .forms import (
    AuditFilterForm,
    CertificateFilterForm,
    DiscardForm,
    PrepareForm,
    RevokeForm,
    SignForm,
    ToleranceForm,
    VerifyLookupForm,
    VerifyUploadForm,
    normalise_certificate_number,
)
from .models import Certificate
from .pdf import VERDICT_TEXT
from .presets import TOLERANCE_PRESETS, comparison_note_text, preset_values
from .serializers import ToleranceListFilter
from .typetest_report import ISSUE_ROLES as TYPETEST_ISSUE_ROLES
from .typetest_report import (
    typetest_report_current,
    typetest_report_issue,
    typetest_report_open,
)

__all__ = [
    "AUDIT_READERS",
    "CERTIFICATE_READERS",
    "RAW_READERS",
    "AuditExportView",
    "AuditListView",
    "CertificateDccView",
    "CertificateDetailView",
    "CertificateDiscardView",
    "CertificateListView",
    "CertificatePdfView",
    "CertificatePrepareView",
    "CertificateRawView",
    "CertificateRevokeView",
    "CertificateSignView",
    "ToleranceCreateView",
    "ToleranceListView",
    "VerifyLookupView",
    "VerifyView",
]

CERTIFICATE_READERS = roles.EVERYONE
RAW_READERS = (roles.QA_OPERATOR, roles.QA_LEAD, roles.AUDITOR, roles.ADMIN)
AUDIT_READERS = roles.AUDIT_READERS
PAGE_SIZE = 50


def _page(request, qs, size=PAGE_SIZE):
    return Paginator(qs, size).get_page(request.GET.get("page"))


def _errors(exc: ValidationError) -> list[str]:
    return list(exc.messages)


# ---- certificates --------------------------------------------------------------------------


class CertificateListView(RoleRequiredMixin, View):
    read_roles = CERTIFICATE_READERS

    def get(self, request):
        form = CertificateFilterForm(request.GET or None)
        page = _page(
            request, selectors.certificate_list(filters={**form.filters(), "drafts_first": True})
        )
        awaiting = (
            selectors.runs_awaiting_certificate(limit=20)
            if roles.has_role(request.user, services.PREPARE_ROLES)
            else []
        )
        return render(
            request,
            "certificates/list.html",
            {
                "filter_form": form,
                "page_obj": page,
                "certificates": page.object_list,
                "awaiting": awaiting,
            },
        )


def _detail_context(request, cert: Certificate) -> dict:
    user = request.user
    ctx = {
        "cert": cert,
        "figures": figures_of(cert),
        "decision": cert.decision,
        "verdict_text": VERDICT_TEXT.get(cert.verdict),
        "superseded_by": Certificate.objects.filter(supersedes=cert)
        .exclude(state=Certificate.State.DISCARDED)
        .first(),
        "can_sign": cert.state == Certificate.State.DRAFT
        and roles.has_role(user, services.SIGN_ROLES)
        and cert.prepared_by_id != user.pk,
        "can_revoke": cert.state == Certificate.State.ISSUED
        and roles.has_role(user, services.REVOKE_ROLES),
        "can_discard": cert.state == Certificate.State.DRAFT
        and roles.has_role(user, services.PREPARE_ROLES),
        "can_raw": roles.has_role(user, RAW_READERS),
    }
    tol = getattr(ctx["figures"], "tolerance", None)
    ctx["comparison_note"] = comparison_note_text(getattr(tol, "comparison_note", ""))
    if cert.state == Certificate.State.DRAFT:
        ctx["conditions"] = selectors.certification_conditions(
            run=cert.run, tolerance=cert.tolerance, draft=cert
        )
        ctx["sign_form"] = SignForm()
        ctx["discard_form"] = DiscardForm()
        ctx["is_preparer"] = cert.prepared_by_id == user.pk
        ctx["other_valid"] = [
            c
            for c in selectors.valid_certificates_of_device(device_id=cert.run.device_id)
            if c.pk != cert.supersedes_id
        ]
    if cert.is_final:
        ctx["integrity"] = services.certificate_integrity(cert)
        ctx["revoke_form"] = RevokeForm()
    device = cert.run.device
    ctx["device_edit_url"] = device_edit_url(device)
    if cert.state == Certificate.State.REVOKED and ctx["superseded_by"] is None:
        # The way out of a revocation: whoever may prepare drafts prepares the replacement.
        ctx["can_prepare_replacement"] = roles.has_role(user, services.PREPARE_ROLES)
    if cert.state == Certificate.State.DRAFT:
        ctx["lone_preparer"] = ctx["is_preparer"] and roles.has_role(user, services.SIGN_ROLES)
        ctx["device_changes"] = device_changes(ctx["figures"], device)
    return ctx


def device_edit_url(device) -> str:
    """Where the device's registry data is corrected: its edit page when the registry pages
    provide one (``devices:device_edit``), else the device page."""
    for args in ([device.serial], [device.pk]):
        try:
            return reverse("devices:device_edit", args=args)
        except NoReverseMatch:
            continue
    return reverse("devices:device_detail", args=[device.pk])


_DEVICE_FIELDS = (
    ("serial", "serial", gettext_lazy("serial number")),
    ("firmware", "firmware", gettext_lazy("firmware")),
    ("received_on", "received_on", gettext_lazy("received")),
)


def figures_of(cert: Certificate) -> CertificateFigures | None:
    """The certificate's frozen figures, typed (None for a row without any)."""
    return CertificateFigures.from_dict(cert.figures) if cert.figures else None


def device_changes(figures: CertificateFigures | None, device) -> list[dict]:
    """Device data that changed since the draft froze it: ``[{label, frozen, now}]``."""
    if figures is None:
        return []
    frozen = figures.device
    out = []
    for key, attr, label in _DEVICE_FIELDS:
        now: Any = getattr(device, attr, None)
        now = now.isoformat() if hasattr(now, "isoformat") else (now or "")
        was = getattr(frozen, key) or ""
        if str(was) != str(now):
            out.append({"label": label, "frozen": was or "—", "now": now or "—"})
    batch_now = device.batch.code if device.batch_id else ""
    if (frozen.batch or "") != batch_now:
        out.append({"label": _("batch"), "frozen": frozen.batch or "—", "now": batch_now or "—"})
    return out


class CertificateDetailView(RoleRequiredMixin, View):
    read_roles = CERTIFICATE_READERS

    def get(self, request, pk: int):
        try:
            cert = selectors.certificate_get(pk=pk)
        except Certificate.DoesNotExist:
            raise Http404 from None
        return render(request, "certificates/detail.html", _detail_context(request, cert))


class CertificateSignView(RoleRequiredMixin, View):
    write_roles = services.SIGN_ROLES

    def post(self, request, pk: int):
        cert = get_object_or_404(Certificate, pk=pk)
        form = SignForm(request.POST)
        if not form.is_valid():
            ctx = _detail_context(request, selectors.certificate_get(pk=pk))
            ctx["sign_form"] = form
            return render(request, "certificates/detail.html", ctx, status=400)
        try:
            cert = services.certificate_sign(
                certificate=cert,
                signer=request.user,
                password=form.cleaned_data["password"],
                function=form.cleaned_data["function"],
            )
        except ValidationError as exc:
            for m in _errors(exc):
                messages.error(request, m)
            return redirect("certificates:certificate_detail", pk=pk)
        messages.success(request, _("Certificate %(n)s is issued and signed.") % {"n": cert.number})
        return redirect("certificates:certificate_detail", pk=cert.pk)


class CertificateRevokeView(RoleRequiredMixin, View):
    write_roles = services.REVOKE_ROLES

    def post(self, request, pk: int):
        cert = get_object_or_404(Certificate, pk=pk)
        form = RevokeForm(request.POST)
        if not form.is_valid():
            ctx = _detail_context(request, selectors.certificate_get(pk=pk))
            ctx["revoke_form"] = form
            return render(request, "certificates/detail.html", ctx, status=400)
        try:
            revoked, replacement = services.certificate_revoke(
                certificate=cert,
                actor=request.user,
                password=form.cleaned_data["password"],
                reason=form.cleaned_data["reason"],
                prepare_replacement=form.cleaned_data["prepare_replacement"],
            )
        except ValidationError as exc:
            for m in _errors(exc):
                messages.error(request, m)
            return redirect("certificates:certificate_detail", pk=pk)
        messages.success(request, _("Certificate %(n)s is revoked.") % {"n": revoked.number})
        if replacement is not None:
            messages.info(
                request,
                _(
                    "You prepared the replacement draft, so another QA lead reviews and signs it. "
                    "If no other QA lead can, hand it over to a QA operator from the draft's page: "
                    "they prepare it again and you sign theirs."
                ),
            )
            return redirect("certificates:certificate_detail", pk=replacement.pk)
        messages.info(
            request,
            _(
                "A QA operator now prepares the replacement from this page "
                "(after correcting the device's data if needed); you sign "
                "it."
            ),
        )
        return redirect("certificates:certificate_detail", pk=pk)


class CertificateDiscardView(RoleRequiredMixin, View):
    write_roles = services.PREPARE_ROLES

    def post(self, request, pk: int):
        cert = get_object_or_404(Certificate, pk=pk)
        handover = request.POST.get("handover") == "1"
        data = request.POST.copy()
        if handover and not data.get("reason"):
            data["reason"] = _(
                "Handed over: a QA operator prepares it again, so that the QA "
                "lead who prepared it can sign."
            )
        form = DiscardForm(data)
        if form.is_valid():
            try:
                services.certificate_discard(
                    certificate=cert, actor=request.user, reason=form.cleaned_data["reason"]
                )
            except ValidationError as exc:
                for m in _errors(exc):
                    messages.error(request, m)
            else:
                if handover:
                    messages.success(
                        request,
                        _(
                            "The draft was handed over: a QA operator prepares the replacement "
                            "from this page, and you can sign it."
                        ),
                    )
                    if cert.supersedes_id:
                        return redirect("certificates:certificate_detail", pk=cert.supersedes_id)
                    return redirect("benchruns:run_detail", pk=cert.run_id)
                messages.success(request, _("The draft was set aside."))
        else:
            messages.error(request, _("Say why the draft is set aside."))
        return redirect("certificates:certificate_detail", pk=pk)


class CertificatePdfView(RoleRequiredMixin, View):
    read_roles = CERTIFICATE_READERS

    def get(self, request, pk: int):
        cert = get_object_or_404(Certificate, pk=pk)
        if not cert.is_final:
            raise Http404(_("A draft has no PDF."))
        try:
            fh = services.certificate_pdf_open(certificate=cert, user=request.user)
        except IntegrityFailure as exc:
            return integrity_error_page(request, [exc.check])
        suffix = "-REVOKED" if cert.state == Certificate.State.REVOKED else ""
        resp = FileResponse(
            fh,
            as_attachment=True,
            filename=f"{cert.number}{suffix}.pdf",
            content_type="application/pdf",
        )
        resp["X-Certificate-State"] = cert.state
        resp["X-Content-SHA256"] = cert.pdf_sha256
        return resp


class TypeTestReportView(RoleRequiredMixin, View):
    """The device's latest type-test report as issued (the stored, signed bytes); the roles
    that read certificates read it."""

    read_roles = CERTIFICATE_READERS

    def get(self, request, pk: int):
        record = get_object_or_404(TypeTestRecord, pk=pk)
        report = typetest_report_current(record)
        if report is None:
            raise Http404(_("No type-test report has been issued for this record yet."))
        try:
            data = typetest_report_open(report=report, user=request.user)
        except ValidationError as exc:
            return HttpResponse(exc.messages[0], status=409, content_type="text/plain")
        resp = HttpResponse(data, content_type="application/pdf")
        resp["Content-Disposition"] = f'attachment; filename="{report.number}.pdf"'
        resp["X-Content-SHA256"] = report.pdf_sha256
        return resp


class TypeTestReportIssueView(RoleRequiredMixin, View):
    """Issue (sign and keep) the record's report: the first, or a new one after a new result
    that names the one it supersedes. QA leads, as certificates."""

    write_roles = TYPETEST_ISSUE_ROLES

    def post(self, request, pk: int):
        record = get_object_or_404(TypeTestRecord, pk=pk)
        try:
            report = typetest_report_issue(record=record, user=request.user)
        except ValidationError as exc:
            for m in _errors(exc):
                messages.error(request, m)
        else:
            messages.success(
                request, _("Type-test report %(n)s is issued and signed.") % {"n": report.number}
            )
        return redirect("typetests:record", device_pk=record.device_id)


class CertificateDccView(RoleRequiredMixin, View):
    """The certificate's DCC (XML); who may read it and when are the PDF's rules."""

    read_roles = CERTIFICATE_READERS

    def get(self, request, pk: int):
        cert = get_object_or_404(Certificate, pk=pk)
        if not cert.is_final:
            raise Http404(_("A draft has no DCC."))
        try:
            data = services.certificate_dcc(certificate=cert, user=request.user)
        except IntegrityFailure as exc:
            return integrity_error_page(request, [exc.check])
        suffix = "-REVOKED" if cert.state == Certificate.State.REVOKED else ""
        resp = HttpResponse(data, content_type="application/xml")
        resp["Content-Disposition"] = f'attachment; filename="{cert.number}{suffix}.dcc.xml"'
        resp["X-Certificate-State"] = cert.state
        resp["X-Content-SHA256"] = hashlib.sha256(data).hexdigest()
        return resp


class CertificateRawView(RoleRequiredMixin, View):
    """A raw log behind a certificate (the file its SHA-256 on the PDF names)."""

    read_roles = RAW_READERS

    def get(self, request, pk: int, raw_id: int):
        cert = get_object_or_404(Certificate, pk=pk)
        figures = figures_of(cert)
        # the name the certificate's run gave the file (its figures), not the first upload's
        names = {r.id: r.name for r in figures.raw_files} if figures is not None else {}
        if raw_id not in names:
            raise Http404
        raw = get_object_or_404(RawFile, pk=raw_id)
        try:
            return raw_file_response(
                raw=raw, user=request.user, via=f"certificate {cert}", name=names[raw_id]
            )
        except IntegrityFailure as exc:
            return integrity_error_page(request, [exc.check])


class CertificatePrepareView(RoleRequiredMixin, View):
    read_roles = services.PREPARE_ROLES
    write_roles = services.PREPARE_ROLES

    def _context(self, request, run, form=None):
        tolerances = selectors.tolerances_for_run(run=run)
        replaceable = (
            Certificate.objects.filter(
                state=Certificate.State.REVOKED, run__device_id=run.device_id
            )
            .exclude(
                superseded_by__state__in=[
                    Certificate.State.DRAFT,
                    Certificate.State.ISSUED,
                    Certificate.State.REVOKED,
                ]
            )
            .order_by("-issued_at")
        )
        failures = run_integrity.check_run(run)
        outlook = selectors.certification_outlook(run=run, integrity_failures=failures, limit=50)
        # Only a tolerance every condition holds against can be chosen: "Prepare the draft"
        # is disabled, with the reasons above it, while none does.
        preparable = tolerances.filter(pk__in=[o.tolerance.pk for o in outlook if o.can_prepare])
        form = form or PrepareForm(tolerances=preparable, replaceable=replaceable)
        run_conditions = selectors.certification_conditions(run=run, integrity_failures=failures)
        # Each tolerance lists only what it adds: the run's own conditions are shown once,
        # above (they were printed again under every tolerance).
        shown = {(c.code, c.ok, str(c.message)) for c in run_conditions}
        per_tolerance = [
            (
                o.tolerance,
                [c for c in o.conditions if (c.code, c.ok, str(c.message)) not in shown],
                o,
            )
            for o in outlook
        ]
        return {
            "run": run,
            "form": form,
            "tolerances": preparable,
            "device_edit_url": device_edit_url(run.device),
            "run_conditions": run_conditions,
            "per_tolerance": per_tolerance,
            "replaceable": replaceable,
            "other_valid": selectors.valid_certificates_of_device(device_id=run.device_id),
            "can_prepare": any(o.can_prepare for o in outlook),
        }

    def get(self, request, run_id: int):
        run = self._run(run_id)
        ctx = self._context(request, run)
        wanted = request.GET.get("supersedes", "")
        if wanted.isdigit() and any(c.pk == int(wanted) for c in ctx["replaceable"]):
            ctx["form"] = PrepareForm(
                tolerances=ctx["tolerances"],
                replaceable=ctx["replaceable"],
                initial={"supersedes": int(wanted)},
            )
        return render(request, "certificates/prepare.html", ctx)

    def post(self, request, run_id: int):
        run = self._run(run_id)
        ctx = self._context(request, run)
        form = PrepareForm(
            request.POST, tolerances=ctx["tolerances"], replaceable=ctx["replaceable"]
        )
        if not form.is_valid():
            ctx["form"] = form
            return render(request, "certificates/prepare.html", ctx, status=400)
        try:
            cert = services.certificate_prepare(
                run=run,
                tolerance=form.cleaned_data["tolerance"],
                prepared_by=request.user,
                remarks=form.cleaned_data["remarks"],
                supersedes=form.cleaned_data["supersedes"],
            )
        except ValidationError as exc:
            for m in _errors(exc):
                form.add_error(None, m)
            ctx["form"] = form
            return render(request, "certificates/prepare.html", ctx, status=400)
        messages.success(request, _("Draft prepared; a QA lead reviews and signs it."))
        return redirect("certificates:certificate_detail", pk=cert.pk)

    @staticmethod
    def _run(run_id):
        try:
            return selectors.run_for_certification(run_id=run_id)
        except BenchRun.DoesNotExist:
            raise Http404 from None


# ---- tolerances ----------------------------------------------------------------------------


class ToleranceListView(RoleRequiredMixin, View):
    read_roles = roles.EVERYONE

    def get(self, request):
        filters = page_filters(request, ToleranceListFilter)
        page = _page(request, selectors.tolerance_list(filters=filters))
        return render(
            request,
            "certificates/tolerance_list.html",
            {"page_obj": page, "tolerances": page.object_list},
        )


def preset_shown(data: dict) -> dict | None:
    """What a chosen preset puts in the tolerance, shown in the form before it is saved.

    `data`: the form's cleaned fields (``preset``, ``error_model``, ``latitude_deg``,
    ``profile``, ``device_model``; any may be missing). Returns None without a preset, else
    ``{"name", "rows": [(label, value)], "problems": [text]}`` — the values
    :func:`~.presets.preset_values` gives (the ones saved), or what it still needs.
    """
    key = data.get("preset")
    if not key or key not in TOLERANCE_PRESETS:
        return None
    p = TOLERANCE_PRESETS[key]
    profile, model = data.get("profile"), data.get("device_model")
    problems = []
    if model is not None and model.device_type.kind not in p.device_kinds:
        problems.append(
            _("This preset is not for a %(kind)s: saving it would be refused.")
            % {"kind": model.device_type.get_kind_display()}
        )
    latitude = data.get("latitude_deg")
    if p.latitude_secant and latitude is None:
        problems.append(
            _("Its limit depends on the latitude (L · sec φ): give the latitude of the test.")
        )
    if p.relative_to_reading is not None and profile is None:
        problems.append(
            _(
                "Its limit depends on the profile's motion (a share of the reading): choose the "
                "sea-state profile."
            )
        )
    rows: list[tuple[str, str]] = []
    try:  # the values saved with the preset (one computation: presets.preset_values)
        v = preset_values(
            key,
            error_model=data.get("error_model") or "gaussian",
            latitude_deg=latitude,
            motion_sigma_deg=profile.sigma_deg if profile is not None else None,
        )
    except ValueError:
        v = None  # what is missing is in `problems`
    if v is not None:
        f = ToleranceForm.base_fields
        rows = [
            (str(f["sigma_limit_deg"].label), _n(v["sigma_limit_deg"], 4) + "°"),
            (str(f["sigma_factor"].label), _n(v["sigma_factor"], 4)),
            (str(f["source_clause"].label), v["source_clause"]),
            (str(f["comparison_note"].label), comparison_note_text(v["comparison_note"])),
        ]
        if v["band_lo_hz"] is not None:
            hi = _n(v["band_hi_hz"], 4) if v["band_hi_hz"] is not None else _("Nyquist")
            rows.append((_("Band, Hz"), f"{_n(v['band_lo_hz'], 4)} – {hi}"))
            rows.append(
                (str(f["band_sigma_limit_deg"].label), _n(v["band_sigma_limit_deg"], 4) + "°")
            )
    return {"name": p.name, "rows": rows, "problems": problems}


class TolerancePresetValuesView(RoleRequiredMixin, View):
    """``GET`` the tolerance form's fields → the preset's values as an HTML fragment (the
    form's script shows them as a preset is chosen; nothing is saved)."""

    read_roles = roles.LEADS
    write_roles = roles.LEADS

    def get(self, request):
        form = ToleranceForm(request.GET)
        form.is_valid()  # the fields given are enough: the others are not asked for here
        return render(
            request,
            "certificates/_preset_values.html",
            {"shown": preset_shown(form.cleaned_data)},
        )


class ToleranceCreateView(RoleRequiredMixin, View):
    read_roles = roles.LEADS
    write_roles = roles.LEADS

    def get(self, request):
        initial = {k: request.GET[k] for k in ("device_model", "profile") if request.GET.get(k)}
        return render(
            request, "certificates/tolerance_form.html", {"form": ToleranceForm(initial=initial)}
        )

    def post(self, request):
        form = ToleranceForm(request.POST)
        if request.POST.get("show_values"):
            # Without script: "Show the preset's values" sends the form; nothing is saved.
            form.is_valid()
            return render(
                request,
                "certificates/tolerance_form.html",
                {"form": form, "shown": preset_shown(form.cleaned_data)},
            )
        if form.is_valid():
            d = form.cleaned_data
            try:
                if d["preset"]:
                    tol = services.tolerance_create_from_preset(
                        actor=request.user,
                        preset=d["preset"],
                        device_model=d["device_model"],
                        profile=d["profile"],
                        decision_rule=d["decision_rule"],
                        error_model=d["error_model"] or "gaussian",
                        latitude_deg=d["latitude_deg"],
                        mean_limit_deg=d["mean_limit_deg"],
                        name=d["name"],
                        reason=d["reason"],
                    )
                else:
                    tol = services.tolerance_create(
                        actor=request.user,
                        device_model=d["device_model"],
                        profile=d["profile"],
                        name=d["name"],
                        sigma_limit_deg=d["sigma_limit_deg"],
                        sigma_factor=d["sigma_factor"] or 1.0,
                        decision_rule=d["decision_rule"],
                        mean_limit_deg=d["mean_limit_deg"],
                        band_lo_hz=d["band_lo_hz"],
                        band_hi_hz=d["band_hi_hz"],
                        band_sigma_limit_deg=d["band_sigma_limit_deg"],
                        source_clause=d["source_clause"],
                        comparison_note=d["comparison_note"],
                        reason=d["reason"],
                    )
            except ValidationError as exc:
                for m in _errors(exc):
                    form.add_error(None, m)
            else:
                messages.success(request, _("Tolerance “%(t)s” saved.") % {"t": tol.name})
                return redirect("certificates:tolerance_list")
        return render(request, "certificates/tolerance_form.html", {"form": form}, status=400)


# ---- audit trail ---------------------------------------------------------------------------

AUDIT_PAGE_SIZE = 25


def _audit_models() -> list[str]:
    return list(AuditEntry.objects.order_by("model").values_list("model", flat=True).distinct())


def audit_model_label(label: str) -> str:
    """``benchruns.rawfile`` → the model's verbose name in the user's language ("Raw file");
    the label itself for a model that no longer exists."""
    try:
        model = model_of_audit_label(label)
    except LookupError:
        return label
    # A name Django derived from the class ("harmonic run") is looked up in the catalogue.
    return _(str(model._meta.verbose_name)).capitalize()


class AuditListView(RoleRequiredMixin, View):
    read_roles = AUDIT_READERS

    def get(self, request):
        models = _audit_models()
        labels = {m: audit_model_label(m) for m in models}
        form = AuditFilterForm(request.GET or None, models=models, labels=labels)
        filters = form.filters()
        page = _page(request, selectors.audit_entry_list(filters=filters), size=AUDIT_PAGE_SIZE)
        for entry in page.object_list:
            entry.model_label = labels.get(entry.model) or audit_model_label(entry.model)
        report = (
            verify_chain_report(expect_head=request.GET.get("head") or None)
            if request.GET.get("verify")
            else None
        )
        return render(
            request,
            "certificates/audit.html",
            {
                "filter_form": form,
                "filter_errors": form.filter_errors(),
                "page_obj": page,
                "entries": page.object_list,
                "report": report,
                "query": request.GET.urlencode(),
            },
        )


class AuditExportView(RoleRequiredMixin, View):
    """The (filtered) trail as CSV or JSON, oldest first, with every hash."""

    read_roles = AUDIT_READERS

    def get(self, request, fmt: str):
        if fmt not in ("csv", "json"):
            raise Http404(_("Export as .csv or .json."))
        form = AuditFilterForm(request.GET or None, models=_audit_models())
        filters = form.filters()
        qs = selectors.audit_entry_list(filters={**filters, "order": "asc"})
        audit_record(
            action=AuditEntry.Action.EVENT,
            model="core.auditentry",
            object_pk="*",
            object_repr="audit trail export",
            actor=request.user,
            changes={
                "event": "export",
                "format": fmt,
                "filters": {k: str(v) for k, v in filters.items()},
            },
        )
        stamp = timezone.now().strftime("%Y%m%dT%H%M%SZ")
        entries = qs.iterator(chunk_size=2000)
        if fmt == "json":
            resp = StreamingHttpResponse(
                export_json(entries, filters={k: str(v) for k, v in filters.items()}),
                content_type="application/json; charset=utf-8",
            )
        else:
            resp = StreamingHttpResponse(
                export_csv(entries), content_type="text/csv; charset=utf-8"
            )
        resp["Content-Disposition"] = f'attachment; filename="dynerr-audit-{stamp}.{fmt}"'
        return resp


# ---- public verification -------------------------------------------------------------------


class VerifyThrottle(SimpleRateThrottle):
    """Requests per client address on the public verification pages (``verify`` rate)."""

    scope = "verify"

    def get_rate(self):
        return api_settings.DEFAULT_THROTTLE_RATES.get(self.scope, "30/minute")

    def get_ident(self, request):
        # X-Forwarded-For is trusted only behind configured proxies (REST_FRAMEWORK
        # NUM_PROXIES); otherwise a client could pick a new address per request.
        if api_settings.NUM_PROXIES is None:
            return request.META.get("REMOTE_ADDR", "")
        return super().get_ident(request)

    def get_cache_key(self, request, view):
        return self.cache_format % {"scope": self.scope, "ident": self.get_ident(request)}


def _throttled(request) -> HttpResponse | None:
    t = VerifyThrottle()
    # a Django view, not an APIView: this throttle's cache key does not read the view
    if t.allow_request(request, None):  # type: ignore[arg-type]
        return None
    wait = t.wait()
    resp = render(
        request,
        "certificates/verify_throttled.html",
        {"wait": math.ceil(wait) if wait else None},
        status=429,
    )
    if wait:
        resp["Retry-After"] = str(math.ceil(wait))
    return resp


@method_decorator(login_not_required, name="dispatch")
class VerifyLookupView(View):
    """Public: type a number, go to its verification page."""

    def get(self, request):
        if (resp := _throttled(request)) is not None:
            return resp
        form = VerifyLookupForm(request.GET or None)
        if form.is_valid():
            return redirect("certificates:verify", number=form.cleaned_data["number"])
        return render(
            request,
            "certificates/verify_lookup.html",
            {"form": form, "lab_name": settings.LAB_NAME},
        )


def signature_wording(code: str) -> str:
    """The public page's sentence for a :class:`~.signing.SignatureCheck` ``code``: no exception
    names or internals, in the reader's language."""
    texts = {
        "not_pdf": _("the file cannot be read as a PDF."),
        "unsigned": _("the PDF carries no digital signature."),
        "unverifiable": _("the signature is damaged and cannot be validated."),
        "changed": _("the signed content was changed after signing."),
        "invalid": _("the signature is not cryptographically valid."),
        "untrusted": _("the PDF was not signed with the laboratory's key."),
        "appended": _("content was added to the PDF after it was signed."),
        "holds": _("the signature holds: signed with the laboratory's key, unchanged since."),
    }
    return texts.get(code, _("the signature cannot be validated."))


@method_decorator(login_not_required, name="dispatch")
class VerifyView(View):
    """Public: is certificate ``number`` valid or revoked; does an uploaded PDF match it?"""

    def _cert(self, number):
        try:
            return selectors.certificate_by_number(number=number)
        except Certificate.DoesNotExist:
            return None

    def _render(self, request, number, cert, form, check=None, status=200):
        figures = figures_of(cert) if cert is not None else None
        lab = figures.lab.name if figures is not None else None
        ctx = {
            "number": number,
            "cert": cert,
            "form": form,
            "check": check,
            "lab_name": lab or settings.LAB_NAME,
        }
        if cert is not None:
            ctx["superseded_by"] = (
                Certificate.objects.filter(supersedes=cert)
                .exclude(state=Certificate.State.DISCARDED)
                .filter(state__in=[Certificate.State.ISSUED, Certificate.State.REVOKED])
                .first()
            )
            ctx["verdict_text"] = VERDICT_TEXT.get(cert.verdict)
            ctx["figures"] = figures
            # The record and the standing must carry the lab's key: a certificate un-revoked
            # (or its record rewritten) by whoever lifted the triggers is never shown valid.
            ctx["tampered"] = services.certificate_mac_failure(cert)
            # The DCC link: the certificate page's download, so the PDF's rules (signed in, a
            # reading role) apply; a visitor finds the DCC embedded in the PDF.
            if not ctx["tampered"] and roles.has_role(request.user, CERTIFICATE_READERS):
                ctx["dcc_url"] = reverse("certificates:dcc", args=[cert.pk])
        return render(
            request, "certificates/verify.html", ctx, status=404 if cert is None else status
        )

    def get(self, request, number: str):
        if (resp := _throttled(request)) is not None:
            return resp
        canonical = normalise_certificate_number(number)
        if canonical != number:
            # "de-2026-000123" or "DE 2026 000123" typed into the address bar.
            return redirect("certificates:verify", number=canonical)
        cert = self._cert(number)
        if cert is not None and not cert.is_final:
            cert = None
        return self._render(request, number, cert, VerifyUploadForm())

    def post(self, request, number: str):
        if (resp := _throttled(request)) is not None:
            return resp
        number = normalise_certificate_number(number)
        cert = self._cert(number)
        if cert is None or not cert.is_final:
            return self._render(request, number, None, VerifyUploadForm())
        form = VerifyUploadForm(request.POST, request.FILES)
        if not form.is_valid():
            return self._render(request, number, cert, form, status=400)
        data = form.cleaned_data["pdf"].read()
        digest = hashlib.sha256(data).hexdigest()
        other = None
        if digest != cert.pdf_sha256:
            # The PDF of another certificate: say which, and whether that one still holds.
            other = (
                Certificate.objects.filter(pdf_sha256=digest)
                .exclude(number__isnull=True)
                .values("number", "state", "revoked_at", "revoke_reason")
                .first()
            )
        check = {
            "sha256": digest,
            # The record itself must carry the lab's key: a PDF and its hash swapped in the
            # database together do not match (core.contentmac).
            "matches": digest == cert.pdf_sha256 and cert.mac_ok(),
            "standing_ok": cert.state_mac_ok(),
            "other": other,
            "signature": signing.verify_pdf(data),
        }
        check["signature_text"] = signature_wording(check["signature"].code)
        return self._render(request, number, cert, form, check=check)
