"""Device and production-batch pages: lists with filters, a device's test history, a batch's
devices with their latest σ. Read-only for every role (devices are registered in the admin or
through the API)."""

from __future__ import annotations

from django.core.paginator import Paginator
from django.db.models import Count, OuterRef, Q, Subquery

from dynerr_web.benchruns.models import BenchRun, Status
from dynerr_web.core.roles import EVERYONE
from dynerr_web.core.views import FilteredListView, RoleDetailView

from .forms import BatchFilterForm, DeviceFilterForm
from .models import Device, ProductionBatch

__all__ = ["BatchDetailView", "BatchListView", "DeviceDetailView", "DeviceListView"]

RUNS_PER_PAGE = 25


def _latest_done(field: str):
    """Subquery: ``field`` of the device's most recent finished run."""
    runs = BenchRun.objects.filter(device=OuterRef("pk"), status=Status.DONE)
    return Subquery(runs.order_by("-tested_at", "-pk").values(field)[:1])


def _devices_with_latest():
    return (
        Device.objects.select_related("device_model__device_type", "batch")
        .annotate(
            n_runs=Count("bench_runs", distinct=True),
            latest_sigma=_latest_done("sigma_deg"),
            latest_mean=_latest_done("mean_deg"),
            latest_run_id=_latest_done("pk"),
            latest_tested_at=_latest_done("tested_at"),
            latest_motion_valid=_latest_done("motion_valid"),
        )
    )


class DeviceListView(FilteredListView):
    read_roles = EVERYONE
    template_name = "devices/device_list.html"
    context_object_name = "devices"
    filter_form_class = DeviceFilterForm

    def base_queryset(self):
        return _devices_with_latest().order_by("device_model__manufacturer",
                                               "device_model__name", "serial")

    def filter(self, qs, data):
        if data.get("q"):
            qs = qs.filter(serial__icontains=data["q"].strip())
        if data.get("device_model"):
            qs = qs.filter(device_model=data["device_model"])
        if data.get("batch"):
            qs = qs.filter(batch=data["batch"])
        if data.get("device_type"):
            qs = qs.filter(device_model__device_type=data["device_type"])
        return qs


class DeviceDetailView(RoleDetailView):
    read_roles = EVERYONE
    template_name = "devices/device_detail.html"
    context_object_name = "device"
    queryset = Device.objects.select_related("device_model__device_type", "batch")

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        device = self.object
        runs = (BenchRun.objects.filter(device=device)
                .select_related("device__device_model", "bench", "program", "profile",
                                "operator")
                .order_by("-tested_at", "-pk"))
        page = Paginator(runs, RUNS_PER_PAGE).get_page(self.request.GET.get("page"))
        ctx["page_obj"] = page
        ctx["runs"] = page.object_list
        ctx["series"] = list(device.deterministic_series.select_related("bench")
                             .order_by("-tested_at")[:20])
        ctx["sea_trials"] = list(device.sea_trials.select_related("profile")
                                 .order_by("-trial_date")[:20])
        from dynerr_web.certificates.selectors import certificates_of_device

        ctx["device_certificates"] = certificates_of_device(device_id=device.pk)
        ctx["stats"] = runs.aggregate(
            n=Count("pk"), n_done=Count("pk", filter=Q(status=Status.DONE)),
            n_failed=Count("pk", filter=Q(status=Status.FAILED)))
        return ctx


class BatchListView(FilteredListView):
    read_roles = EVERYONE
    template_name = "devices/batch_list.html"
    context_object_name = "batches"
    filter_form_class = BatchFilterForm

    def base_queryset(self):
        return (
            ProductionBatch.objects.select_related("device_model__device_type")
            .annotate(
                n_devices=Count("devices", distinct=True),
                n_tested=Count("devices", distinct=True,
                               filter=Q(devices__bench_runs__status=Status.DONE)),
            )
            .order_by("-produced_on", "code")
        )

    def filter(self, qs, data):
        if data.get("q"):
            qs = qs.filter(code__icontains=data["q"].strip())
        if data.get("device_model"):
            qs = qs.filter(device_model=data["device_model"])
        return qs


class BatchDetailView(RoleDetailView):
    read_roles = EVERYONE
    template_name = "devices/batch_detail.html"
    context_object_name = "batch"
    queryset = ProductionBatch.objects.select_related("device_model__device_type")

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        devices = _devices_with_latest().filter(batch=self.object).order_by("serial")
        page = Paginator(devices, 50).get_page(self.request.GET.get("page"))
        ctx["page_obj"] = page
        ctx["devices"] = page.object_list
        ctx["summary"] = Device.objects.filter(batch=self.object).aggregate(
            n=Count("pk", distinct=True),
            n_tested=Count("pk", distinct=True, filter=Q(bench_runs__status=Status.DONE)))
        return ctx
