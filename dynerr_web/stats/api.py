"""Statistics API under ``/api/v1/stats/``: the dashboard's figures as JSON.

Each endpoint validates its query parameters with an input serializer, calls one selector and
renders it with an output serializer. Managers, auditors and administrators read; nobody writes.
"""

from __future__ import annotations

from drf_spectacular.utils import extend_schema
from rest_framework.response import Response
from rest_framework.views import APIView

from dynerr_web.core.roles import STATS_READERS

from . import selectors
from . import serializers as s

__all__ = [
    "BatchDetailAPI",
    "BatchListAPI",
    "BenchComparisonAPI",
    "CapabilityAPI",
    "ControlChartAPI",
    "DeviceHistoryAPI",
    "FailureCategoriesAPI",
    "HistogramAPI",
    "SeaTrialComparisonAPI",
    "SummaryAPI",
]


class _StatsAPI(APIView):
    read_roles = STATS_READERS
    params_class = s.StatsFilterSerializer

    def params(self, request):
        p = self.params_class(data=request.query_params)
        p.is_valid(raise_exception=True)
        return p.to_filter(), p.validated_data


_TAGS = ["stats"]


class SummaryAPI(_StatsAPI):
    @extend_schema(
        tags=_TAGS,
        parameters=[s.StatsFilterSerializer],
        responses=s.SummarySerializer,
        summary="Devices tested, passed, failed, pending; pass rate; groups.",
    )
    def get(self, request):
        f, _ = self.params(request)
        return Response(s.SummarySerializer(selectors.summary(f)).data)


class CapabilityAPI(_StatsAPI):
    params_class = s.CapabilityParamsSerializer

    @extend_schema(
        tags=_TAGS,
        parameters=[s.CapabilityParamsSerializer],
        responses=s.CapabilitySerializer(many=True),
        summary="One-sided Cpk against the σ limit per model and profile.",
    )
    def get(self, request):
        f, p = self.params(request)
        rows = selectors.capability(f, confidence=p["confidence"])
        return Response(s.CapabilitySerializer(rows, many=True).data)


class HistogramAPI(_StatsAPI):
    params_class = s.HistogramParamsSerializer

    @extend_schema(
        tags=_TAGS,
        parameters=[s.HistogramParamsSerializer],
        responses=s.HistogramSerializer,
        summary="Histogram of device σ of the focus model and profile.",
    )
    def get(self, request):
        f, p = self.params(request)
        return Response(s.HistogramSerializer(selectors.histogram(f, bins=p["bins"])).data)


class ControlChartAPI(_StatsAPI):
    params_class = s.ControlChartParamsSerializer

    @extend_schema(
        tags=_TAGS,
        parameters=[s.ControlChartParamsSerializer],
        responses=s.ControlChartSerializer,
        summary="Individuals and moving-range chart of device σ in test order.",
    )
    def get(self, request):
        f, p = self.params(request)
        chart = selectors.control_chart(f, points=p["points"])
        return Response(s.ControlChartSerializer(chart).data)


class BenchComparisonAPI(_StatsAPI):
    @extend_schema(
        tags=_TAGS,
        parameters=[s.StatsFilterSerializer],
        responses=s.BenchRowSerializer(many=True),
        summary="Mean σ, runs and pass rate per model, profile and bench.",
    )
    def get(self, request):
        f, _ = self.params(request)
        return Response(s.BenchRowSerializer(selectors.bench_comparison(f), many=True).data)


class SeaTrialComparisonAPI(_StatsAPI):
    @extend_schema(
        tags=_TAGS,
        parameters=[s.StatsFilterSerializer],
        responses=s.SeaTrialRowSerializer(many=True),
        summary="Bench σ against sea-trial σ per model and profile.",
    )
    def get(self, request):
        f, _ = self.params(request)
        rows = selectors.sea_trial_comparison(f)
        return Response(s.SeaTrialRowSerializer(rows, many=True).data)


class FailureCategoriesAPI(_StatsAPI):
    @extend_schema(
        tags=_TAGS,
        parameters=[s.StatsFilterSerializer],
        responses=s.FailureCategorySerializer(many=True),
        summary="Failed devices by cause, most frequent first.",
    )
    def get(self, request):
        f, _ = self.params(request)
        rows = selectors.failure_categories(f)
        return Response(s.FailureCategorySerializer(rows, many=True).data)


class BatchListAPI(_StatsAPI):
    @extend_schema(
        tags=_TAGS,
        parameters=[s.StatsFilterSerializer],
        responses=s.BatchRowSerializer(many=True),
        summary="Devices, verdicts and σ statistics per batch.",
    )
    def get(self, request):
        f, _ = self.params(request)
        return Response(s.BatchRowSerializer(selectors.batch_rows(f), many=True).data)


class BatchDetailAPI(_StatsAPI):
    @extend_schema(
        tags=_TAGS,
        parameters=[],
        responses=s.BatchDetailSerializer,
        summary="A batch: every device with its deciding run, verdict, certificate.",
    )
    def get(self, request, pk: int):
        d = selectors.batch_detail(pk)
        b = d.batch
        return Response(
            s.BatchDetailSerializer(
                {
                    "batch": {
                        "id": b.pk,
                        "code": b.code,
                        "device_model": str(b.device_model),
                        "produced_on": b.produced_on,
                    },
                    "summary": d.summary,
                    "devices": d.devices,
                }
            ).data
        )


class DeviceHistoryAPI(_StatsAPI):
    @extend_schema(
        tags=_TAGS,
        parameters=[],
        responses=s.DeviceHistorySerializer,
        summary="A device: its runs with verdicts and its certificates.",
    )
    def get(self, request, pk: int):
        h = selectors.device_history(pk)
        d = h.device
        return Response(
            s.DeviceHistorySerializer(
                {
                    "device": {
                        "id": d.pk,
                        "serial": d.serial,
                        "device_model": str(d.device_model),
                        "batch_id": d.batch_id,
                    },
                    "verdict": h.verdict,
                    "runs": h.runs,
                    "certificates": h.certificates,
                }
            ).data
        )
