"""Reference-standard pages: the list, a new standard, a calibration certificate's file and what
falls due (one standard's page, with the runs it supported, and its reverse-traceability page
are ``certification.standard_pages``)."""

from __future__ import annotations

import hashlib
import mimetypes
from typing import TYPE_CHECKING, Any

from django.conf import settings
from django.core.exceptions import ValidationError
from django.db.models import Count
from django.http import Http404, HttpResponse
from django.shortcuts import get_object_or_404, redirect, render
from django.utils import timezone
from django.utils.http import content_disposition_header
from django.utils.translation import gettext as _
from django.views import View

from dynerr_web.core import roles
from dynerr_web.core.audit import audit_event
from dynerr_web.core.permissions import RoleRequiredMixin, role_required
from dynerr_web.core.roles import has_role
from dynerr_web.core.views import RoleViewMixin, apply_service_errors

from . import selectors, services
from .forms import StandardForm
from .models import ReferenceStandard, StandardCalibration
from .reminders import due_items

if TYPE_CHECKING:
    pass

__all__ = [
    "DueView",
    "StandardCreateView",
    "StandardListView",
    "calibration_file_download",
    "calibration_file_response",
]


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


def calibration_file_response(request, cal: StandardCalibration, *, via: str) -> HttpResponse:
    """The calibration certificate's file as it was recorded, byte for byte (an attachment,
    audited with ``via``). Its SHA-256 is recomputed first: changed or missing bytes are
    refused (409, ``calibration_file_hash_mismatch``), never served; no file: 404."""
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
    audit_event(cal, "download", actor=request.user, via=via)
    content_type = mimetypes.guess_type(cal.file_name)[0] or "application/octet-stream"
    resp = HttpResponse(data, content_type=content_type)
    resp["Content-Disposition"] = content_disposition_header(True, cal.file_name) or "attachment"
    resp["X-Content-SHA256"] = cal.file_sha256
    return resp


@role_required(read=roles.EVERYONE)
def calibration_file_download(request, pk: int):
    """The calibration certificate's file (:func:`calibration_file_response`)."""
    cal = get_object_or_404(StandardCalibration.objects.select_related("standard"), pk=pk)
    return calibration_file_response(request, cal, via="web")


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
