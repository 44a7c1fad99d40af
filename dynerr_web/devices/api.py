"""API of device types, models, batches and devices. Everyone reads; QA leads and admins write."""

from __future__ import annotations

from drf_spectacular.utils import extend_schema
from rest_framework import mixins, status, viewsets
from rest_framework.response import Response

from dynerr_web.core.api import call_service
from dynerr_web.core.filters import list_filters
from dynerr_web.core.roles import EVERYONE, LEADS

from . import selectors, services
from .models import Device, DeviceModel, DeviceType, ProductionBatch
from .serializers import (
    BatchInput,
    BatchListFilter,
    BatchSerializer,
    DeviceInput,
    DeviceListFilter,
    DeviceModelInput,
    DeviceModelListFilter,
    DeviceModelSerializer,
    DeviceSerializer,
    DeviceTypeInput,
    DeviceTypeSerializer,
    DeviceUpdateInput,
)

__all__ = ["BatchViewSet", "DeviceModelViewSet", "DeviceTypeViewSet", "DeviceViewSet"]


class _ListCreate(mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet):
    read_roles = EVERYONE
    write_roles = LEADS
    input_serializer = None
    service = None

    def create(self, request):
        inp = self.input_serializer(data=request.data)
        inp.is_valid(raise_exception=True)
        obj = call_service(self.service, user=request.user, **inp.validated_data)
        return Response(self.get_serializer(obj).data, status=status.HTTP_201_CREATED)


class DeviceTypeViewSet(_ListCreate):
    """Device types (inclinometer, magnetic compass, gyrocompass…) and what they measure."""

    serializer_class = DeviceTypeSerializer
    queryset = DeviceType.objects.all()
    input_serializer = DeviceTypeInput
    service = staticmethod(services.device_type_create)

    def get_queryset(self):
        return selectors.device_type_list()

    @extend_schema(request=DeviceTypeInput, responses={201: DeviceTypeSerializer})
    def create(self, request):
        return super().create(request)


class DeviceModelViewSet(_ListCreate):
    """Device models; filter with ``device_type`` (id), ``kind``, ``q``."""

    serializer_class = DeviceModelSerializer
    queryset = DeviceModel.objects.all()
    input_serializer = DeviceModelInput
    service = staticmethod(services.device_model_create)

    def get_queryset(self):
        filters = (list_filters(DeviceModelListFilter, self.request.query_params)
                   if self.action == "list" else {})
        return selectors.device_model_list(filters=filters)

    @extend_schema(parameters=[DeviceModelListFilter])
    def list(self, request, *args, **kwargs):
        return super().list(request, *args, **kwargs)

    @extend_schema(request=DeviceModelInput, responses={201: DeviceModelSerializer})
    def create(self, request):
        return super().create(request)


class BatchViewSet(_ListCreate):
    """Production batches; filter with ``device_model`` (id), ``q``."""

    serializer_class = BatchSerializer
    queryset = ProductionBatch.objects.all()
    input_serializer = BatchInput
    service = staticmethod(services.batch_create)

    def get_queryset(self):
        filters = (list_filters(BatchListFilter, self.request.query_params)
                   if self.action == "list" else {})
        return selectors.batch_list(filters=filters)

    @extend_schema(parameters=[BatchListFilter])
    def list(self, request, *args, **kwargs):
        return super().list(request, *args, **kwargs)

    @extend_schema(request=BatchInput, responses={201: BatchSerializer})
    def create(self, request):
        return super().create(request)


class DeviceViewSet(_ListCreate):
    """Devices under test; filter with ``device_model``, ``batch``, ``device_type`` (ids),
    ``serial`` (exact) or ``q``."""

    serializer_class = DeviceSerializer
    queryset = Device.objects.all()
    input_serializer = DeviceInput
    service = staticmethod(services.device_create)

    def get_queryset(self):
        filters = (list_filters(DeviceListFilter, self.request.query_params)
                   if self.action == "list" else {})
        return selectors.device_list(filters=filters)

    @extend_schema(parameters=[DeviceListFilter])
    def list(self, request, *args, **kwargs):
        return super().list(request, *args, **kwargs)

    @extend_schema(request=DeviceInput, responses={201: DeviceSerializer})
    def create(self, request):
        return super().create(request)

    @extend_schema(request=DeviceUpdateInput, responses=DeviceSerializer)
    def partial_update(self, request, pk=None):
        inp = DeviceUpdateInput(data=request.data, partial=True)
        inp.is_valid(raise_exception=True)
        device = call_service(services.device_update, device=self.get_object(),
                              user=request.user, **inp.validated_data)
        return Response(DeviceSerializer(device).data)
