"""API of motion benches. Everyone reads; QA leads and admins register and change them."""

from __future__ import annotations

from drf_spectacular.utils import extend_schema
from rest_framework import mixins, status, viewsets
from rest_framework.response import Response

from dynerr_web.core.filters import list_filters
from dynerr_web.core.roles import EVERYONE, LEADS

from . import selectors, services
from .models import Bench
from .serializers import BenchInput, BenchListFilter, BenchSerializer, BenchUpdateInput

__all__ = ["BenchViewSet"]


class BenchViewSet(mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet):
    """Benches with limits and calibration; filter with ``axis``."""

    read_roles = EVERYONE
    write_roles = LEADS
    serializer_class = BenchSerializer
    queryset = Bench.objects.all()

    def get_queryset(self):
        filters = (
            list_filters(BenchListFilter, self.request.query_params)
            if self.action == "list"
            else {}
        )
        return selectors.bench_list(filters=filters)

    @extend_schema(parameters=[BenchListFilter])
    def list(self, request, *args, **kwargs):
        return super().list(request, *args, **kwargs)

    @extend_schema(request=BenchInput, responses={201: BenchSerializer})
    def create(self, request):
        inp = BenchInput(data=request.data)
        inp.is_valid(raise_exception=True)
        bench = services.bench_create(user=request.user, **inp.validated_data)
        return Response(BenchSerializer(bench).data, status=status.HTTP_201_CREATED)

    @extend_schema(request=BenchUpdateInput, responses=BenchSerializer)
    def partial_update(self, request, pk=None):
        inp = BenchUpdateInput(data=request.data, partial=True)
        inp.is_valid(raise_exception=True)
        data = dict(inp.validated_data)
        reason = data.pop("reason", "")
        bench = services.bench_update(
            bench=self.get_object(), user=request.user, reason=reason, **data
        )
        return Response(BenchSerializer(bench).data)
