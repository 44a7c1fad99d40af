from django.contrib import admin

from dynerr_web.core.admin import RoleAdmin

from .models import Bench


@admin.register(Bench)
class BenchAdmin(RoleAdmin):
    list_display = (
        "code",
        "name",
        "axis",
        "max_angle_deg",
        "max_rate_dps",
        "f_min_hz",
        "f_max_hz",
        "calibration_due",
        "ref_uncertainty_deg",
        "ref_scale_error",
        "timing_uncertainty_s",
    )
    list_filter = ("axis",)
    search_fields = ("code", "name", "reference_sensor")
    readonly_fields = ("code", "axis")

    def get_readonly_fields(self, request, obj=None):
        # Programs and runs rely on a bench's code and axis; they are set once.
        return self.readonly_fields if obj is not None else ()
