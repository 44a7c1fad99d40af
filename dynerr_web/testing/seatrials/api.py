"""API of sea-trial references. Everyone reads; QA uploads; QA leads derive profiles."""

from __future__ import annotations

from drf_spectacular.utils import OpenApiResponse, extend_schema
from rest_framework import mixins, status, viewsets
from rest_framework.decorators import action
from rest_framework.exceptions import NotFound
from rest_framework.parsers import FormParser, JSONParser, MultiPartParser
from rest_framework.response import Response

from dynerr_web.core.api import (
    IDEMPOTENCY_KEY_PARAMETER,
    created_response,
    idempotency_key,
    lookup,
)
from dynerr_web.core.filters import list_filters
from dynerr_web.core.roles import EVERYONE, LEADS, QA
from dynerr_web.lab.seastates.models import SeaStateProfile
from dynerr_web.lab.seastates.serializers import ProfileDetailSerializer
from dynerr_web.registry.models import Device, DeviceModel
from dynerr_web.testing.benchruns.models import Status
from dynerr_web.testing.benchruns.serializers import CurvesSerializer

from . import selectors, services
from .models import SeaTrialReference
from .serializers import (
    DeriveProfileInput,
    SeaTrialCreateInput,
    SeaTrialListFilter,
    SeaTrialSerializer,
)

__all__ = ["SeaTrialViewSet"]


def _device_model(value) -> DeviceModel:
    text = str(value).strip()
    if text.isdigit():
        return lookup(DeviceModel.objects.all(), "device_model", text)
    for m in DeviceModel.objects.all():
        if text in (m.name, f"{m.manufacturer} {m.name}"):
            return m
    return lookup(DeviceModel.objects.none(), "device_model", text)


class SeaTrialViewSet(mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet):
    """Sea trials: a device against a reference instrument on a ship, analysed like a bench
    run. Filter with ``device_model``, ``device``, ``profile``, ``axis``, ``status``, ``q``."""

    read_roles = EVERYONE
    write_roles = QA
    action_roles = {"derive_profile": LEADS}
    serializer_class = SeaTrialSerializer
    queryset = SeaTrialReference.objects.all()
    parser_classes = [MultiPartParser, FormParser, JSONParser]

    def get_queryset(self):
        if self.action == "list":
            filters = list_filters(SeaTrialListFilter, self.request.query_params)
            return selectors.sea_trial_list(filters=filters).prefetch_related(
                "file_links__raw_file"
            )
        return SeaTrialReference.objects.select_related("device", "device_model").prefetch_related(
            "file_links__raw_file"
        )

    @extend_schema(parameters=[SeaTrialListFilter])
    def list(self, request, *args, **kwargs):
        return super().list(request, *args, **kwargs)

    @extend_schema(
        request={"multipart/form-data": SeaTrialCreateInput},
        parameters=[IDEMPOTENCY_KEY_PARAMETER],
        responses={
            201: SeaTrialSerializer,
            200: OpenApiResponse(
                SeaTrialSerializer, description="a retry with the same Idempotency-Key"
            ),
            400: OpenApiResponse(description="a file the reader refuses"),
        },
        summary="Upload a sea trial (two logs on their own clocks)",
    )
    def create(self, request):
        inp = SeaTrialCreateInput(data=request.data)
        inp.is_valid(raise_exception=True)
        d = inp.validated_data
        model = _device_model(d["device_model"])
        device = (
            lookup(Device.objects.filter(device_model=model), "device", d["device"], "serial")
            if d.get("device")
            else None
        )
        profile = (
            lookup(SeaStateProfile.objects.all(), "profile", d["profile"])
            if d.get("profile")
            else None
        )
        ref = services.sea_trial_create(
            name=d["name"],
            device_model=model,
            device=device,
            vessel=d["vessel"],
            displacement_t=d["displacement_t"],
            axis=d["axis"],
            reference_instrument=d["reference_instrument"],
            trial_date=d["trial_date"],
            reference_log=d["reference_log"],
            device_log=d["device_log"],
            heading=d.get("heading"),
            profile=profile,
            estimator=d["estimator"],
            compensate_latency=bool(d.get("compensate_latency")),
            user=request.user,
            idempotency_key=idempotency_key(request),
        )
        return created_response(ref, SeaTrialSerializer(ref).data)

    @extend_schema(
        responses={200: CurvesSerializer, 404: OpenApiResponse(description="not analysed yet")},
        summary="Display-sized curves of an analysed sea trial",
    )
    @action(detail=True, methods=["get"], url_path="curves")
    def curves(self, request, pk=None):
        ref = self.get_object()
        if ref.status != Status.DONE or not ref.curves:
            raise NotFound(f"sea trial {ref.pk} is not analysed yet (status {ref.status})")
        return Response({"run": ref.pk, "status": ref.status, "curves": ref.curves})

    @extend_schema(
        request=DeriveProfileInput,
        responses={201: ProfileDetailSerializer},
        summary="Derive a sea-state profile from the reference channel",
    )
    @action(detail=True, methods=["post"], url_path="derive-profile")
    def derive_profile(self, request, pk=None):
        inp = DeriveProfileInput(data=request.data)
        inp.is_valid(raise_exception=True)
        d = inp.validated_data
        band = (d["band_lo_hz"], d["band_hi_hz"]) if d.get("band_lo_hz") is not None else None
        profile = services.sea_trial_derive_profile(
            reference=self.get_object(),
            name=d["name"],
            family=d["family"],
            band=band,
            user=request.user,
        )
        return Response(ProfileDetailSerializer(profile).data, status=status.HTTP_201_CREATED)
