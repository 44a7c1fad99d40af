"""Reference-standard pages: the list, one standard with its calibration certificates and the
runs it supported, and the reverse-traceability page of a standard found out of tolerance
(leads review each certificate; managers and auditors read)."""

from __future__ import annotations

import hashlib
import mimetypes
from typing import TYPE_CHECKING, Any

from django.conf import settings
from django.contrib import messages
from django.core.exceptions import ValidationError
from django.db.models import Count
from django.http import Http404, HttpResponse
from django.shortcuts import get_object_or_404, redirect, render
from django.utils import timezone
from django.utils.http import content_disposition_header
from django.utils.translation import gettext as _
from django.views import View

from dynerr_web.certificates.models import Certificate
from dynerr_web.core import roles
from dynerr_web.core.audit import audit_event
from dynerr_web.core.permissions import RoleRequiredMixin, role_required
from dynerr_web.core.roles import has_role
from dynerr_web.core.views import RoleViewMixin, apply_service_errors

from . import selectors, services
from .forms import CalibrationForm, ImpactReviewForm, OutOfToleranceForm, StandardForm
from .models import ReferenceStandard, RunReference, StandardCalibration
from .reminders import due_items

if TYPE_CHECKING:
    from django import forms

__all__ = [
    "DueView",
    "ImpactView",
    "StandardCreateView",
    "StandardDetailView",
    "StandardListView",
    "calibration_file_download",
]

#: Reverse traceability: QA leads review, managers and auditors read.
IMPACT_READERS = (roles.QA_LEAD, roles.MANAGER, roles.AUDITOR, roles.ADMIN)


class StandardListView(RoleViewMixin, View):
    read_roles = roles.EVERYONE

    def get(self, request):
        # Any: each row gains ``current`` below
        standards: list[Any] = list(
            ReferenceStandard.objects.select_related("bench")
            .annotate(n_runs=Count("run_links"))
            .order_by("code")
        )
        today = timezone.localdate()
        due = {c.standard_id: c for c in selectors.current_calibrations(standards, today)}
        for s in standards:
            s.current = due.get(s.pk)
        return render(
            request,
            "standards/standard_list.html",
            {
                "standards": standards,
                "today": today,
                "can_write": has_role(request.user, services.MANAGE_ROLES),
            },
        )


class StandardCreateView(RoleRequiredMixin, View):
    read_roles = services.MANAGE_ROLES
    write_roles = services.MANAGE_ROLES

    def get(self, request):
        return render(request, "standards/standard_form.html", {"form": StandardForm()})

    def post(self, request):
        form = StandardForm(request.POST)
        if form.is_valid():
            try:
                standard = services.standard_create(user=request.user, **form.cleaned_data)
            except ValidationError as err:
                apply_service_errors(form, err)
            else:
                return redirect("standards:standard_detail", pk=standard.pk)
        return render(request, "standards/standard_form.html", {"form": form}, status=400)


@role_required(read=roles.EVERYONE)
def calibration_file_download(request, pk: int):
    """The calibration certificate's file as it was recorded, byte for byte (an attachment,
    audited). Its SHA-256 is recomputed first: changed or missing bytes are refused (409,
    ``calibration_file_hash_mismatch``), never served."""
    cal = get_object_or_404(StandardCalibration.objects.select_related("standard"), pk=pk)
    if not cal.file_sha256 or not cal.file:
        raise Http404
    try:
        with cal.file.open("rb") as fh:
            data = fh.read()
    except OSError:
        raise Http404(_("The stored file is missing.")) from None
    if hashlib.sha256(data).hexdigest() != cal.file_sha256:
        audit_event(cal, "calibration_file_hash_mismatch", actor=request.user)
        return HttpResponse(
            _("calibration_file_hash_mismatch: the stored file no longer matches its SHA-256."),
            status=409,
            content_type="text/plain; charset=utf-8",
        )
    audit_event(cal, "download", actor=request.user, via="web")
    content_type = mimetypes.guess_type(cal.file_name)[0] or "application/octet-stream"
    resp = HttpResponse(data, content_type=content_type)
    resp["Content-Disposition"] = content_disposition_header(True, cal.file_name) or "attachment"
    resp["X-Content-SHA256"] = cal.file_sha256
    return resp


def _detail(request, standard, *, calibration_form=None, oot_form=None, status=200):
    runs = list(
        RunReference.objects.filter(standard=standard)
        .select_related("run__device__device_model", "calibration")
        .order_by("-run__tested_at")[:50]
    )
    today = timezone.localdate()
    return render(
        request,
        "standards/standard_detail.html",
        {
            "standard": standard,
            "today": today,
            "calibrations": list(standard.calibrations.select_related("recorded_by")),
            "current": selectors.calibration_on(standard, today),
            "links": runs,
            "can_write": has_role(request.user, services.MANAGE_ROLES),
            "can_read_impact": has_role(request.user, IMPACT_READERS),
            "calibration_form": calibration_form or CalibrationForm(),
            "oot_form": oot_form or OutOfToleranceForm(),
        },
        status=status,
    )


class StandardDetailView(RoleRequiredMixin, View):
    """GET the standard; POST ``action=calibration`` (a new certificate, with its file) or
    ``action=out_of_tolerance`` (leads)."""

    read_roles = roles.EVERYONE
    write_roles = services.MANAGE_ROLES

    def get(self, request, pk: int):
        standard = get_object_or_404(ReferenceStandard.objects.select_related("bench"), pk=pk)
        return _detail(request, standard)

    def post(self, request, pk: int):
        standard = get_object_or_404(ReferenceStandard.objects.select_related("bench"), pk=pk)
        if request.POST.get("action") == "out_of_tolerance":
            form: forms.Form = OutOfToleranceForm(request.POST)
            if form.is_valid():
                try:
                    services.standard_mark_out_of_tolerance(
                        standard=standard, user=request.user, **form.cleaned_data
                    )
                except ValidationError as err:
                    apply_service_errors(form, err)
                else:
                    messages.warning(
                        request,
                        _(
                            "The reference is marked out of tolerance; "
                            "review each certificate it supported."
                        ),
                    )
                    return redirect("standards:impact", pk=pk)
            return _detail(request, standard, oot_form=form, status=400)
        form = CalibrationForm(request.POST, request.FILES)
        if form.is_valid():
            try:
                services.standard_calibration_record(
                    standard=standard, user=request.user, **form.cleaned_data
                )
            except ValidationError as err:
                apply_service_errors(form, err)
            else:
                messages.success(request, _("The calibration certificate is recorded."))
                return redirect("standards:standard_detail", pk=pk)
        return _detail(request, standard, calibration_form=form, status=400)


class ImpactView(RoleRequiredMixin, View):
    """Every run and certificate the standard supported since its last good calibration, and
    the signed impact review of each certificate."""

    read_roles = IMPACT_READERS
    write_roles = services.REVIEW_ROLES

    def _render(self, request, standard, form=None, status=200):
        impact = selectors.impact_of(standard)
        return render(
            request,
            "standards/impact.html",
            {
                "standard": standard,
                "impact": impact,
                "form": form,
                "form_certificate": request.POST.get("certificate") if form is not None else None,
                "can_review": has_role(request.user, services.REVIEW_ROLES),
                "review_form": ImpactReviewForm(),
            },
            status=status,
        )

    def get(self, request, pk: int):
        standard = get_object_or_404(ReferenceStandard.objects.select_related("bench"), pk=pk)
        return self._render(request, standard)

    def post(self, request, pk: int):
        standard = get_object_or_404(ReferenceStandard.objects.select_related("bench"), pk=pk)
        form = ImpactReviewForm(request.POST)
        cert_id = request.POST.get("certificate", "")
        cert = get_object_or_404(Certificate, pk=int(cert_id)) if cert_id.isdigit() else None
        if cert is None:
            form.add_error(None, _("Choose the certificate to review."))
        elif form.is_valid():
            try:
                services.impact_review_record(
                    standard=standard,
                    certificate=cert,
                    reviewer=request.user,
                    decision=form.cleaned_data["decision"],
                    reason=form.cleaned_data["reason"],
                    password=form.cleaned_data["password"],
                )
            except ValidationError as err:
                apply_service_errors(form, err)
            else:
                messages.success(
                    request, _("The impact review of %(n)s is signed.") % {"n": cert.number}
                )
                return redirect("standards:impact", pk=pk)
        return self._render(request, standard, form=form, status=400)


class DueView(RoleViewMixin, View):
    """What falls due for calibration (benches and reference standards), with the stage and
    the last reminder sent."""

    read_roles = roles.EVERYONE

    def get(self, request):
        items = due_items()
        horizon = max(settings.DYNERR_REMINDER_DAYS)
        return render(
            request,
            "standards/due.html",
            {
                "items": [i for i in items if i.days_left <= horizon],
                "later": sum(1 for i in items if i.days_left > horizon),
                "lead_days": settings.DYNERR_REMINDER_DAYS,
                "horizon": horizon,
            },
        )
