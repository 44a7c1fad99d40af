from django.contrib import admin

from dynerr_web.core.admin import ReadOnlyAdmin, ReadOnlyTabularInline, RoleAdmin

from .models import TypeTestPlan, TypeTestPlanItem, TypeTestRawFile, TypeTestRecord, TypeTestResult


class TypeTestPlanItemInline(admin.TabularInline):
    model = TypeTestPlanItem
    extra = 0
    fields = ("position", "test", "preset", "rule", "limit_overrides", "lab_clause", "params")


@admin.register(TypeTestPlan)
class TypeTestPlanAdmin(RoleAdmin):
    list_display = ("name", "device_model", "created_at")
    list_select_related = ("device_model",)
    inlines = [TypeTestPlanItemInline]


@admin.register(TypeTestPlanItem)
class TypeTestPlanItemAdmin(RoleAdmin):
    list_display = ("plan", "position", "test", "preset", "rule")
    list_filter = ("test",)
    list_select_related = ("plan",)


@admin.register(TypeTestRecord)
class TypeTestRecordAdmin(RoleAdmin):
    list_display = ("device", "plan", "created_at")
    list_select_related = ("device__device_model", "plan")


class TypeTestRawFileInline(ReadOnlyTabularInline):
    model = TypeTestRawFile
    fields = ("raw_file", "original_name", "role", "uploaded_at", "uploaded_by")


@admin.register(TypeTestResult)
class TypeTestResultAdmin(ReadOnlyAdmin):
    """Written by the upload service only: the record it judged and its verdict stay."""

    list_display = ("record", "item", "state", "verdict", "created_at")
    list_filter = ("state", "verdict")
    list_select_related = ("record__device", "item")
    inlines = [TypeTestRawFileInline]


@admin.register(TypeTestRawFile)
class TypeTestRawFileAdmin(ReadOnlyAdmin):
    list_display = ("result", "original_name", "role", "raw_file", "uploaded_at")
    list_select_related = ("result", "raw_file")
