"""Input and output serializers of the statistics API (documented in the OpenAPI schema)."""

from __future__ import annotations

from django.contrib.auth import get_user_model
from rest_framework import serializers

from dynerr_web.lab.benches.models import Bench
from dynerr_web.lab.seastates.models import SeaStateProfile
from dynerr_web.registry.models import DeviceModel, ProductionBatch

from .filters import StatsFilter

__all__ = [
    "BatchBoxSerializer",
    "BatchDetailSerializer",
    "BatchRowSerializer",
    "BenchRowSerializer",
    "CapabilityParamsSerializer",
    "CapabilitySerializer",
    "ControlChartParamsSerializer",
    "ControlChartSerializer",
    "DeviceHistorySerializer",
    "FailureCategorySerializer",
    "GroupStatsSerializer",
    "HistogramParamsSerializer",
    "HistogramSerializer",
    "SeaTrialRowSerializer",
    "StatsFilterSerializer",
    "SummarySerializer",
]


class StatsFilterSerializer(serializers.Serializer):
    """Query parameters every statistics endpoint takes (all optional)."""

    device_model = serializers.PrimaryKeyRelatedField(
        queryset=DeviceModel.objects.all(), required=False, help_text="Device model id."
    )
    batch = serializers.PrimaryKeyRelatedField(
        queryset=ProductionBatch.objects.all(), required=False, help_text="Production batch id."
    )
    profile = serializers.PrimaryKeyRelatedField(
        queryset=SeaStateProfile.objects.all(), required=False, help_text="Sea-state profile id."
    )
    bench = serializers.PrimaryKeyRelatedField(
        queryset=Bench.objects.all(), required=False, help_text="Bench id."
    )
    operator = serializers.PrimaryKeyRelatedField(
        queryset=get_user_model().objects.all(), required=False, help_text="Operator (user) id."
    )
    date_from = serializers.DateField(
        required=False, help_text="First test day (inclusive), YYYY-MM-DD."
    )
    date_to = serializers.DateField(
        required=False, help_text="Last test day (inclusive), YYYY-MM-DD."
    )

    def validate(self, attrs):
        lo, hi = attrs.get("date_from"), attrs.get("date_to")
        if lo and hi and hi < lo:
            raise serializers.ValidationError(
                {"date_to": "The end date is before the start date."}, code="empty_date_range"
            )
        return attrs

    def to_filter(self) -> StatsFilter:
        d = self.validated_data
        return StatsFilter(
            **{
                k: d[k].pk
                for k in ("device_model", "batch", "profile", "bench", "operator")
                if d.get(k) is not None
            },
            date_from=d.get("date_from"),
            date_to=d.get("date_to"),
        )


class HistogramParamsSerializer(StatsFilterSerializer):
    bins = serializers.IntegerField(
        required=False, default=30, min_value=5, max_value=200, help_text="About how many bins."
    )


class ControlChartParamsSerializer(StatsFilterSerializer):
    points = serializers.IntegerField(
        required=False,
        default=500,
        min_value=1,
        max_value=5000,
        help_text="How many of the last points to return.",
    )


class CapabilityParamsSerializer(StatsFilterSerializer):
    confidence = serializers.FloatField(
        required=False,
        default=0.95,
        min_value=0.5,
        max_value=0.999,
        help_text="Confidence of the interval.",
    )


class _Group(serializers.Serializer):
    device_model_id = serializers.IntegerField()
    device_model = serializers.CharField()
    profile_id = serializers.IntegerField(allow_null=True)
    profile = serializers.CharField()


class GroupStatsSerializer(_Group):
    n = serializers.IntegerField(help_text="Tested devices.")
    passed = serializers.IntegerField()
    failed = serializers.IntegerField()
    no_tolerance = serializers.IntegerField()
    pass_rate = serializers.FloatField(allow_null=True, help_text="passed / (passed + failed).")
    mean_sigma = serializers.FloatField(allow_null=True, help_text="Mean device σ, °.")
    sd_sigma = serializers.FloatField(allow_null=True, help_text="Sample SD of device σ, °.")
    min_sigma = serializers.FloatField(allow_null=True)
    max_sigma = serializers.FloatField(allow_null=True)
    sigma_limit = serializers.FloatField(allow_null=True, help_text="Limit on σ, ° (limit/k).")
    mean_limit = serializers.FloatField(allow_null=True, help_text="Limit on |mean|, °.")


class _RunCountsSerializer(serializers.Serializer):
    total = serializers.IntegerField()
    counting = serializers.IntegerField()
    excluded = serializers.IntegerField(
        help_text="Done spectral runs not counted: bench out of calibration or motion invalid."
    )
    in_progress = serializers.IntegerField()
    failed_analysis = serializers.IntegerField()


class SummarySerializer(serializers.Serializer):
    devices = serializers.IntegerField()
    tested = serializers.IntegerField()
    passed = serializers.IntegerField()
    failed = serializers.IntegerField()
    no_tolerance = serializers.IntegerField()
    pending = serializers.IntegerField()
    pass_rate = serializers.FloatField(allow_null=True)
    runs = _RunCountsSerializer()
    groups = GroupStatsSerializer(many=True)


class CapabilitySerializer(_Group):
    n = serializers.IntegerField(help_text="Devices behind the figure.")
    mean_sigma = serializers.FloatField(allow_null=True)
    sd_sigma = serializers.FloatField(allow_null=True)
    sigma_limit = serializers.FloatField(allow_null=True)
    cpk = serializers.FloatField(allow_null=True, help_text="(limit − mean σ) / (3·s).")
    cpk_low = serializers.FloatField(allow_null=True, help_text="Bissell lower bound.")
    cpk_high = serializers.FloatField(allow_null=True, help_text="Bissell upper bound.")
    confidence = serializers.FloatField()


class HistogramSerializer(serializers.Serializer):
    group = GroupStatsSerializer(allow_null=True)
    width = serializers.FloatField(allow_null=True, help_text="Bin width, °.")
    edges = serializers.ListField(child=serializers.FloatField(), help_text="Bin edges, °.")
    counts = serializers.ListField(child=serializers.IntegerField())
    passed = serializers.ListField(child=serializers.IntegerField())
    failed = serializers.ListField(child=serializers.IntegerField())
    n = serializers.IntegerField()


class _ControlPointSerializer(serializers.Serializer):
    seq = serializers.IntegerField(help_text="Position in test order (1 = first).")
    run_id = serializers.IntegerField()
    device_id = serializers.IntegerField()
    serial = serializers.CharField()
    batch = serializers.CharField()
    tested_at = serializers.DateTimeField()
    sigma = serializers.FloatField()
    moving_range = serializers.FloatField(allow_null=True)
    beyond_x = serializers.BooleanField()
    beyond_mr = serializers.BooleanField()
    rules = serializers.ListField(
        child=serializers.CharField(), help_text="Run rules whose signal this point is part of."
    )


class _ControlSignalSerializer(serializers.Serializer):
    rule = serializers.CharField(help_text="WE1–WE4 (Western Electric) or N1–N8 (Nelson).")
    text = serializers.CharField(help_text="The rule in English.")
    first_seq = serializers.IntegerField()
    last_seq = serializers.IntegerField()
    seqs = serializers.ListField(
        child=serializers.IntegerField(), help_text="Points making the pattern (test order)."
    )
    run_ids = serializers.ListField(child=serializers.IntegerField())


class ControlChartSerializer(serializers.Serializer):
    group = GroupStatsSerializer(allow_null=True)
    n = serializers.IntegerField(help_text="Points the limits rest on.")
    xbar = serializers.FloatField(allow_null=True)
    mr_bar = serializers.FloatField(allow_null=True)
    ucl_x = serializers.FloatField(allow_null=True, help_text="X̄ + 2.66·MR̄.")
    lcl_x = serializers.FloatField(allow_null=True, help_text="X̄ − 2.66·MR̄.")
    ucl_mr = serializers.FloatField(allow_null=True, help_text="3.267·MR̄.")
    beyond_x = serializers.IntegerField(help_text="Points beyond the X limits (all points).")
    beyond_mr = serializers.IntegerField(help_text="Moving ranges beyond UCL (all points).")
    points = _ControlPointSerializer(many=True)
    rule_set = serializers.CharField(help_text="western_electric, nelson or none (per model).")
    sigma = serializers.FloatField(allow_null=True, help_text="σ̂ = MR̄ / 1.128.")
    ucl_warning = serializers.FloatField(allow_null=True, help_text="X̄ + 2σ̂.")
    lcl_warning = serializers.FloatField(allow_null=True, help_text="X̄ − 2σ̂.")
    signals = _ControlSignalSerializer(
        many=True, help_text="Run-rule signals on the returned points."
    )


class BatchBoxSerializer(serializers.Serializer):
    batch_id = serializers.IntegerField()
    batch = serializers.CharField()
    n = serializers.IntegerField()
    minimum = serializers.FloatField()
    lower_whisker = serializers.FloatField()
    q1 = serializers.FloatField()
    median = serializers.FloatField()
    q3 = serializers.FloatField()
    upper_whisker = serializers.FloatField()
    maximum = serializers.FloatField()
    mean = serializers.FloatField()


class BatchRowSerializer(serializers.Serializer):
    batch_id = serializers.IntegerField()
    batch = serializers.CharField()
    device_model = serializers.CharField()
    produced_on = serializers.DateField(allow_null=True)
    devices = serializers.IntegerField()
    tested = serializers.IntegerField()
    passed = serializers.IntegerField()
    failed = serializers.IntegerField()
    no_tolerance = serializers.IntegerField()
    pending = serializers.IntegerField()
    pass_rate = serializers.FloatField(allow_null=True)
    mean_sigma = serializers.FloatField(allow_null=True)
    sd_sigma = serializers.FloatField(allow_null=True)
    max_sigma = serializers.FloatField(allow_null=True)


class BenchRowSerializer(_Group):
    bench_id = serializers.IntegerField()
    bench = serializers.CharField()
    runs = serializers.IntegerField()
    mean_sigma = serializers.FloatField(allow_null=True)
    sd_sigma = serializers.FloatField(allow_null=True)
    passed = serializers.IntegerField()
    failed = serializers.IntegerField()
    pass_rate = serializers.FloatField(allow_null=True)
    delta_pct = serializers.FloatField(
        allow_null=True, help_text="Mean σ against all benches' mean, %."
    )
    sea_sigma = serializers.FloatField(allow_null=True)


class SeaTrialRowSerializer(_Group):
    bench_n = serializers.IntegerField()
    bench_sigma = serializers.FloatField(allow_null=True)
    sea_n = serializers.IntegerField()
    sea_sigma = serializers.FloatField(allow_null=True)
    ratio = serializers.FloatField(allow_null=True, help_text="bench σ / sea-trial σ.")


class FailureCategorySerializer(serializers.Serializer):
    key = serializers.CharField(help_text="drift, noise, motion, mean or unclassified.")
    # a field named like Field.label: the metaclass moves it into _declared_fields, which the
    # stubs do not model (a Serializer is a Field)
    label = serializers.CharField()  # type: ignore[assignment]
    n = serializers.IntegerField()
    share = serializers.FloatField()
    mean_sigma = serializers.FloatField(allow_null=True)
    example_run_id = serializers.IntegerField()
    example_serial = serializers.CharField()
    example_sigma = serializers.FloatField()
    example_findings = serializers.ListField(child=serializers.CharField())


class _BatchInfoSerializer(serializers.Serializer):
    id = serializers.IntegerField()
    code = serializers.CharField()
    device_model = serializers.CharField()
    produced_on = serializers.DateField(allow_null=True)


class _BatchDeviceSerializer(serializers.Serializer):
    device_id = serializers.IntegerField()
    serial = serializers.CharField()
    runs = serializers.IntegerField()
    run_id = serializers.IntegerField(allow_null=True, help_text="Deciding run.")
    tested_at = serializers.DateTimeField(allow_null=True)
    bench = serializers.CharField()
    operator = serializers.CharField()
    profile = serializers.CharField()
    sigma = serializers.FloatField(allow_null=True)
    mean = serializers.FloatField(allow_null=True)
    sigma_limit = serializers.FloatField(allow_null=True)
    verdict = serializers.CharField(
        allow_null=True, help_text="pass, fail, no_tolerance or null (pending)."
    )
    verdict_source = serializers.CharField(allow_null=True, help_text="certificate or tolerance.")
    certificate_id = serializers.IntegerField(allow_null=True)
    certificate_number = serializers.CharField()
    certificate_verdict = serializers.CharField()


class BatchDetailSerializer(serializers.Serializer):
    batch = _BatchInfoSerializer()
    summary = SummarySerializer()
    devices = _BatchDeviceSerializer(many=True)


class _DeviceInfoSerializer(serializers.Serializer):
    id = serializers.IntegerField()
    serial = serializers.CharField()
    device_model = serializers.CharField()
    batch_id = serializers.IntegerField(allow_null=True)


class _DeviceRunSerializer(serializers.Serializer):
    run_id = serializers.IntegerField()
    tested_at = serializers.DateTimeField()
    bench = serializers.CharField()
    operator = serializers.CharField()
    profile = serializers.CharField()
    method = serializers.CharField()
    status = serializers.CharField()
    sigma = serializers.FloatField(allow_null=True)
    mean = serializers.FloatField(allow_null=True)
    motion_valid = serializers.BooleanField(allow_null=True)
    bench_in_calibration = serializers.BooleanField(allow_null=True)
    counts = serializers.BooleanField()
    deciding = serializers.BooleanField()
    sigma_limit = serializers.FloatField(allow_null=True)
    verdict = serializers.CharField(allow_null=True)


class _DeviceCertificateSerializer(serializers.Serializer):
    certificate_id = serializers.IntegerField()
    number = serializers.CharField()
    state = serializers.CharField()
    verdict = serializers.CharField()
    run_id = serializers.IntegerField()
    tolerance = serializers.CharField()
    issued_at = serializers.DateTimeField(allow_null=True)
    revoked_at = serializers.DateTimeField(allow_null=True)


class DeviceHistorySerializer(serializers.Serializer):
    device = _DeviceInfoSerializer()
    verdict = serializers.CharField(allow_null=True)
    runs = _DeviceRunSerializer(many=True)
    certificates = _DeviceCertificateSerializer(many=True)
