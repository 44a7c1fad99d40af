"""HTML routes of certificates, tolerances, the audit trail and the public verification page."""

from django.urls import path

from . import views
from .validation import views as validation_views

app_name = "certificates"
urlpatterns = [
    path("certificates/", views.CertificateListView.as_view(), name="list"),
    path(
        "certificates/<int:pk>/", views.CertificateDetailView.as_view(), name="certificate_detail"
    ),
    path("certificates/<int:pk>/pdf", views.CertificatePdfView.as_view(), name="pdf"),
    path(
        "type-tests/records/<int:pk>/report.pdf",
        views.TypeTestReportView.as_view(),
        name="typetest_report",
    ),
    path(
        "type-tests/records/<int:pk>/report/issue/",
        views.TypeTestReportIssueView.as_view(),
        name="typetest_report_issue",
    ),
    path("certificates/<int:pk>/dcc.xml", views.CertificateDccView.as_view(), name="dcc"),
    path("certificates/<int:pk>/raw/<int:raw_id>", views.CertificateRawView.as_view(), name="raw"),
    path("certificates/<int:pk>/sign/", views.CertificateSignView.as_view(), name="sign"),
    path("certificates/<int:pk>/revoke/", views.CertificateRevokeView.as_view(), name="revoke"),
    path("certificates/<int:pk>/discard/", views.CertificateDiscardView.as_view(), name="discard"),
    path(
        "certificates/prepare/<int:run_id>/", views.CertificatePrepareView.as_view(), name="prepare"
    ),
    path("tolerances/", views.ToleranceListView.as_view(), name="tolerance_list"),
    path("tolerances/new/", views.ToleranceCreateView.as_view(), name="tolerance_new"),
    path(
        "tolerances/preset-values/",
        views.TolerancePresetValuesView.as_view(),
        name="tolerance_preset_values",
    ),
    path("audit/", views.AuditListView.as_view(), name="audit"),
    path("audit/export.<str:fmt>", views.AuditExportView.as_view(), name="audit_export"),
    path("validation/", validation_views.ValidationListView.as_view(), name="validation_list"),
    path(
        "validation/<int:pk>/",
        validation_views.ValidationDetailView.as_view(),
        name="validation_detail",
    ),
    path(
        "validation/<int:pk>/report.json",
        validation_views.ValidationJsonView.as_view(),
        name="validation_json",
    ),
    path(
        "validation/<int:pk>/report.pdf",
        validation_views.ValidationPdfView.as_view(),
        name="validation_pdf",
    ),
    path("verify/", views.VerifyLookupView.as_view(), name="verify_lookup"),
    path("verify/<str:number>/", views.VerifyView.as_view(), name="verify"),
]
