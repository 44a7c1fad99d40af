from django.contrib import admin

from dynerr_web.core.admin import ReadOnlyTabularInline, RoleAdmin

from .models import SeaTrialRawFile, SeaTrialReference


class SeaTrialRawFileInline(ReadOnlyTabularInline):
    model = SeaTrialRawFile
    fields = ("raw_file", "original_name", "role", "uploaded_at", "uploaded_by")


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
