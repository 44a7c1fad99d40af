from django.contrib import admin

from dynerr_web.core.admin import ReadOnlyAdmin, ReadOnlyTabularInline, RoleAdmin

from .models import SeaTrialRawFile, SeaTrialReference


class SeaTrialRawFileInline(ReadOnlyTabularInline):
    model = SeaTrialRawFile
    fields = ("raw_file", "original_name", "role", "uploaded_at", "uploaded_by")


@admin.register(SeaTrialRawFile)
class SeaTrialRawFileAdmin(ReadOnlyAdmin):
    """A sea trial's own name and role for a stored file (written by the upload service)."""

    list_display = ("trial", "original_name", "role", "raw_file", "uploaded_at", "uploaded_by")
    search_fields = ("original_name", "raw_file__sha256")
    list_select_related = ("trial", "raw_file", "uploaded_by")


@admin.register(SeaTrialReference)
class SeaTrialReferenceAdmin(RoleAdmin):
    list_display = (
        "name",
        "device_model",
        "device",
        "vessel",
        "axis",
        "trial_date",
        "status",
        "sigma_deg",
    )
    list_filter = ("axis", "status", "device_model")
    search_fields = ("name", "vessel", "reference_instrument")
    list_select_related = ("device_model", "device")
    inlines = [SeaTrialRawFileInline]
    exclude = ("curves",)
    readonly_fields = (
        "sigma_deg",
        "mean_deg",
        "summary",
        "analysis_version",
        "attempts",
        "started_at",
        "finished_at",
    )
