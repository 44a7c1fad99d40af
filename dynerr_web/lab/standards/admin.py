"""Read-only admin of reference standards (writes go through the services and pages)."""

from django.contrib import admin

from .models import ReferenceStandard, ReminderSent, StandardCalibration


class _ReadOnly(admin.ModelAdmin):
    def has_add_permission(self, request):
        return False

    def has_change_permission(self, request, obj=None):
        return False

    def has_delete_permission(self, request, obj=None):
        return False


for _model in (ReferenceStandard, StandardCalibration, ReminderSent):
    admin.site.register(_model, _ReadOnly)
