"""API serializers of motion benches."""

from __future__ import annotations

from django.utils import timezone
from drf_spectacular.utils import extend_schema_field
from rest_framework import serializers

from dynerr_web.core.filters import ListFilter, bool_filter, choice_filter

from .models import Axis, Bench

__all__ = ["BenchInput", "BenchListFilter", "BenchSerializer", "BenchUpdateInput"]


class BenchSerializer(serializers.ModelSerializer):
    in_calibration = serializers.SerializerMethodField()

    class Meta:
        model = Bench
        fields = [
            "id",
            "code",
            "name",
            "axis",
            "max_angle_deg",
            "max_rate_dps",
            "max_accel_dps2",
            "f_min_hz",
            "f_max_hz",
            "reference_sensor",
            "calibration_certificate",
            "calibrated_on",
            "calibration_due",
            "ref_uncertainty_deg",
            "ref_uncertainty_k",
            "ref_scale_error",
            "timing_uncertainty_s",
            "in_calibration",
        ]

    @extend_schema_field(serializers.BooleanField())
    def get_in_calibration(self, obj: Bench) -> bool:
        """Whether today lies within the calibration interval."""
        return obj.in_calibration(timezone.localdate())


class BenchInput(serializers.Serializer):
    code = serializers.SlugField(max_length=50)
    name = serializers.CharField(max_length=120)
    axis = serializers.ChoiceField(choices=Axis.choices)
    max_angle_deg = serializers.FloatField()
    max_rate_dps = serializers.FloatField()
    max_accel_dps2 = serializers.FloatField()
    f_min_hz = serializers.FloatField()
    f_max_hz = serializers.FloatField()
    reference_sensor = serializers.CharField(max_length=200)
    calibration_certificate = serializers.CharField(
        max_length=100, required=False, allow_blank=True, default=""
    )
    calibrated_on = serializers.DateField(required=False, allow_null=True, default=None)
    calibration_due = serializers.DateField()
    ref_uncertainty_deg = serializers.FloatField(
        required=False, allow_null=True, default=None, min_value=0
    )
    ref_uncertainty_k = serializers.FloatField(required=False, default=2.0, min_value=0.1)
    ref_scale_error = serializers.FloatField(
        required=False, allow_null=True, default=None, min_value=0
    )
    timing_uncertainty_s = serializers.FloatField(
        required=False, allow_null=True, default=None, min_value=0
    )


class BenchUpdateInput(serializers.Serializer):
    name = serializers.CharField(max_length=120, required=False)
    max_angle_deg = serializers.FloatField(required=False)
    max_rate_dps = serializers.FloatField(required=False)
    max_accel_dps2 = serializers.FloatField(required=False)
    f_min_hz = serializers.FloatField(required=False)
    f_max_hz = serializers.FloatField(required=False)
    reference_sensor = serializers.CharField(max_length=200, required=False)
    calibration_certificate = serializers.CharField(
        max_length=100, required=False, allow_blank=True
    )
    calibrated_on = serializers.DateField(required=False, allow_null=True)
    calibration_due = serializers.DateField(required=False)
    ref_uncertainty_deg = serializers.FloatField(required=False, allow_null=True, min_value=0)
    ref_uncertainty_k = serializers.FloatField(required=False, min_value=0.1)
    ref_scale_error = serializers.FloatField(required=False, allow_null=True, min_value=0)
    timing_uncertainty_s = serializers.FloatField(required=False, allow_null=True, min_value=0)
    reason = serializers.CharField(required=False, allow_blank=True, write_only=True)


class BenchListFilter(ListFilter):
    """Query parameters of ``GET /api/v1/benches/``."""

    axis = choice_filter(Axis, "motion axis")
    in_calibration = bool_filter("in calibration today (true) or not (false)")
