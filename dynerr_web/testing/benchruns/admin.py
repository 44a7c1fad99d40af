from django.contrib import admin

from dynerr_web.core.admin import ReadOnlyAdmin, ReadOnlyTabularInline, RoleAdmin

from .live.models import LiveChunk, LiveRun
from .models import (
    AnalysisResult,
    BenchRun,
    BenchRunRawFile,
    DeterministicSeries,
    HarmonicRun,
    RunReference,
    SharedLogJustification,
)


@admin.register(AnalysisResult)
class AnalysisResultAdmin(ReadOnlyAdmin):
    list_display = (
        "run",
        "sigma_deg",
        "mean_deg",
        "rms_deg",
        "dof",
        "analysis_version",
        "created_at",
    )
    search_fields = ("run__device__serial", "content_sha256")
    list_select_related = ("run", "run__device", "run__device__device_model")
    exclude = ("curves",)  # display-sized but still thousands of numbers


class AnalysisResultInline(ReadOnlyTabularInline):
    model = AnalysisResult
    fields = (
        "sigma_deg",
        "mean_deg",
        "rms_deg",
        "sigma_time_deg",
        "dof",
        "analysis_version",
        "content_sha256",
    )


class BenchRunRawFileInline(ReadOnlyTabularInline):
    model = BenchRunRawFile
    fields = ("raw_file", "original_name", "role", "uploaded_at", "uploaded_by")


@admin.register(BenchRunRawFile)
class BenchRunRawFileAdmin(ReadOnlyAdmin):
    """A run's own name and role for a stored file (written by the upload service only)."""

    list_display = ("run", "original_name", "role", "raw_file", "uploaded_at", "uploaded_by")
    search_fields = ("original_name", "raw_file__sha256")
    list_select_related = ("run", "raw_file", "uploaded_by")


@admin.register(BenchRun)
class BenchRunAdmin(RoleAdmin):
    list_display = (
        "id",
        "device",
        "bench",
        "program",
        "status",
        "sigma_deg",
        "tested_at",
        "operator",
        "bench_in_calibration",
        "motion_valid",
    )
    list_filter = ("status", "method", "bench", "bench_in_calibration", "motion_valid")
    search_fields = ("device__serial",)
    list_select_related = ("device", "device__device_model", "bench", "program", "operator")
    raw_id_fields = ("device", "program", "profile")
    inlines = [BenchRunRawFileInline, AnalysisResultInline]
    readonly_fields = (
        "sigma_deg",
        "mean_deg",
        "motion_valid",
        "attempts",
        "queued_at",
        "started_at",
        "finished_at",
    )


class HarmonicRunInline(ReadOnlyTabularInline):
    model = HarmonicRun
    fields = ("amplitude_deg", "period_s", "rms_error_deg", "gain", "phase_lag_deg", "raw_file")


@admin.register(DeterministicSeries)
class DeterministicSeriesAdmin(RoleAdmin):
    list_display = ("id", "device", "bench", "status", "tested_at", "operator")
    list_filter = ("status", "bench")
    list_select_related = ("device", "device__device_model", "bench", "operator")
    inlines = [HarmonicRunInline]
    readonly_fields = ("table", "analysis_version", "attempts", "started_at", "finished_at")


@admin.register(HarmonicRun)
class HarmonicRunAdmin(RoleAdmin):
    list_display = ("series", "amplitude_deg", "period_s", "rms_error_deg", "gain", "phase_lag_deg")
    list_select_related = ("series", "series__device")


@admin.register(SharedLogJustification)
class SharedLogJustificationAdmin(ReadOnlyAdmin):
    list_display = ("run", "other_run_ids", "recorded_by", "recorded_at")
    search_fields = ("run__device__serial", "reason")
    list_select_related = ("run", "run__device", "run__device__device_model", "recorded_by")


@admin.register(RunReference)
class RunReferenceAdmin(ReadOnlyAdmin):
    list_display = ("run", "standard", "calibration", "in_calibration", "frozen_at")


@admin.register(LiveRun)
class LiveRunAdmin(ReadOnlyAdmin):
    list_display = ("pk", "device", "bench", "source", "state", "verdict", "run", "created_at")
    list_filter = ("state",)
    search_fields = ("device__serial", "source")


@admin.register(LiveChunk)
class LiveChunkAdmin(ReadOnlyAdmin):
    list_display = ("live", "stream", "seq", "size", "sha256", "transport", "received_at")
    search_fields = ("sha256",)
    exclude = ("data",)  # the bytes are the run's raw log once it is finished
