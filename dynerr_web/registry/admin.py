from django.contrib import admin

from dynerr_web.core.admin import RoleAdmin

from .models import Customer, Device, DeviceModel, DeviceType, ProductionBatch


@admin.register(DeviceType)
class DeviceTypeAdmin(RoleAdmin):
    list_display = ("code", "name", "kind", "quantity", "unit")
    list_filter = ("kind", "quantity")
    search_fields = ("code", "name")


@admin.register(DeviceModel)
class DeviceModelAdmin(RoleAdmin):
    list_display = ("manufacturer", "name", "device_type", "resolution_deg")
    list_filter = ("device_type",)
    search_fields = ("manufacturer", "name")
    list_select_related = ("device_type",)


@admin.register(ProductionBatch)
class ProductionBatchAdmin(RoleAdmin):
    list_display = ("code", "device_model", "produced_on")
    list_filter = ("device_model",)
    search_fields = ("code",)
    list_select_related = ("device_model",)


@admin.register(Device)
class DeviceAdmin(RoleAdmin):
    list_display = ("serial", "device_model", "batch", "firmware", "received_on")
    list_filter = ("device_model", "batch")
    search_fields = ("serial",)
    list_select_related = ("device_model", "batch")


@admin.register(Customer)
class CustomerAdmin(RoleAdmin):
    list_display = ("name", "contact_name", "contact_email", "active")
    list_filter = ("active",)
    search_fields = ("name", "contact_name")
