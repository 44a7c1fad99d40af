"""Reads for device types, models, batches and devices (constant query counts per page)."""

from __future__ import annotations

import calendar
import datetime as dt
from dataclasses import dataclass
from typing import cast

from django.db.models import Count, Prefetch, Q, QuerySet
from django.utils import timezone

from dynerr_web.core.relations import reverse_model

from .models import Customer, Device, DeviceModel, DeviceType, ProductionBatch

__all__ = [
    "CustomerDevice",
    "add_months",
    "batch_get",
    "batch_list",
    "customer_devices",
    "customer_get",
    "customer_list",
    "device_get",
    "device_list",
    "device_model_get",
    "device_model_list",
    "device_type_list",
]


def device_type_list() -> QuerySet[DeviceType]:
    return DeviceType.objects.annotate(n_models=Count("models")).order_by("name")


def device_model_list(*, filters: dict | None = None) -> QuerySet[DeviceModel]:
    """Models with their type and device counts. Filters: ``device_type`` (id), ``kind``, ``q``."""
    f = filters or {}
    qs = DeviceModel.objects.select_related("device_type").annotate(n_devices=Count("devices"))
    if f.get("device_type"):
        qs = qs.filter(device_type_id=f["device_type"])
    if f.get("kind"):
        qs = qs.filter(device_type__kind=f["kind"])
    if f.get("q"):
        qs = qs.filter(Q(name__icontains=f["q"]) | Q(manufacturer__icontains=f["q"]))
    return qs.order_by("manufacturer", "name")


def device_model_get(*, model_id: int) -> DeviceModel:
    return DeviceModel.objects.select_related("device_type").get(pk=model_id)


def batch_list(*, filters: dict | None = None) -> QuerySet[ProductionBatch]:
    """Batches with their model and device count. Filters: ``device_model`` (id), ``q``."""
    f = filters or {}
    qs = ProductionBatch.objects.select_related(
        "device_model", "device_model__device_type"
    ).annotate(n_devices=Count("devices"))
    if f.get("device_model"):
        qs = qs.filter(device_model_id=f["device_model"])
    if f.get("q"):
        qs = qs.filter(code__icontains=f["q"])
    return qs.order_by("-produced_on", "code")


def batch_get(*, batch_id: int) -> ProductionBatch:
    """A batch with its devices (each with its model) prefetched."""
    devices = Device.objects.select_related("device_model").order_by("serial")
    return (
        ProductionBatch.objects.select_related("device_model", "device_model__device_type")
        .prefetch_related(Prefetch("devices", queryset=devices))
        .get(pk=batch_id)
    )


def device_list(*, filters: dict | None = None) -> QuerySet[Device]:
    """Devices with model, type and batch. Filters: ``device_model``, ``batch``,
    ``device_type`` (ids), ``serial`` (exact), ``q`` (serial contains)."""
    f = filters or {}
    qs = Device.objects.select_related("device_model", "device_model__device_type", "batch")
    for key in ("device_model", "batch"):
        if f.get(key):
            qs = qs.filter(**{f"{key}_id": f[key]})
    if f.get("device_type"):
        qs = qs.filter(device_model__device_type_id=f["device_type"])
    if f.get("serial"):
        qs = qs.filter(serial=f["serial"])
    if f.get("q"):
        qs = qs.filter(serial__icontains=f["q"])
    return qs.order_by("device_model__manufacturer", "device_model__name", "serial")


def device_get(*, device_id: int) -> Device:
    return Device.objects.select_related("device_model", "device_model__device_type", "batch").get(
        pk=device_id
    )


# ---- customers -----------------------------------------------------------------------------


def customer_list(*, filters: dict | None = None) -> QuerySet[Customer]:
    """Customers with their device and batch counts. Filters: ``q`` (name or contact),
    ``active`` (bool)."""
    f = filters or {}
    qs = Customer.objects.annotate(
        n_devices=Count("devices", distinct=True), n_batches=Count("batches", distinct=True)
    )
    if f.get("q"):
        qs = qs.filter(Q(name__icontains=f["q"]) | Q(contact_name__icontains=f["q"]))
    if f.get("active") is not None:
        qs = qs.filter(active=f["active"])
    return qs.order_by("name")


def customer_get(*, pk: int) -> Customer:
    return Customer.objects.get(pk=pk)


def add_months(day: dt.date, months: int) -> dt.date:
    """``day`` plus ``months`` calendar months (clamped to the month's last day)."""
    m = day.month - 1 + months
    year, month = day.year + m // 12, m % 12 + 1
    return dt.date(year, month, min(day.day, calendar.monthrange(year, month)[1]))


def next_test_due(issued_on: dt.date | None, months: int | None) -> dt.date | None:
    """The date a device is due for its next test: its latest issued certificate's date plus
    its model's ``retest_interval_months`` (None without either). The customer's page and
    the batch labels give the same date."""
    return add_months(issued_on, months) if issued_on and months else None


def label_calibrations(*, devices) -> dict[int, tuple[str, dt.date | None, dt.date | None]]:
    """For each device with an issued certificate: ``(number, calibration date, due date)`` of
    its latest one — the date it was issued and :func:`next_test_due`. One query."""
    Certificate = reverse_model(reverse_model(Device, "bench_runs"), "certificates")
    by_pk = {d.pk: d for d in devices}
    out: dict[int, tuple[str, dt.date | None, dt.date | None]] = {}
    for c in (
        Certificate.objects.filter(run__device__in=list(by_pk), state=Certificate.State.ISSUED)
        .select_related("run")
        .order_by("-issued_at", "-pk")
    ):
        d = by_pk[c.run.device_id]
        if d.pk in out:
            continue
        issued = timezone.localdate(c.issued_at) if c.issued_at else None
        out[d.pk] = (c.number, issued, next_test_due(issued, d.device_model.retest_interval_months))
    return out


@dataclass(frozen=True)
class CustomerDevice:
    """A device of a customer with its certificates and the due date of its next test."""

    device: Device
    order_reference: str
    certificates: tuple
    latest: object | None  # the latest issued certificate
    due: dt.date | None
    overdue: bool


def customer_devices(*, customer: Customer, today: dt.date) -> list[CustomerDevice]:
    """The devices ordered by ``customer`` (their own or through their batch), each with its
    certificates (newest first) and its next test due date: the latest issued certificate's
    date plus the model's ``retest_interval_months``. Three queries whatever the count."""
    # Certification is above the registry: its model through the reverse relations
    # (device → bench_runs → certificates), not an import.
    Certificate = reverse_model(reverse_model(Device, "bench_runs"), "certificates")
    devices = list(
        Device.objects.select_related("device_model__device_type", "batch", "customer")
        .filter(Q(customer=customer) | Q(customer__isnull=True, batch__customer=customer))
        .order_by("device_model__manufacturer", "device_model__name", "serial")
    )
    certs: dict[int, list] = {}
    for c in (
        Certificate.objects.filter(run__device__in=[d.pk for d in devices])
        .filter(state__in=[Certificate.State.ISSUED, Certificate.State.REVOKED])
        .select_related("run")
        .order_by("-issued_at", "-pk")
    ):
        certs.setdefault(c.run.device_id, []).append(c)
    out = []
    for d in devices:
        own = certs.get(d.pk, [])
        latest = next((c for c in own if c.state == Certificate.State.ISSUED), None)
        months = d.device_model.retest_interval_months
        due = next_test_due(
            latest.issued_at.date() if latest is not None and latest.issued_at else None, months
        )
        order = d.order_reference or (
            cast(ProductionBatch, d.batch).order_reference if d.batch_id else ""
        )
        out.append(
            CustomerDevice(
                device=d,
                order_reference=order,
                certificates=tuple(own),
                latest=latest,
                due=due,
                overdue=due is not None and due < today,
            )
        )
    return out
