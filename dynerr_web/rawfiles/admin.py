from django.contrib import admin

from dynerr_web.core.admin import ReadOnlyAdmin

from .models import RawFile


@admin.register(RawFile)
class RawFileAdmin(ReadOnlyAdmin):
    list_display = ("original_name", "role", "size", "sha256", "uploaded_by", "uploaded_at")
    list_filter = ("role",)
    search_fields = ("original_name", "sha256")
    list_select_related = ("uploaded_by",)
