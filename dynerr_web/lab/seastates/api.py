"""API of sea-state profiles and bench programs. Everyone reads; QA leads and admins write."""

from __future__ import annotations

from django.http import HttpResponse
from django.utils.text import slugify
from drf_spectacular.types import OpenApiTypes
from drf_spectacular.utils import OpenApiParameter, OpenApiResponse, extend_schema
from rest_framework import mixins, status, viewsets
from rest_framework.decorators import action
from rest_framework.parsers import FormParser, JSONParser, MultiPartParser
from rest_framework.response import Response

from dynerr_web.core.api import lookup
from dynerr_web.core.audit import audit_event
from dynerr_web.core.filters import list_filters
from dynerr_web.core.relations import reverse_model
from dynerr_web.core.roles import EVERYONE, LEADS
from dynerr_web.lab.benches.models import Bench

from . import selectors, services
from .models import BenchProgram, SeaStateProfile
from .serializers import (
    ProfileCreateInput,
    ProfileDetailSerializer,
    ProfileListFilter,
    ProfileSerializer,
    ProfileVersionInput,
    ProgramDetailSerializer,
    ProgramInput,
    ProgramListFilter,
    ProgramSerializer,
)

__all__ = ["ProfileViewSet", "ProgramViewSet"]


class ProfileViewSet(mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet):
    """Sea-state profiles (target motion spectra, deg²/Hz). A profile in use is never edited:
    ``POST …/versions/`` makes the next version. Filter with ``axis``, ``source``, ``family``,
    ``q``, ``latest=1``."""

    read_roles = EVERYONE
    write_roles = LEADS
    queryset = SeaStateProfile.objects.all()
    parser_classes = [JSONParser, MultiPartParser, FormParser]

    def get_serializer_class(self):
        return ProfileDetailSerializer if self.action == "retrieve" else ProfileSerializer

    def get_queryset(self):
        if self.action != "list":
            return SeaStateProfile.objects.select_related("supersedes")
        filters = list_filters(ProfileListFilter, self.request.query_params)
        latest = bool(filters.pop("latest", False))
        return selectors.profile_list(filters=filters, latest_only=latest)

    @extend_schema(parameters=[ProfileListFilter])
    def list(self, request, *args, **kwargs):
        return super().list(request, *args, **kwargs)

    @extend_schema(
        request={"application/json": ProfileCreateInput, "multipart/form-data": ProfileCreateInput},
        responses={201: ProfileDetailSerializer},
    )
    def create(self, request):
        inp = ProfileCreateInput(data=request.data)
        inp.is_valid(raise_exception=True)
        d = inp.validated_data
        band = (d["band_lo_hz"], d["band_hi_hz"]) if d.get("band_lo_hz") is not None else None
        common = {
            "name": d["name"],
            "family": d["family"],
            "axis": d["axis"],
            "vessel": d["vessel"],
            "displacement_t": d["displacement_t"],
            "band": band,
            "user": request.user,
        }
        if d["source"] == SeaStateProfile.Source.PARAMETRIC:
            profile = services.profile_create_parametric(
                model=d["model"],
                hs_m=d["hs_m"],
                tp_s=d["tp_s"],
                gamma=d["gamma"],
                roll_period_s=d["roll_period_s"],
                damping=d["damping"],
                slope_coefficient=d["slope_coefficient"],
                **common,
            )
        elif d["source"] == SeaStateProfile.Source.TABLE:
            profile = services.profile_create_from_table(
                uploaded=d.get("table_file"), f=d.get("f"), G=d.get("G"), **common
            )
        else:
            trial = None
            if d.get("sea_trial"):
                trials = reverse_model(SeaStateProfile, "sea_trials")
                trial = lookup(trials.objects.all(), "sea_trial", d["sea_trial"])
            profile = services.profile_create_from_record(
                uploaded=d.get("record_file"), sea_trial=trial, **common
            )
        return Response(ProfileDetailSerializer(profile).data, status=status.HTTP_201_CREATED)

    @extend_schema(
        request=ProfileVersionInput,
        responses={201: ProfileDetailSerializer},
        summary="Make the next version of a profile with changes",
    )
    @action(detail=True, methods=["post"], url_path="versions")
    def versions(self, request, pk=None):
        inp = ProfileVersionInput(data=request.data)
        inp.is_valid(raise_exception=True)
        profile = services.profile_new_version(
            profile=self.get_object(), user=request.user, **inp.validated_data
        )
        return Response(ProfileDetailSerializer(profile).data, status=status.HTTP_201_CREATED)


class ProgramViewSet(mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet):
    """Bench programs synthesised from a profile within a bench's limits; ``…/file/`` is the
    time table for the bench controller. Filter with ``profile``, ``bench`` (ids), ``axis``."""

    read_roles = EVERYONE
    write_roles = LEADS
    queryset = BenchProgram.objects.all()

    def get_serializer_class(self):
        return ProgramDetailSerializer if self.action == "retrieve" else ProgramSerializer

    def get_queryset(self):
        if self.action != "list":
            return BenchProgram.objects.select_related("profile", "bench")
        return selectors.program_list(
            filters=list_filters(ProgramListFilter, self.request.query_params)
        )

    @extend_schema(parameters=[ProgramListFilter])
    def list(self, request, *args, **kwargs):
        return super().list(request, *args, **kwargs)

    @extend_schema(request=ProgramInput, responses={201: ProgramDetailSerializer})
    def create(self, request):
        inp = ProgramInput(data=request.data)
        inp.is_valid(raise_exception=True)
        d = dict(inp.validated_data)
        d["bench"] = lookup(Bench.objects.all(), "bench", d["bench"], "code")
        program = services.program_create(user=request.user, **d)
        return Response(ProgramDetailSerializer(program).data, status=status.HTTP_201_CREATED)

    @extend_schema(
        parameters=[
            OpenApiParameter(
                "fs_hz", OpenApiTypes.FLOAT, description="rate of the table, Hz (default 50)"
            )
        ],
        responses={
            (200, "text/csv"): OpenApiResponse(
                OpenApiTypes.STR, description="t_s,angle_deg,rate_dps"
            )
        },
        summary="Download the program's time table (CSV)",
    )
    @action(detail=True, methods=["get"], url_path="file")
    def file(self, request, pk=None):
        program = self.get_object()
        try:
            fs = float(request.query_params.get("fs_hz", services.PROGRAM_CSV_FS_HZ))
        except ValueError:
            fs = -1.0
        text = services.program_csv(program=program, fs_hz=fs)
        audit_event(program, "download", actor=request.user, fs_hz=fs)
        resp = HttpResponse(text, content_type="text/csv; charset=utf-8")
        resp["Content-Disposition"] = f'attachment; filename="{slugify(program.code)}.csv"'
        return resp
