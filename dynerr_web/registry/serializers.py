"""API serializers of device types, models, batches and devices (input and output apart)."""

from __future__ import annotations

from rest_framework import serializers

from dynerr_web.core.filters import (
    ListFilter,
    bool_filter,
    choice_filter,
    id_filter,
    text_filter,
)
from dynerr_web.registry.models import (
    ControlRules,
    Customer,
    Device,
    DeviceModel,
    DeviceType,
    ProductionBatch,
    Quantity,
)

__all__ = [
    "BatchInput",
    "BatchListFilter",
    "BatchSerializer",
    "CustomerAssignInput",
    "CustomerDeviceSerializer",
    "CustomerInput",
    "CustomerListFilter",
    "CustomerSerializer",
    "CustomerUpdateInput",
    "DeviceInput",
    "DeviceListFilter",
    "DeviceModelInput",
    "DeviceModelListFilter",
    "DeviceModelSerializer",
    "DeviceSerializer",
    "DeviceTypeInput",
    "DeviceTypeSerializer",
    "DeviceUpdateInput",
]


class DeviceTypeSerializer(serializers.ModelSerializer):
    class Meta:
        model = DeviceType
        fields = ["id", "code", "name", "kind", "quantity", "unit"]


class DeviceTypeInput(serializers.Serializer):
    code = serializers.SlugField(max_length=50)
    name = serializers.CharField(max_length=120)
    kind = serializers.ChoiceField(choices=DeviceType.Kind.choices)
    quantity = serializers.ChoiceField(choices=Quantity.choices)
    unit = serializers.CharField(max_length=10, default="deg")


class DeviceModelSerializer(serializers.ModelSerializer):
    device_type_code = serializers.CharField(source="device_type.code", read_only=True)
    quantity = serializers.CharField(source="device_type.quantity", read_only=True)

    class Meta:
        model = DeviceModel
        fields = [
            "id",
            "device_type",
            "device_type_code",
            "quantity",
            "manufacturer",
            "name",
            "description",
            "resolution_deg",
            "control_rules",
        ]


class DeviceModelInput(serializers.Serializer):
    device_type = serializers.PrimaryKeyRelatedField(queryset=DeviceType.objects.all())
    manufacturer = serializers.CharField(max_length=120)
    name = serializers.CharField(max_length=120)
    description = serializers.CharField(required=False, allow_blank=True, default="")
    resolution_deg = serializers.FloatField(
        required=False, allow_null=True, default=None, min_value=0
    )
    control_rules = serializers.ChoiceField(
        choices=ControlRules.choices, required=False, default=ControlRules.WESTERN_ELECTRIC
    )


class BatchSerializer(serializers.ModelSerializer):
    device_model_name = serializers.CharField(source="device_model.__str__", read_only=True)

    class Meta:
        model = ProductionBatch
        fields = [
            "id",
            "code",
            "device_model",
            "device_model_name",
            "produced_on",
            "notes",
            "customer",
            "order_reference",
        ]


class BatchInput(serializers.Serializer):
    device_model = serializers.PrimaryKeyRelatedField(queryset=DeviceModel.objects.all())
    code = serializers.CharField(max_length=60)
    produced_on = serializers.DateField(required=False, allow_null=True, default=None)
    notes = serializers.CharField(required=False, allow_blank=True, default="")


class DeviceSerializer(serializers.ModelSerializer):
    device_model_name = serializers.CharField(source="device_model.__str__", read_only=True)
    kind = serializers.CharField(source="device_model.device_type.kind", read_only=True)
    quantity = serializers.CharField(source="device_model.device_type.quantity", read_only=True)
    batch_code = serializers.CharField(
        source="batch.code", read_only=True, default=None, allow_null=True
    )

    class Meta:
        model = Device
        fields = [
            "id",
            "serial",
            "device_model",
            "device_model_name",
            "kind",
            "quantity",
            "batch",
            "batch_code",
            "firmware",
            "received_on",
            "customer",
            "order_reference",
        ]


class DeviceInput(serializers.Serializer):
    device_model = serializers.PrimaryKeyRelatedField(queryset=DeviceModel.objects.all())
    serial = serializers.CharField(max_length=60)
    batch = serializers.SlugRelatedField(
        slug_field="code",
        queryset=ProductionBatch.objects.all(),
        required=False,
        allow_null=True,
        default=None,
    )
    firmware = serializers.CharField(max_length=60, required=False, allow_blank=True, default="")
    received_on = serializers.DateField(required=False, allow_null=True, default=None)


class DeviceUpdateInput(serializers.Serializer):
    batch = serializers.SlugRelatedField(
        slug_field="code", queryset=ProductionBatch.objects.all(), required=False, allow_null=True
    )
    firmware = serializers.CharField(max_length=60, required=False, allow_blank=True)
    received_on = serializers.DateField(required=False, allow_null=True)


class DeviceModelListFilter(ListFilter):
    """Query parameters of ``GET /api/v1/device-models/``."""

    device_type = id_filter("device type")
    kind = choice_filter(DeviceType.Kind, "kind of device")
    q = text_filter("name or manufacturer contains")


class BatchListFilter(ListFilter):
    """Query parameters of ``GET /api/v1/batches/``."""

    device_model = id_filter("device model")
    q = text_filter("batch code contains")


class DeviceListFilter(ListFilter):
    """Query parameters of ``GET /api/v1/devices/``."""

    device_model = id_filter("device model")
    batch = id_filter("production batch")
    device_type = id_filter("device type")
    serial = text_filter("serial number (exact)")
    q = text_filter("serial number contains")


class CustomerSerializer(serializers.ModelSerializer):
    n_devices = serializers.IntegerField(read_only=True, required=False)
    n_batches = serializers.IntegerField(read_only=True, required=False)

    class Meta:
        model = Customer
        fields = [
            "id",
            "name",
            "address",
            "contact_name",
            "contact_email",
            "contact_phone",
            "notes",
            "active",
            "created_at",
            "n_devices",
            "n_batches",
        ]


class CustomerInput(serializers.Serializer):
    name = serializers.CharField(max_length=200)
    address = serializers.CharField(required=False, allow_blank=True, default="")
    contact_name = serializers.CharField(
        max_length=120, required=False, allow_blank=True, default=""
    )
    contact_email = serializers.EmailField(required=False, allow_blank=True, default="")
    contact_phone = serializers.CharField(
        max_length=40, required=False, allow_blank=True, default=""
    )
    notes = serializers.CharField(required=False, allow_blank=True, default="")
    active = serializers.BooleanField(required=False, default=True)


class CustomerUpdateInput(CustomerInput):
    reason = serializers.CharField(max_length=500, required=False, allow_blank=True, default="")


class CustomerListFilter(ListFilter):
    q = text_filter("in the name or the contact person")
    active = bool_filter("active customers only (true) or inactive only (false)")


class CustomerAssignInput(serializers.Serializer):
    devices = serializers.PrimaryKeyRelatedField(
        many=True,
        queryset=Device.objects.all(),
        required=False,
        default=list,
        help_text="device ids",
    )
    batches = serializers.SlugRelatedField(
        many=True,
        slug_field="code",
        queryset=ProductionBatch.objects.all(),
        required=False,
        default=list,
        help_text="batch codes",
    )
    order_reference = serializers.CharField(
        max_length=80, required=False, allow_blank=True, default=""
    )


class CustomerDeviceSerializer(serializers.Serializer):
    device = DeviceSerializer(read_only=True)
    order_reference = serializers.CharField()
    certificates = serializers.SerializerMethodField()
    due = serializers.DateField(allow_null=True)
    overdue = serializers.BooleanField()

    def get_certificates(self, obj) -> list[dict]:
        return [
            {
                "number": c.number,
                "state": c.state,
                "issued_at": c.issued_at.isoformat() if c.issued_at else None,
            }
            for c in obj.certificates
        ]
