"""API of bench runs, raw files and deterministic series.

A bench controller pushes a run with a token (``python manage.py drf_create_token <user>``):
``POST /api/v1/bench-runs/`` (multipart) answers 201 with ``id`` and ``status`` at once; the
analysis runs in a worker; ``GET /api/v1/bench-runs/{id}/`` shows ``status`` until ``result``
appears. A bad log answers 400 with the reader's message and stores nothing.
"""

from __future__ import annotations

from typing import Any

from drf_spectacular.types import OpenApiTypes
from drf_spectacular.utils import OpenApiResponse, extend_schema
from rest_framework import mixins, viewsets
from rest_framework.decorators import action
from rest_framework.exceptions import NotFound
from rest_framework.parsers import FormParser, MultiPartParser
from rest_framework.response import Response

from dynerr_web.core.api import (
    IDEMPOTENCY_KEY_PARAMETER,
    created_response,
    idempotency_key,
    lookup,
)
from dynerr_web.core.filters import list_filters
from dynerr_web.core.roles import ADMIN, AUDITOR, EVERYONE, QA, QA_LEAD, QA_OPERATOR
from dynerr_web.lab.benches.models import Bench
from dynerr_web.lab.seastates.models import BenchProgram, SeaStateProfile
from dynerr_web.rawfiles.downloads import raw_file_response
from dynerr_web.rawfiles.integrity import IntegrityFailure
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.registry.services import device_resolve

from . import selectors, services
from .downloads import integrity_error_json
from .integrity import check_result, check_run
from .models import AnalysisResult, BenchRun, DeterministicSeries
from .serializers import (
    BenchRunCreateInput,
    BenchRunListFilter,
    BenchRunListSerializer,
    BenchRunSerializer,
    CurvesSerializer,
    DeterministicSeriesCreateInput,
    DeterministicSeriesListFilter,
    DeterministicSeriesSerializer,
    RawFileSerializer,
)

__all__ = ["RAW_FILE_READERS", "BenchRunViewSet", "DeterministicSeriesViewSet", "RawFileViewSet"]

# Raw logs are evidence: QA and the auditors read them, and every download is in the trail.
RAW_FILE_READERS = (QA_OPERATOR, QA_LEAD, AUDITOR, ADMIN)

_INTEGRITY_409 = OpenApiResponse(
    OpenApiTypes.OBJECT,
    description="a stored result or raw file no longer matches its SHA-256: {code "
    "(result_hash_mismatch | result_values_mismatch | result_mac_mismatch | "
    "raw_file_hash_mismatch | raw_file_mac_mismatch), "
    "detail, failures: [...]}; nothing is served and the failure is audited",
)


def _device(data):
    return device_resolve(serial=data["device"], device_model=data.get("device_model") or None)


def _profile(value):
    value = str(value).strip()
    if value.isdigit():
        return lookup(SeaStateProfile.objects.all(), "profile", value)
    profile = SeaStateProfile.objects.filter(family=value).order_by("-version").first()
    if profile is None:
        return lookup(SeaStateProfile.objects.none(), "profile", value)
    return profile


class BenchRunViewSet(mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet):
    """Bench runs. QA operators, QA leads and admins upload; everyone reads."""

    read_roles = EVERYONE
    write_roles = QA
    queryset = BenchRun.objects.all()
    parser_classes = [MultiPartParser, FormParser]

    def get_serializer_class(self):
        return BenchRunListSerializer if self.action == "list" else BenchRunSerializer

    def get_queryset(self):
        if self.action == "list":
            filters = list_filters(BenchRunListFilter, self.request.query_params)
            return selectors.bench_run_list(user=self.request.user, filters=filters)
        return BenchRun.objects.select_related(
            "device__device_model", "bench", "program", "operator", "result"
        ).prefetch_related("file_links__raw_file")

    @extend_schema(parameters=[BenchRunListFilter])
    def list(self, request, *args, **kwargs):
        return super().list(request, *args, **kwargs)

    @extend_schema(responses={200: BenchRunSerializer, 409: _INTEGRITY_409})
    def retrieve(self, request, *args, **kwargs):
        run = self.get_object()
        failures = check_run(run)  # the result's and the files' hashes, recomputed (audited)
        if failures:
            return integrity_error_json(failures)
        return Response(BenchRunSerializer(run).data)

    @extend_schema(
        request={"multipart/form-data": BenchRunCreateInput},
        parameters=[IDEMPOTENCY_KEY_PARAMETER],
        responses={
            201: BenchRunSerializer,
            200: OpenApiResponse(
                BenchRunSerializer,
                description="a retry with the same Idempotency-Key: the run the first request made",
            ),
            400: OpenApiResponse(
                description="bad file (the reader's message with its line) or bad choice"
            ),
        },
        summary="Upload a bench run; it is analysed by a worker",
    )
    def create(self, request):
        inp = BenchRunCreateInput(data=request.data)
        inp.is_valid(raise_exception=True)
        d = inp.validated_data
        bench = lookup(Bench.objects.all(), "bench", d["bench"], "code")
        program = (
            lookup(
                BenchProgram.objects.select_related("profile", "bench"),
                "program",
                d["program"],
                "code",
            )
            if d.get("program")
            else None
        )
        profile = _profile(d["profile"]) if d.get("profile") else None
        run = services.bench_run_create(
            device=_device(d),
            bench=bench,
            operator=request.user,
            log=d["log"],
            bench_log=d.get("bench_log"),
            program=program,
            profile=profile,
            method=d["method"],
            heading=d.get("heading"),
            params=d["params"],  # checked by the serializer (AnalysisOptions)
            tested_at=d.get("tested_at"),
            idempotency_key=idempotency_key(request),
            environment={
                "temperature": d.get("ambient_temperature_c"),
                "humidity": d.get("relative_humidity_pct"),
                "supply_voltage": d.get("supply_voltage_v"),
            },
        )
        replay = getattr(run, "replayed", False)
        # Any: the reloaded run carries ``replayed`` (read by created_response) as well
        shown: Any = BenchRun.objects.select_related(
            "device__device_model", "bench", "program", "operator"
        ).get(pk=run.pk)
        shown.replayed = replay
        return created_response(shown, BenchRunSerializer(shown).data)

    @extend_schema(
        responses={
            200: CurvesSerializer,
            404: OpenApiResponse(description="no result yet"),
            409: _INTEGRITY_409,
        },
        summary="Display-sized curves of a finished run (for plots)",
    )
    @action(detail=True, methods=["get"], url_path="curves")
    def curves(self, request, pk=None):
        run = self.get_object()
        try:
            result = AnalysisResult.objects.get(run_id=run.pk)
        except AnalysisResult.DoesNotExist:
            raise NotFound(f"run {run.pk} has no result yet (status {run.status})") from None
        check = check_result(result, run=run)
        if not check.ok:
            return integrity_error_json([check])
        return Response({"run": run.pk, "status": run.status, "curves": result.curves})


class RawFileViewSet(mixins.RetrieveModelMixin, viewsets.GenericViewSet):
    """Raw files kept byte for byte with their SHA-256; downloads are audited."""

    read_roles = RAW_FILE_READERS
    serializer_class = RawFileSerializer
    queryset = RawFile.objects.all()

    @extend_schema(
        responses={
            (200, "application/octet-stream"): OpenApiResponse(
                OpenApiTypes.BINARY, description="the file as uploaded"
            ),
            409: _INTEGRITY_409,
        },
        summary="Download a raw file (audited)",
    )
    @action(detail=True, methods=["get"], url_path="download")
    def download(self, request, pk=None):
        raw = self.get_object()
        # ?run=<id> / ?trial=<id>: the name that run or trial uploaded the file under
        found, name = selectors.raw_file_owner_name(raw=raw, query=request.query_params)
        if not found:
            raise NotFound
        try:
            return raw_file_response(raw=raw, user=request.user, via="api", name=name)
        except IntegrityFailure as exc:
            return integrity_error_json(exc)


class DeterministicSeriesViewSet(
    mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet
):
    """Deterministic (harmonic) series: the amplitude × period table. QA uploads."""

    read_roles = EVERYONE
    write_roles = QA
    serializer_class = DeterministicSeriesSerializer
    queryset = DeterministicSeries.objects.all()
    parser_classes = [MultiPartParser, FormParser]

    def get_queryset(self):
        filters = (
            list_filters(DeterministicSeriesListFilter, self.request.query_params)
            if self.action == "list"
            else {}
        )
        qs = selectors.deterministic_series_list(filters=filters)
        return qs.prefetch_related("runs__raw_file")

    @extend_schema(parameters=[DeterministicSeriesListFilter])
    def list(self, request, *args, **kwargs):
        return super().list(request, *args, **kwargs)

    @extend_schema(
        request={"multipart/form-data": DeterministicSeriesCreateInput},
        parameters=[IDEMPOTENCY_KEY_PARAMETER],
        responses={
            201: DeterministicSeriesSerializer,
            200: OpenApiResponse(
                DeterministicSeriesSerializer, description="a retry with the same Idempotency-Key"
            ),
        },
        summary="Upload a series of harmonic runs (several files or one zip)",
    )
    def create(self, request):
        fields = {k: request.data.get(k) for k in request.data if k != "files"}
        inp = DeterministicSeriesCreateInput(
            data={**fields, "files": request.FILES.getlist("files")}
        )
        inp.is_valid(raise_exception=True)
        d = inp.validated_data
        bench = lookup(Bench.objects.all(), "bench", d["bench"], "code")
        series = services.deterministic_series_create(
            device=_device(d),
            bench=bench,
            operator=request.user,
            files=d["files"],
            heading=d.get("heading"),
            tested_at=d.get("tested_at"),
            idempotency_key=idempotency_key(request),
        )
        return created_response(series, DeterministicSeriesSerializer(series).data)
