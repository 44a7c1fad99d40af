"""API serializers of bench runs, their results and raw files, and deterministic series."""

from __future__ import annotations

from typing import cast

from django.urls import reverse
from drf_spectacular.utils import extend_schema_field
from rest_framework import serializers

from dynerr_web.core.api import OptionalBooleanField
from dynerr_web.core.filters import (
    ListFilter,
    bool_filter,
    choice_filter,
    date_filter,
    id_filter,
    text_filter,
)
from dynerr_web.rawfiles.models import RawFile

from .models import AnalysisResult, BenchRun, DeterministicSeries, HarmonicRun, Method, Status
from .services import ESTIMATORS, run_options
from .summary import ResultSummary, thaw

__all__ = [
    "BenchRunCreateInput",
    "BenchRunListFilter",
    "BenchRunSerializer",
    "CurvesSerializer",
    "DeterministicSeriesCreateInput",
    "DeterministicSeriesListFilter",
    "DeterministicSeriesSerializer",
    "RawFileLinkSerializer",
    "RawFileSerializer",
    "ResultSerializer",
]


class RawFileSerializer(serializers.ModelSerializer):
    download_url = serializers.SerializerMethodField()

    class Meta:
        model = RawFile
        fields = [
            "id",
            "role",
            "original_name",
            "size",
            "sha256",
            "uploaded_at",
            "summary",
            "download_url",
        ]

    @extend_schema_field(serializers.CharField())
    def get_download_url(self, obj: RawFile) -> str:
        return reverse("api-raw-file-download", args=[obj.pk])


class RawFileLinkSerializer(serializers.Serializer):
    """A run's (or a sea trial's) file as that owner names it: the fields of
    :class:`RawFileSerializer`, with the name, role and upload time of the owner's link (the
    same bytes may be another run's file under another name) and a download that names it so.
    """

    id = serializers.IntegerField(source="raw_file_id", read_only=True)
    role = serializers.CharField(source="file_role", read_only=True)
    original_name = serializers.CharField(source="name", read_only=True)
    size = serializers.IntegerField(read_only=True)
    sha256 = serializers.CharField(read_only=True)
    uploaded_at = serializers.DateTimeField(read_only=True)
    summary = serializers.JSONField(read_only=True)
    download_url = serializers.SerializerMethodField()

    #: the query parameter of the download naming the owner (``run`` or ``trial``)
    owner_param = "run"
    owner_attr = "run_id"

    @extend_schema_field(serializers.CharField())
    def get_download_url(self, obj) -> str:
        url = reverse("api-raw-file-download", args=[obj.raw_file_id])
        return f"{url}?{self.owner_param}={getattr(obj, self.owner_attr)}"


def _summary(result: AnalysisResult) -> ResultSummary:
    """The typed summary of ``result``, read once per serialisation of the row."""
    cached = getattr(result, "_typed_summary", None)
    if cached is None or cached[0] is not result.summary:
        cached = (result.summary, ResultSummary.of(result))
        result._typed_summary = cached  # type: ignore[attr-defined]
    return cached[1]


class ResultSerializer(serializers.ModelSerializer):
    """The numbers of a result (formulas 1 and 2 of Gryazin & Belova 2025); curves apart."""

    sigma_ci95_deg = serializers.SerializerMethodField()
    bands = serializers.SerializerMethodField()
    band = serializers.SerializerMethodField()
    findings = serializers.SerializerMethodField()
    dof_sigma = serializers.SerializerMethodField()
    method = serializers.SerializerMethodField()
    latency = serializers.SerializerMethodField()
    prediction = serializers.SerializerMethodField()
    budget = serializers.SerializerMethodField()
    budget_reason = serializers.SerializerMethodField()

    class Meta:
        model = AnalysisResult
        fields = [
            "sigma_deg",
            "mean_deg",
            "rms_deg",
            "sigma_time_deg",
            "sigma_ci95_deg",
            "dof",
            "dof_sigma",
            "n",
            "fs_hz",
            "duration_s",
            "method",
            "bands",
            "band",
            "findings",
            "latency",
            "prediction",
            "budget",
            "budget_reason",
            "motion_check",
            "analysis_version",
            "params",
            "content_sha256",
            "created_at",
        ]

    @extend_schema_field(serializers.ListField(child=serializers.FloatField()))
    def get_sigma_ci95_deg(self, obj) -> list[float]:
        return [obj.sigma_ci_low_deg, obj.sigma_ci_high_deg]

    @extend_schema_field(serializers.DictField())
    def get_bands(self, obj) -> dict:
        s = _summary(obj)
        return thaw(s.bands) if s.stated("bands") else {}

    @extend_schema_field(serializers.DictField(allow_null=True))
    def get_band(self, obj):
        return thaw(_summary(obj).band)

    @extend_schema_field(serializers.ListField(child=serializers.CharField()))
    def get_findings(self, obj) -> list[str]:
        s = _summary(obj)
        return list(s.findings or ()) if s.stated("findings") else []

    @extend_schema_field(serializers.FloatField(allow_null=True))
    def get_dof_sigma(self, obj):
        return _summary(obj).dof_sigma

    @extend_schema_field(serializers.CharField())
    def get_method(self, obj) -> str:
        s = _summary(obj)
        return cast("str", s.method) if s.stated("method") else ""

    @extend_schema_field(serializers.DictField(allow_null=True))
    def get_latency(self, obj):
        return thaw(_summary(obj).latency)

    @extend_schema_field(serializers.DictField(allow_null=True))
    def get_prediction(self, obj):
        return thaw(_summary(obj).prediction)

    @extend_schema_field(serializers.DictField(allow_null=True))
    def get_budget(self, obj):
        """The GUM uncertainty budget of σ (``analysis.uncertainty``), or None."""
        return thaw(_summary(obj).budget)

    @extend_schema_field(serializers.DictField(allow_null=True))
    def get_budget_reason(self, obj):
        """Why there is no budget (``{"code", "text", …}``), or None."""
        return thaw(_summary(obj).budget_reason)


class SharedLogSerializer(serializers.Serializer):
    """The other runs with the same device log (same SHA-256): ``same_device_runs`` are
    re-uploads; ``other_device_runs`` block certification unless ``justified``."""

    raw_file = serializers.IntegerField()
    sha256 = serializers.CharField()
    same_device_runs = serializers.ListField(child=serializers.IntegerField())
    other_device_runs = serializers.ListField(child=serializers.IntegerField())
    justified = serializers.BooleanField()
    blocks_certification = serializers.BooleanField()


class BenchRunSerializer(serializers.ModelSerializer):
    device_serial = serializers.CharField(source="device.serial", read_only=True)
    device_model = serializers.CharField(source="device.device_model.__str__", read_only=True)
    bench_code = serializers.CharField(source="bench.code", read_only=True)
    program_code = serializers.CharField(
        source="program.code", read_only=True, default=None, allow_null=True
    )
    operator = serializers.CharField(source="operator.username", read_only=True)
    raw_files = RawFileLinkSerializer(source="file_links", many=True, read_only=True)
    result = serializers.SerializerMethodField()
    curves_url = serializers.SerializerMethodField()
    stalled = serializers.SerializerMethodField()
    shared_log = serializers.SerializerMethodField()
    environment = serializers.SerializerMethodField()

    class Meta:
        model = BenchRun
        fields = [
            "id",
            "status",
            "error",
            "device",
            "device_serial",
            "device_model",
            "bench",
            "bench_code",
            "program",
            "program_code",
            "profile",
            "method",
            "heading",
            "operator",
            "tested_at",
            "params",
            "attempts",
            "queued_at",
            "started_at",
            "heartbeat_at",
            "finished_at",
            "stalled",
            "bench_in_calibration",
            "motion_valid",
            "sigma_deg",
            "mean_deg",
            "raw_files",
            "shared_log",
            "result",
            "curves_url",
            "ambient_temperature_c",
            "relative_humidity_pct",
            "supply_voltage_v",
            "environment",
        ]

    @extend_schema_field(
        serializers.DictField(
            help_text="{ok, limited, items: [{name, label, unit, value, low, high, status}]}: the "
            "conditions against the device model's limits; status ok | out | missing | "
            "recorded | not_recorded"
        )
    )
    def get_environment(self, obj: BenchRun) -> dict:
        from .environment import environment_check

        return environment_check(obj).to_dict()

    @extend_schema_field(serializers.ChoiceField(choices=["", "worker_lost", "not_picked_up"]))
    def get_stalled(self, obj: BenchRun) -> str:
        return obj.stalled

    @extend_schema_field(SharedLogSerializer(allow_null=True))
    def get_shared_log(self, obj: BenchRun):
        from .selectors import shared_log

        shared = shared_log(run=obj)
        if shared is None:
            return None
        return {
            "raw_file": shared.raw_file.pk,
            "sha256": shared.raw_file.sha256,
            "same_device_runs": [r.pk for r in shared.same_device],
            "other_device_runs": shared.other_device_ids,
            "justified": shared.justification is not None,
            "blocks_certification": shared.blocks_certification,
        }

    @extend_schema_field(ResultSerializer(allow_null=True))
    def get_result(self, obj: BenchRun):
        try:
            result = obj.result
        except AnalysisResult.DoesNotExist:
            return None
        return ResultSerializer(result).data

    @extend_schema_field(serializers.CharField())
    def get_curves_url(self, obj: BenchRun) -> str:
        return reverse("api-bench-run-curves", args=[obj.pk])


class BenchRunListSerializer(serializers.ModelSerializer):
    device_serial = serializers.CharField(source="device.serial", read_only=True)
    bench_code = serializers.CharField(source="bench.code", read_only=True)

    class Meta:
        model = BenchRun
        fields = [
            "id",
            "status",
            "device",
            "device_serial",
            "bench",
            "bench_code",
            "program",
            "profile",
            "method",
            "tested_at",
            "bench_in_calibration",
            "motion_valid",
            "sigma_deg",
            "mean_deg",
            "finished_at",
        ]


class CurvesSerializer(serializers.Serializer):
    run = serializers.IntegerField()
    status = serializers.CharField()
    curves = serializers.DictField(
        help_text="psd {f, G, cumulative}, motion_band, bands, series {t, x, y, e}, "
        "corr {lag_s, r_e}, response {f, gain, phase_deg, coherence}, motion {…}"
    )


# A run's upload. The analysis options (estimator, band_lo_hz/band_hi_hz, max_lag_s,
# compensate_latency) are checked by analysis.options.AnalysisOptions (services.run_options: the
# service's codes and words) and reach the view as validated_data["params"]. No docstring: it
# would be the OpenAPI schema's description.
class BenchRunCreateInput(serializers.Serializer):
    device = serializers.CharField(help_text="serial number")
    device_model = serializers.CharField(
        required=False, allow_blank=True, help_text="model id or name, when serials clash"
    )
    bench = serializers.CharField(help_text="bench code or id")
    program = serializers.CharField(required=False, allow_blank=True, help_text="code or id")
    profile = serializers.CharField(
        required=False, allow_blank=True, help_text="id, or family (its latest version)"
    )
    method = serializers.ChoiceField(choices=Method.choices, default=Method.SPECTRAL)
    estimator = serializers.ChoiceField(choices=ESTIMATORS, required=False)
    log = serializers.FileField(
        help_text="one CSV with time, reference and device; or the "
        "device log when bench_log is given"
    )
    bench_log = serializers.FileField(required=False, allow_null=True)
    heading = OptionalBooleanField(
        help_text="wrap the error at ±180° (default from the device type)"
    )
    tested_at = serializers.DateTimeField(required=False, allow_null=True, default=None)
    band_lo_hz = serializers.FloatField(required=False, allow_null=True, default=None)
    band_hi_hz = serializers.FloatField(required=False, allow_null=True, default=None)
    max_lag_s = serializers.FloatField(required=False, allow_null=True, default=None)
    compensate_latency = OptionalBooleanField()
    ambient_temperature_c = serializers.FloatField(
        required=False,
        allow_null=True,
        default=None,
        min_value=-80,
        max_value=100,
        help_text="during the run, °C",
    )
    relative_humidity_pct = serializers.FloatField(
        required=False,
        allow_null=True,
        default=None,
        min_value=0,
        max_value=100,
        help_text="during the run, %",
    )
    supply_voltage_v = serializers.FloatField(
        required=False,
        allow_null=True,
        default=None,
        min_value=0,
        max_value=1000,
        help_text="of the device during the run, V",
    )

    def validate(self, data):
        if not data.get("program") and not data.get("profile"):
            raise serializers.ValidationError(
                {"program": ["Give the program or the profile."]},
                code="program_or_profile_required",
            )
        lo, hi = data.get("band_lo_hz"), data.get("band_hi_hz")
        if (lo is None) != (hi is None):
            raise serializers.ValidationError(
                {"band_hi_hz": ["Give both band edges or none."]}, code="band_incomplete"
            )
        data["params"] = run_options(_run_params(data)).to_params()
        return data


def _run_params(data: dict) -> dict:
    """The ``params`` the API's fields state (a field left out states nothing)."""
    params: dict = {}
    if data.get("estimator"):
        params["estimator"] = data["estimator"]
    if data.get("band_lo_hz") is not None:
        params["band"] = [data["band_lo_hz"], data["band_hi_hz"]]
    if data.get("max_lag_s") is not None:
        params["max_lag_s"] = data["max_lag_s"]
    if data.get("compensate_latency"):
        params["compensate_latency"] = True
    return params


class HarmonicRunSerializer(serializers.ModelSerializer):
    file = serializers.CharField(source="name", read_only=True)

    class Meta:
        model = HarmonicRun
        fields = [
            "amplitude_deg",
            "period_s",
            "rms_error_deg",
            "gain",
            "phase_lag_deg",
            "file",
            "raw_file",
        ]


class DeterministicSeriesSerializer(serializers.ModelSerializer):
    device_serial = serializers.CharField(source="device.serial", read_only=True)
    bench_code = serializers.CharField(source="bench.code", read_only=True)
    runs = HarmonicRunSerializer(many=True, read_only=True)

    class Meta:
        model = DeterministicSeries
        fields = [
            "id",
            "status",
            "error",
            "device",
            "device_serial",
            "bench",
            "bench_code",
            "tested_at",
            "heading",
            "attempts",
            "started_at",
            "finished_at",
            "analysis_version",
            "table",
            "runs",
        ]


class DeterministicSeriesCreateInput(serializers.Serializer):
    device = serializers.CharField(help_text="serial number")
    device_model = serializers.CharField(required=False, allow_blank=True)
    bench = serializers.CharField(help_text="bench code or id")
    files = serializers.ListField(
        child=serializers.FileField(),
        allow_empty=False,
        help_text="harmonic logs named like A5_T7.csv, or one zip",
    )
    heading = OptionalBooleanField()
    tested_at = serializers.DateTimeField(required=False, allow_null=True, default=None)


class BenchRunListFilter(ListFilter):
    """Query parameters of ``GET /api/v1/bench-runs/`` (and of the runs page)."""

    device = id_filter("device")
    device_model = id_filter("device model")
    device_type = id_filter("device type")
    batch = id_filter("production batch")
    bench = id_filter("bench")
    program = id_filter("bench program")
    profile = id_filter("sea-state profile")
    operator = id_filter("operator (user)")
    serial = text_filter("device serial number (exact)")
    q = text_filter("serial number or model name contains")
    status = choice_filter(Status, "analysis status")
    method = choice_filter(Method, "test method")
    tested_from = date_filter("tested on or after this day (YYYY-MM-DD)")
    tested_to = date_filter("tested on or before this day (YYYY-MM-DD)")
    motion_valid = bool_filter("the bench motion was within its limits")
    bench_in_calibration = bool_filter("the bench was in calibration")
    mine = bool_filter("only the runs I operated")


class DeterministicSeriesListFilter(ListFilter):
    """Query parameters of ``GET /api/v1/deterministic-series/``."""

    device = id_filter("device")
    bench = id_filter("bench")
    device_model = id_filter("device model")
    status = choice_filter(Status, "analysis status")
