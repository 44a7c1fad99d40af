"""One reference standard's page (its calibration certificates and the runs it supported) and
the reverse-traceability page of a standard found out of tolerance (leads review each
certificate; managers and auditors read). They sit here, above the lab and testing, because
they show runs and certificates."""

from __future__ import annotations

from typing import TYPE_CHECKING

from django.contrib import messages
from django.core.exceptions import ValidationError
from django.shortcuts import get_object_or_404, redirect, render
from django.utils import timezone
from django.utils.translation import gettext as _
from django.views import View

from dynerr_web.core import roles
from dynerr_web.core.permissions import RoleRequiredMixin
from dynerr_web.core.roles import has_role
from dynerr_web.core.views import apply_service_errors
from dynerr_web.lab.standards import selectors as standard_selectors
from dynerr_web.lab.standards import services as standard_services
from dynerr_web.lab.standards.dcc import DccAmbiguous, DccResult, read_calibration_dcc
from dynerr_web.lab.standards.forms import CalibrationDccForm, CalibrationForm
from dynerr_web.lab.standards.held import held_upload, hold_upload
from dynerr_web.lab.standards.models import ReferenceStandard
from dynerr_web.testing.benchruns.models import RunReference

from . import services
from .forms import ImpactReviewForm, OutOfToleranceForm
from .impact import impact_of
from .models import Certificate

if TYPE_CHECKING:
    from django import forms

__all__ = ["IMPACT_READERS", "ImpactView", "StandardDetailView"]

#: Reverse traceability: QA leads review, managers and auditors read.
IMPACT_READERS = (roles.QA_LEAD, roles.MANAGER, roles.AUDITOR, roles.ADMIN)


def _detail(request, standard, *, calibration_form=None, dcc_form=None, oot_form=None, status=200):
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
            "current": standard_selectors.calibration_on(standard, today),
            "links": runs,
            "can_write": has_role(request.user, standard_services.MANAGE_ROLES),
            "can_read_impact": has_role(request.user, IMPACT_READERS),
            "calibration_form": calibration_form or CalibrationForm(),
            "dcc_form": dcc_form or CalibrationDccForm(),
            "oot_form": oot_form or OutOfToleranceForm(),
        },
        status=status,
    )


class StandardDetailView(RoleRequiredMixin, View):
    """GET the standard; POST ``action=calibration`` (a new certificate, with its file),
    ``action=dcc_import`` (a new certificate read from its DCC) or ``action=out_of_tolerance``
    (leads)."""

    read_roles = roles.EVERYONE
    write_roles = standard_services.MANAGE_ROLES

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
        if request.POST.get("action") == "dcc_import":
            return self._dcc_import(request, standard)
        form = CalibrationForm(request.POST, request.FILES)
        if form.is_valid():
            try:
                standard_services.standard_calibration_record(
                    standard=standard, user=request.user, **form.cleaned_data
                )
            except ValidationError as err:
                apply_service_errors(form, err)
            else:
                messages.success(request, _("The calibration certificate is recorded."))
                return redirect("standards:standard_detail", pk=pk)
        return _detail(request, standard, calibration_form=form, status=400)

    def _dcc_import(self, request, standard):
        """Import a DCC; one stating several angle results is held and the form asks which
        result (``lab.standards.held``), then the held bytes are imported with the choice."""
        held = held_upload(request.user, request.POST.get("held", ""))
        results: tuple[DccResult, ...] = ()
        if held is not None and request.POST.get("result") is not None:
            try:  # the choices of the held file, so the posted key is checked against them
                read_calibration_dcc(held.data, serial=standard.serial)
            except DccAmbiguous as err:
                results = tuple(err.results)
            except ValidationError:
                pass
        form = CalibrationDccForm(
            request.POST, request.FILES, results=results, held_name=held.name if held else ""
        )
        if form.is_valid():
            upload = form.cleaned_data["dcc_file"]
            if not upload and held is None:
                form.add_error(
                    "dcc_file",
                    ValidationError(
                        "dcc_held_expired: "
                        + _("The held file is no longer kept (an hour at most); choose it again."),
                        code="dcc_held_expired",
                    ),
                )
                return _detail(request, standard, dcc_form=form, status=400)
            if not upload:
                assert held is not None
                upload = held.as_upload()
            try:
                cal = standard_services.standard_calibration_import_dcc(
                    standard=standard,
                    user=request.user,
                    file=upload,
                    result=form.cleaned_data.get("result") or "",
                )
            except DccAmbiguous as err:
                kept = hold_upload(request.user, upload)
                form = CalibrationDccForm(
                    {"held": kept.sha256, "result": ""}, results=err.results, held_name=kept.name
                )
                form.full_clean()
                form.errors.pop("result", None)  # not the user's omission: the choice is asked
                form.add_error(
                    "result",
                    ValidationError(
                        "dcc_ambiguous: "
                        + _(
                            "The DCC states %(n)s angle results with an uncertainty (a "
                            "calibration at several points): choose the one whose U the "
                            "bench uses."
                        )
                        % {"n": len(err.results)},
                        code="dcc_ambiguous",
                    ),
                )
            except ValidationError as err:
                apply_service_errors(form, err)
            else:
                messages.success(
                    request,
                    _("Calibration certificate %(n)s is imported from its DCC.")
                    % {"n": cal.certificate_number or cal.pk},
                )
                return redirect("standards:standard_detail", pk=standard.pk)
        return _detail(request, standard, dcc_form=form, status=400)


class ImpactView(RoleRequiredMixin, View):
    """Every run and certificate the standard supported since its last good calibration, and
    the signed impact review of each certificate."""

    read_roles = IMPACT_READERS
    write_roles = services.REVIEW_ROLES

    def _render(self, request, standard, form=None, status=200):
        impact = impact_of(standard)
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
