"""API of device types, models, batches and devices. Everyone reads; QA leads and admins write."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from django.utils import timezone
from drf_spectacular.utils import extend_schema
from rest_framework import mixins, serializers, status, viewsets
from rest_framework.decorators import action
from rest_framework.response import Response

from dynerr_web.core.filters import list_filters
from dynerr_web.core.roles import ADMIN, AUDITOR, EVERYONE, LEADS, MANAGER, QA_LEAD

from . import selectors, services
from .models import Customer, Device, DeviceModel, DeviceType, ProductionBatch
from .serializers import (
    BatchInput,
    BatchListFilter,
    BatchSerializer,
    CustomerAssignInput,
    CustomerDeviceSerializer,
    CustomerInput,
    CustomerListFilter,
    CustomerSerializer,
    CustomerUpdateInput,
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

__all__ = [
    "BatchViewSet",
    "CustomerViewSet",
    "DeviceModelViewSet",
    "DeviceTypeViewSet",
    "DeviceViewSet",
]


class _ListCreate(mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet):
    read_roles = EVERYONE
    write_roles = LEADS
    input_serializer: type[serializers.Serializer] | None = None
    service: Callable[..., Any] | None = None

    def create(self, request):
        assert self.input_serializer is not None and self.service is not None  # every subclass
        inp = self.input_serializer(data=request.data)
        inp.is_valid(raise_exception=True)
        obj = self.service(user=request.user, **inp.validated_data)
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
        filters = (
            list_filters(DeviceModelListFilter, self.request.query_params)
            if self.action == "list"
            else {}
        )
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
        filters = (
            list_filters(BatchListFilter, self.request.query_params)
            if self.action == "list"
            else {}
        )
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
        filters = (
            list_filters(DeviceListFilter, self.request.query_params)
            if self.action == "list"
            else {}
        )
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
        device = services.device_update(
            device=self.get_object(), user=request.user, **inp.validated_data
        )
        return Response(DeviceSerializer(device).data)


class CustomerViewSet(mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet):
    """Customers (who ordered the tests; printed on certificates). QA leads create, edit and
    assign batches/devices; managers and auditors read. ``GET …/{id}/devices/``: the
    customer's devices with their certificates and next-test due dates."""

    read_roles = (QA_LEAD, MANAGER, AUDITOR, ADMIN)
    write_roles = LEADS
    serializer_class = CustomerSerializer
    queryset = Customer.objects.all()

    def get_queryset(self):
        filters = (
            list_filters(CustomerListFilter, self.request.query_params)
            if self.action == "list"
            else {}
        )
        return selectors.customer_list(filters=filters)

    @extend_schema(parameters=[CustomerListFilter])
    def list(self, request, *args, **kwargs):
        return super().list(request, *args, **kwargs)

    @extend_schema(request=CustomerInput, responses={201: CustomerSerializer})
    def create(self, request):
        inp = CustomerInput(data=request.data)
        inp.is_valid(raise_exception=True)
        obj = services.customer_create(user=request.user, **inp.validated_data)
        return Response(
            CustomerSerializer(selectors.customer_list().get(pk=obj.pk)).data,
            status=status.HTTP_201_CREATED,
        )

    @extend_schema(request=CustomerUpdateInput, responses=CustomerSerializer)
    def partial_update(self, request, pk=None):
        inp = CustomerUpdateInput(data=request.data, partial=True)
        inp.is_valid(raise_exception=True)
        obj = services.customer_update(
            customer=self.get_object(), user=request.user, **inp.validated_data
        )
        return Response(CustomerSerializer(selectors.customer_list().get(pk=obj.pk)).data)

    @extend_schema(
        request=CustomerAssignInput,
        responses=CustomerSerializer,
        summary="Make the customer the one of these devices and batches",
    )
    @action(detail=True, methods=["post"], url_path="assign")
    def assign(self, request, pk=None):
        inp = CustomerAssignInput(data=request.data)
        inp.is_valid(raise_exception=True)
        customer = self.get_object()
        services.customer_assign(customer=customer, user=request.user, **inp.validated_data)
        return Response(CustomerSerializer(selectors.customer_list().get(pk=customer.pk)).data)

    @extend_schema(
        responses=CustomerDeviceSerializer(many=True),
        summary="The customer's devices, certificates and next-test due dates",
    )
    @action(detail=True, methods=["get"], url_path="devices")
    def devices(self, request, pk=None):
        """A page of the customer's devices (``count``, ``next``, ``previous``, ``results``),
        as every list of the API and as the schema declares."""
        rows = selectors.customer_devices(customer=self.get_object(), today=timezone.localdate())
        # the paginator takes any sequence; drf-stubs ask for a QuerySet
        page: list[Any] | None = self.paginate_queryset(rows)  # type: ignore[arg-type]
        return self.get_paginated_response(CustomerDeviceSerializer(page, many=True).data)
