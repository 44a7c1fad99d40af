"""The software validation pages: the reports, the last run's cases (expected, obtained,
tolerance, pass), the warning when the software changed since the last pass, one report's
page with the check that its PDF says what its JSON says, and the JSON and PDF downloads.

Read by the audit readers (QA lead, auditor, administrator: ``core.roles.AUDIT_READERS``,
who read the records a certificate rests on); running a validation stays an administrator's
(``manage.py validate_software``, on the server)."""

from __future__ import annotations

from django.http import FileResponse, HttpResponse
from django.shortcuts import get_object_or_404, render
from django.views import View

from dynerr_web.certification.models import ValidationReport
from dynerr_web.core.permissions import RoleRequiredMixin
from dynerr_web.core.roles import AUDIT_READERS

from .rebuild import check_rebuild
from .selectors import report_case_rows, validation_standing
from .services import validation_report_json_name

__all__ = [
    "ValidationDetailView",
    "ValidationJsonView",
    "ValidationListView",
    "ValidationPdfView",
]

READ_ROLES = AUDIT_READERS


class ValidationListView(RoleRequiredMixin, View):
    read_roles = READ_ROLES

    def get(self, request):
        standing = validation_standing()
        return render(
            request,
            "certificates/validation_list.html",
            {
                "standing": standing,
                "reports": ValidationReport.objects.select_related("ran_by")[:100],
                "rows": report_case_rows(standing.last) if standing.last else [],
            },
        )


class ValidationDetailView(RoleRequiredMixin, View):
    """One report: its cases, and (``?check=1``) its PDF rebuilt from its JSON and compared."""

    read_roles = READ_ROLES

    def get(self, request, pk: int):
        report = get_object_or_404(ValidationReport, pk=pk)
        check = check_rebuild(report) if request.GET.get("check") else None
        return render(
            request,
            "certificates/validation_detail.html",
            {"report": report, "rows": report_case_rows(report), "check": check},
        )


class ValidationJsonView(RoleRequiredMixin, View):
    read_roles = READ_ROLES

    def get(self, request, pk: int):
        report = get_object_or_404(ValidationReport, pk=pk)
        resp = HttpResponse(report.report_json.encode(), content_type="application/json")
        resp["Content-Disposition"] = (
            f'attachment; filename="{validation_report_json_name(report.number)}"'
        )
        resp["X-Content-SHA256"] = report.json_sha256
        return resp


class ValidationPdfView(RoleRequiredMixin, View):
    read_roles = READ_ROLES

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
