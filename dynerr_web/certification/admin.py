"""Admin of tolerances (editable until a certificate names one) and certificates (read-only:
they are prepared, signed and revoked through the certificate pages, never edited)."""

from django.contrib import admin

from dynerr_web.core.admin import ReadOnlyAdmin, RoleAdmin

from .models import Certificate, CertificateCounter, ImpactReview, Tolerance, TypeTestReport


@admin.register(Tolerance)
class ToleranceAdmin(RoleAdmin):
    list_display = (
        "name",
        "device_model",
        "profile",
        "sigma_limit_deg",
        "sigma_factor",
        "band_sigma_limit_deg",
        "mean_limit_deg",
        "decision_rule",
        "preset",
        "active",
        "fixed_at",
    )
    list_filter = ("decision_rule", "preset", "active")
    search_fields = ("name", "device_model__name", "profile__name", "source_clause")
    list_select_related = ("device_model", "profile")
    raw_id_fields = ("device_model", "profile")
    readonly_fields = ("created_at", "fixed_at")

    def has_delete_permission(self, request, obj=None):
        # A tolerance named on a certificate stays (PROTECT); retire it with "active".
        return super().has_delete_permission(request, obj) and not (obj and obj.is_in_use())


@admin.register(Certificate)
class CertificateAdmin(ReadOnlyAdmin):
    list_display = (
        "number",
        "state",
        "verdict",
        "run",
        "tolerance",
        "issued_at",
        "signed_name",
        "revoked_at",
    )
    list_filter = ("state", "verdict", "year")
    search_fields = ("number", "run__device__serial", "pdf_sha256")
    list_select_related = ("run", "run__device", "run__device__device_model", "tolerance")
    exclude = ("figures",)


@admin.register(CertificateCounter)
class CertificateCounterAdmin(ReadOnlyAdmin):
    list_display = ("year", "last")


@admin.register(ImpactReview)
class ImpactReviewAdmin(ReadOnlyAdmin):
    list_display = ("standard", "certificate", "decision", "signed_name", "signed_at")


@admin.register(TypeTestReport)
class TypeTestReportAdmin(ReadOnlyAdmin):
    """Issued type-test reports (kept unchanged; issued from the record page)."""

    list_display = ("number", "record", "verdict", "issued_at", "issued_by_name", "supersedes")
    search_fields = ("number", "record__device__serial", "pdf_sha256")
    list_select_related = ("record", "record__device", "supersedes")
    exclude = ("content",)
