from django.contrib import admin

from dynerr_web.core.admin import RoleAdmin

from .models import PROFILE_FROZEN_FIELDS, BenchProgram, SeaStateProfile


@admin.register(SeaStateProfile)
class SeaStateProfileAdmin(RoleAdmin):
    list_display = (
        "name",
        "family",
        "version",
        "axis",
        "source",
        "sigma_deg",
        "band_lo_hz",
        "band_hi_hz",
        "created_at",
    )
    list_filter = ("axis", "source")
    search_fields = ("name", "family", "vessel")
    list_select_related = ("created_by",)

    def get_readonly_fields(self, request, obj=None):
        # The model refuses to change the spectrum of a profile in use; say so up front.
        if obj is not None and obj.is_in_use():
            return (
                *PROFILE_FROZEN_FIELDS,
                "family",
                "version",
                "band_lo_hz",
                "band_hi_hz",
                "sigma_deg",
                "peak_hz",
                "supersedes",
            )
        return ()


@admin.register(BenchProgram)
class BenchProgramAdmin(RoleAdmin):
    list_display = (
        "code",
        "profile",
        "bench",
        "seed",
        "duration_s",
        "n_components",
        "scale",
        "sigma_deg",
        "created_at",
    )
    list_filter = ("bench",)
    search_fields = ("code",)
    list_select_related = ("profile", "bench")
    readonly_fields = ("program", "limits")
