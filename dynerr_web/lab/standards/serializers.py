"""API serializers of reference standards and their calibration certificates."""

from __future__ import annotations

from django.urls import reverse
from drf_spectacular.utils import extend_schema_field
from rest_framework import serializers

from .models import ReferenceStandard, StandardCalibration

__all__ = [
    "DccImportInput",
    "DccImportRefusal",
    "DccResultSerializer",
    "ReferenceStandardDetailSerializer",
    "ReferenceStandardSerializer",
    "StandardCalibrationSerializer",
]


class StandardCalibrationSerializer(serializers.ModelSerializer):
    """One calibration certificate; ``file_sha256`` is the SHA-256 of the certificate's file
    (a DCC imported, or a scan) as it was uploaded, ``file_url`` its download (the bytes are
    checked against the hash before they are served)."""

    standard_code = serializers.CharField(source="standard.code", read_only=True)
    recorded_by = serializers.SerializerMethodField()
    file_url = serializers.SerializerMethodField()

    class Meta:
        model = StandardCalibration
        fields = [
            "id",
            "standard",
            "standard_code",
            "certificate_number",
            "issuer",
            "calibrated_on",
            "due_on",
            "value_deg",
            "value_quantity",
            "uncertainty_deg",
            "uncertainty_k",
            "file_name",
            "file_size",
            "file_sha256",
            "file_url",
            "recorded_by",
            "recorded_at",
        ]
        read_only_fields = fields

    @extend_schema_field(serializers.CharField(allow_null=True))
    def get_recorded_by(self, obj: StandardCalibration) -> str | None:
        return obj.recorded_by.get_username() if obj.recorded_by is not None else None

    @extend_schema_field(serializers.CharField(allow_null=True))
    def get_file_url(self, obj: StandardCalibration) -> str | None:
        """The API download of the file, None when the calibration keeps none."""
        if not obj.file_sha256:
            return None
        return reverse("api-calibration-file", args=[obj.pk])


class ReferenceStandardSerializer(serializers.ModelSerializer):
    """A reference standard with the bench it serves and its latest-due calibration."""

    bench_code = serializers.CharField(source="bench.code", read_only=True, allow_null=True)
    current_calibration = serializers.SerializerMethodField()

    class Meta:
        model = ReferenceStandard
        fields = [
            "id",
            "code",
            "name",
            "manufacturer",
            "model_name",
            "serial",
            "kind",
            "bench",
            "bench_code",
            "active",
            "out_of_tolerance_since",
            "current_calibration",
        ]
        read_only_fields = fields

    @extend_schema_field(StandardCalibrationSerializer(allow_null=True))
    def get_current_calibration(self, obj: ReferenceStandard) -> dict | None:
        cal = self.context.get("current", {}).get(obj.pk)
        if cal is None and "current" not in self.context:
            cal = obj.calibrations.order_by("-due_on", "-pk").first()
        return StandardCalibrationSerializer(cal).data if cal is not None else None


class ReferenceStandardDetailSerializer(ReferenceStandardSerializer):
    """A reference standard with every calibration certificate, the latest due first."""

    calibrations = StandardCalibrationSerializer(many=True, read_only=True)

    class Meta(ReferenceStandardSerializer.Meta):
        fields = [*ReferenceStandardSerializer.Meta.fields, "calibrations"]
        read_only_fields = fields


class DccImportInput(serializers.Serializer):
    """The multipart body of a DCC import."""

    file = serializers.FileField(help_text="The calibration DCC (PTB DCC 3.3.0, XML).")
    result = serializers.CharField(
        required=False,
        allow_blank=True,
        default="",
        max_length=40,
        help_text=(
            "The key of the result to take (e.g. q2.3) when the DCC states several angle "
            "results with an uncertainty; a refusal dcc_ambiguous lists them in results."
        ),
    )


class DccResultSerializer(serializers.Serializer):
    """One angle result of a DCC, as a dcc_ambiguous refusal lists them."""

    key = serializers.CharField()
    label = serializers.CharField()  # type: ignore[assignment]  # a field, not Field.label
    result = serializers.CharField()
    quantity = serializers.CharField()
    ref_type = serializers.CharField()
    quantity_kind = serializers.CharField()
    element = serializers.CharField()
    line = serializers.IntegerField(allow_null=True)
    value = serializers.CharField()
    unit = serializers.CharField()
    value_deg = serializers.FloatField()
    uncertainty = serializers.CharField()
    uncertainty_deg = serializers.FloatField(allow_null=True)
    uncertainty_k = serializers.FloatField(allow_null=True)
    coverage_probability = serializers.FloatField(allow_null=True)
    reference = serializers.CharField()


class DccImportRefusal(serializers.Serializer):
    """A refused import (400): the messages per field (``non_field_errors`` for the file's
    own refusals), ``errors`` with each message's code (``dcc_invalid``, ``dcc_ambiguous``,
    …), and for ``dcc_ambiguous`` the ``results`` to choose from."""

    errors = serializers.DictField(  # type: ignore[assignment]  # a field, not .errors
        child=serializers.ListField(child=serializers.DictField())
    )
    results = DccResultSerializer(many=True, required=False)
