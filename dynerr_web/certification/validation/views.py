"""The administrators' page of the software validation: the reports, the last run, the
warning when the software changed since the last pass, and the JSON and PDF downloads."""

from __future__ import annotations

from django.http import FileResponse, HttpResponse
from django.shortcuts import get_object_or_404, render
from django.views import View

from dynerr_web.certification.models import ValidationReport
from dynerr_web.core.permissions import RoleRequiredMixin
from dynerr_web.core.roles import ADMINS

from .selectors import validation_standing
from .services import validation_report_json_name

__all__ = ["ValidationJsonView", "ValidationListView", "ValidationPdfView"]


class ValidationListView(RoleRequiredMixin, View):
    read_roles = ADMINS

    def get(self, request):
        return render(
            request,
            "certificates/validation_list.html",
            {
                "standing": validation_standing(),
                "reports": ValidationReport.objects.select_related("ran_by")[:100],
            },
        )


class ValidationJsonView(RoleRequiredMixin, View):
    read_roles = ADMINS

    def get(self, request, pk: int):
        report = get_object_or_404(ValidationReport, pk=pk)
        resp = HttpResponse(report.report_json.encode(), content_type="application/json")
        resp["Content-Disposition"] = (
            f'attachment; filename="{validation_report_json_name(report.number)}"'
        )
        resp["X-Content-SHA256"] = report.json_sha256
        return resp


class ValidationPdfView(RoleRequiredMixin, View):
    read_roles = ADMINS

    def get(self, request, pk: int):
        report = get_object_or_404(ValidationReport, pk=pk)
        resp = FileResponse(
            report.pdf.open("rb"),
            as_attachment=True,
            filename=f"{report.number}.pdf",
            content_type="application/pdf",
        )
        resp["X-Content-SHA256"] = report.pdf_sha256
        return resp
