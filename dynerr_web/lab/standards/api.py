"""API of reference standards and their calibration certificates (read-only, as the pages:
everyone reads), and the import of a calibration from its DCC (QA leads and admins, as the
page's form, with the same refusals).

``GET /api/v1/standards/`` (filter ``bench``, ``active``), ``GET /api/v1/standards/{id}/``
(with every calibration), ``GET /api/v1/standards/{id}/calibrations/``,
``POST /api/v1/standards/{id}/import-dcc/`` (multipart: ``file``, optional ``result``);
``GET /api/v1/calibrations/`` (filter ``standard``), ``GET /api/v1/calibrations/{id}/``,
``GET /api/v1/calibrations/{id}/file/`` (the file byte for byte, checked against its
SHA-256 first). Each calibration names its file's SHA-256.
"""

from __future__ import annotations

from django.db.models import Prefetch
from django.utils import timezone
from drf_spectacular.types import OpenApiTypes
from drf_spectacular.utils import OpenApiParameter, OpenApiResponse, extend_schema
from rest_framework import mixins, status, viewsets
from rest_framework.decorators import action
from rest_framework.exceptions import ValidationError
from rest_framework.parsers import FormParser, MultiPartParser
from rest_framework.response import Response

from dynerr_web.core.roles import EVERYONE

from . import selectors, services
from .dcc import DccAmbiguous
from .models import ReferenceStandard, StandardCalibration
from .serializers import (
    DccImportInput,
    DccImportRefusal,
    ReferenceStandardDetailSerializer,
    ReferenceStandardSerializer,
    StandardCalibrationSerializer,
)
from .views import calibration_file_response

__all__ = ["ReferenceStandardViewSet", "StandardCalibrationViewSet"]


def _int_param(request, name: str) -> int | None:
    raw = request.query_params.get(name, "").strip()
    if not raw:
        return None
    if not raw.isdigit():
        raise ValidationError({name: [f"{raw!r} is not an id."]}, code="invalid")
    return int(raw)


_CALS = StandardCalibration.objects.select_related("standard", "recorded_by").order_by(
    "-due_on", "-pk"
)


class ReferenceStandardViewSet(
    mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet
):
    """Reference standards with their calibration certificates. Everyone reads; QA leads and
    admins import a calibration from its DCC."""

    read_roles = EVERYONE
    write_roles = services.MANAGE_ROLES
    queryset = ReferenceStandard.objects.all()

    def get_serializer_class(self):
        if self.action == "retrieve":
            return ReferenceStandardDetailSerializer
        if self.action == "calibrations":
            return StandardCalibrationSerializer
        if self.action == "import_dcc":
            return DccImportInput
        return ReferenceStandardSerializer

    def get_queryset(self):
        qs = ReferenceStandard.objects.select_related("bench").order_by("code")
        if self.action == "retrieve":
            qs = qs.prefetch_related(Prefetch("calibrations", queryset=_CALS))
        if self.action == "list":
            bench = _int_param(self.request, "bench")
            if bench is not None:
                qs = qs.filter(bench_id=bench)
            active = self.request.query_params.get("active", "").strip().lower()
            if active in ("true", "1", "false", "0"):
                qs = qs.filter(active=active in ("true", "1"))
        return qs

    def get_serializer_context(self):
        ctx = super().get_serializer_context()
        if self.action == "list":
            standards = list(self.filter_queryset(self.get_queryset()))
            today = timezone.localdate()
            ctx["current"] = {
                c.standard_id: c for c in selectors.current_calibrations(standards, today)
            }
        return ctx

    @extend_schema(
        parameters=[
            OpenApiParameter("bench", OpenApiTypes.INT, description="the bench's id"),
            OpenApiParameter("active", OpenApiTypes.BOOL, description="in use or not"),
        ]
    )
    def list(self, request, *args, **kwargs):
        return super().list(request, *args, **kwargs)

    @extend_schema(responses=StandardCalibrationSerializer(many=True))
    @action(detail=True, methods=["get"])
    def calibrations(self, request, pk=None):
        standard = self.get_object()
        cals = _CALS.filter(standard=standard)
        return Response(StandardCalibrationSerializer(cals, many=True).data)

    @extend_schema(
        request={"multipart/form-data": DccImportInput},
        responses={
            201: StandardCalibrationSerializer,
            400: OpenApiResponse(
                DccImportRefusal,
                description="Refused, nothing recorded: the same refusals as the page's form "
                "(dcc_not_xml, dcc_invalid with the schema's words, line and element, "
                "dcc_other_item, dcc_no_due_date, dcc_no_angle, dcc_unit_not_angle, "
                "dcc_list_mismatch, dcc_ambiguous with the results to choose from, "
                "dcc_no_such_result, dcc_no_uncertainty, dcc_already_imported, "
                "due_before_calibration, the upload's limits).",
            ),
        },
    )
    @action(
        detail=True,
        methods=["post"],
        url_path="import-dcc",
        parser_classes=[MultiPartParser, FormParser],
    )
    def import_dcc(self, request, pk=None):
        """Record a calibration certificate of the standard from its DCC (kept byte for byte
        under its SHA-256)."""
        standard = self.get_object()
        inp = DccImportInput(data=request.data)
        inp.is_valid(raise_exception=True)
        try:
            cal = services.standard_calibration_import_dcc(
                standard=standard,
                file=inp.validated_data["file"],
                user=request.user,
                result=inp.validated_data.get("result") or "",
            )
        except DccAmbiguous as err:
            message = err.messages[0]
            return Response(
                {
                    "result": [message],
                    "errors": {"result": [{"message": message, "code": "dcc_ambiguous"}]},
                    "results": [r.to_dict() for r in err.results],
                },
                status=status.HTTP_400_BAD_REQUEST,
            )
        cal = _CALS.get(pk=cal.pk)
        return Response(StandardCalibrationSerializer(cal).data, status=status.HTTP_201_CREATED)


class StandardCalibrationViewSet(
    mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet
):
    """Calibration certificates of the reference standards, each with its file's SHA-256.
    Everyone reads."""

    read_roles = EVERYONE
    serializer_class = StandardCalibrationSerializer
    queryset = StandardCalibration.objects.all()

    def get_queryset(self):
        qs = _CALS
        if self.action == "list":
            standard = _int_param(self.request, "standard")
            if standard is not None:
                qs = qs.filter(standard_id=standard)
        return qs

    @extend_schema(
        parameters=[OpenApiParameter("standard", OpenApiTypes.INT, description="the standard's id")]
    )
    def list(self, request, *args, **kwargs):
        return super().list(request, *args, **kwargs)

    @extend_schema(
        responses={
            (200, "application/octet-stream"): OpenApiTypes.BINARY,
            404: OpenApiResponse(description="The calibration keeps no file."),
            409: OpenApiResponse(
                description="calibration_file_hash_mismatch: the stored bytes no longer have "
                "the SHA-256 recorded; never served."
            ),
        }
    )
    @action(detail=True, methods=["get"])
    def file(self, request, pk=None):
        """The calibration certificate's file as recorded, byte for byte (header
        ``X-Content-SHA256``)."""
        return calibration_file_response(request, self.get_object(), via="api")
