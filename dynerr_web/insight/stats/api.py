"""Statistics API under ``/api/v1/stats/``: the dashboard's figures as JSON.

Each endpoint validates its query parameters with an input serializer, calls one selector and
renders it with an output serializer. Managers, auditors and administrators read; nobody writes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from drf_spectacular.utils import extend_schema
from rest_framework import serializers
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
    "FigureAPI",
    "HistogramAPI",
    "SeaTrialComparisonAPI",
    "SummaryAPI",
    "figure_api",
]


class _StatsAPI(APIView):
    read_roles = STATS_READERS
    params_class = s.StatsFilterSerializer

    def params(self, request):
        p = self.params_class(data=request.query_params)
        p.is_valid(raise_exception=True)
        return p.to_filter(), p.validated_data


_TAGS = ["stats"]


# One dashboard figure: the query validated by ``params_class``, the figure's selector called
# with the filter and the ``query_options`` it takes from the query (not ``options``: that is
# every APIView's OPTIONS handler), the result rendered by ``output`` (``many`` for a list of
# rows). A new figure is one figure_api() call and its URL. (No docstring: the schema would
# print it as every figure's description.)
class FigureAPI(_StatsAPI):
    selector: Callable[..., Any]
    output: type[serializers.Serializer]
    many = False
    query_options: tuple[str, ...] = ()

    def get(self, request):
        f, p = self.params(request)
        value = type(self).selector(f, **{name: p[name] for name in self.query_options})
        return Response(self.output(value, many=self.many).data)


def figure_api(
    name: str,
    selector: Callable[..., Any],
    output: type[serializers.Serializer],
    *,
    summary: str,
    params: type[serializers.Serializer] = s.StatsFilterSerializer,
    many: bool = False,
    options: tuple[str, ...] = (),
) -> type[FigureAPI]:
    """The :class:`FigureAPI` of one figure, documented in the OpenAPI schema."""

    def get(self, request):
        return FigureAPI.get(self, request)

    schema = extend_schema(
        tags=_TAGS,
        parameters=[params],
        responses=output(many=True) if many else output,
        summary=summary,
    )
    attrs = {
        "__module__": __name__,
        "__doc__": None,
        "selector": staticmethod(selector),
        "output": output,
        "many": many,
        "query_options": options,
        "params_class": params,
        "get": schema(get),
    }
    return type(name, (FigureAPI,), attrs)


SummaryAPI = figure_api(
    "SummaryAPI",
    selectors.summary,
    s.SummarySerializer,
    summary="Devices tested, passed, failed, pending; pass rate; groups.",
)
CapabilityAPI = figure_api(
    "CapabilityAPI",
    selectors.capability,
    s.CapabilitySerializer,
    many=True,
    params=s.CapabilityParamsSerializer,
    options=("confidence",),
    summary="One-sided Cpk against the σ limit per model and profile.",
)
HistogramAPI = figure_api(
    "HistogramAPI",
    selectors.histogram,
    s.HistogramSerializer,
    params=s.HistogramParamsSerializer,
    options=("bins",),
    summary="Histogram of device σ of the focus model and profile.",
)
ControlChartAPI = figure_api(
    "ControlChartAPI",
    selectors.control_chart,
    s.ControlChartSerializer,
    params=s.ControlChartParamsSerializer,
    options=("points",),
    summary="Individuals and moving-range chart of device σ in test order.",
)
BenchComparisonAPI = figure_api(
    "BenchComparisonAPI",
    selectors.bench_comparison,
    s.BenchRowSerializer,
    many=True,
    summary="Mean σ, runs and pass rate per model, profile and bench.",
)
SeaTrialComparisonAPI = figure_api(
    "SeaTrialComparisonAPI",
    selectors.sea_trial_comparison,
    s.SeaTrialRowSerializer,
    many=True,
    summary="Bench σ against sea-trial σ per model and profile.",
)
FailureCategoriesAPI = figure_api(
    "FailureCategoriesAPI",
    selectors.failure_categories,
    s.FailureCategorySerializer,
    many=True,
    summary="Failed devices by cause, most frequent first.",
)
BatchListAPI = figure_api(
    "BatchListAPI",
    selectors.batch_rows,
    s.BatchRowSerializer,
    many=True,
    summary="Devices, verdicts and σ statistics per batch.",
)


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
