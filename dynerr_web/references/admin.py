from django.contrib import admin

from dynerr_web.core.admin import RoleAdmin

from .models import SeaTrialReference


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
    filter_horizontal = ("raw_files",)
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
