"""Device and production-batch pages: lists with filters, a device's test history, a batch's
devices with their latest σ. Read-only for every role (devices are registered in the admin or
through the API)."""

from __future__ import annotations

from django.contrib import messages
from django.core.exceptions import ValidationError
from django.core.paginator import Paginator
from django.db.models import Count, OuterRef, Q, Subquery
from django.http import Http404
from django.shortcuts import redirect, render
from django.utils import timezone
from django.utils.translation import gettext as _
from django.views import View

from dynerr_web.benchruns.models import BenchRun, Status
from dynerr_web.core.permissions import RoleRequiredMixin
from dynerr_web.core.roles import ADMIN, AUDITOR, EVERYONE, LEADS, MANAGER, QA_LEAD
from dynerr_web.core.views import FilteredListView, RoleDetailView, apply_service_errors

from . import selectors, services
from .forms import (
    BatchFilterForm,
    CustomerAssignForm,
    CustomerFilterForm,
    CustomerForm,
    DeviceFilterForm,
)
from .models import Customer, Device, ProductionBatch

__all__ = ["BatchDetailView", "BatchListView", "CustomerAssignView", "CustomerDetailView",
           "CustomerEditView", "CustomerListView", "DeviceDetailView", "DeviceListView"]

# Customers' names and contacts: the leads manage them, managers and auditors read.
CUSTOMER_READERS = (QA_LEAD, MANAGER, AUDITOR, ADMIN)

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


# ---- customers -----------------------------------------------------------------------------

class CustomerListView(FilteredListView):
    read_roles = CUSTOMER_READERS
    write_roles = LEADS
    template_name = "devices/customer_list.html"
    context_object_name = "customers"
    filter_form_class = CustomerFilterForm

    def base_queryset(self):
        return selectors.customer_list()

    def filter(self, qs, data: dict):
        if data.get("q"):
            qs = qs.filter(Q(name__icontains=data["q"]) | Q(contact_name__icontains=data["q"]))
        return qs


class CustomerDetailView(RoleDetailView):
    """A customer: contact, its devices with their certificates and next-test due dates."""

    read_roles = CUSTOMER_READERS
    write_roles = LEADS
    template_name = "devices/customer_detail.html"
    context_object_name = "customer"
    queryset = Customer.objects.all()

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        today = timezone.localdate()
        ctx["rows"] = selectors.customer_devices(customer=self.object, today=today)
        ctx["batches"] = list(self.object.batches.select_related("device_model")
                              .order_by("code"))
        ctx["today"] = today
        if ctx["can_write"]:
            ctx["assign_form"] = kwargs.get("assign_form") or CustomerAssignForm()
        return ctx


class CustomerEditView(RoleRequiredMixin, View):
    """New customer (no pk) or edit one; QA leads."""

    read_roles = LEADS
    write_roles = LEADS

    def _customer(self, pk):
        if pk is None:
            return None
        try:
            return selectors.customer_get(pk=pk)
        except Customer.DoesNotExist:
            raise Http404 from None

    def get(self, request, pk: int | None = None):
        customer = self._customer(pk)
        return render(request, "devices/customer_form.html",
                      {"form": CustomerForm(instance=customer), "customer": customer})

    def post(self, request, pk: int | None = None):
        customer = self._customer(pk)
        form = CustomerForm(request.POST, instance=customer)
        if form.is_valid():
            d = {k: form.cleaned_data[k] for k in services.CUSTOMER_FIELDS}
            try:
                if customer is None:
                    customer = services.customer_create(user=request.user, **d)
                else:
                    customer = services.customer_update(customer=customer, user=request.user,
                                                        reason=form.cleaned_data["reason"],
                                                        **d)
            except ValidationError as exc:
                apply_service_errors(form, exc)
            else:
                messages.success(request, _("Customer “%(n)s” saved.") % {"n": customer.name})
                return redirect("devices:customer_detail", pk=customer.pk)
        return render(request, "devices/customer_form.html",
                      {"form": form, "customer": self._customer(pk)}, status=400)


class CustomerAssignView(RoleRequiredMixin, View):
    """``POST batch|device, order_reference`` → that batch or device is this customer's."""

    read_roles = LEADS
    write_roles = LEADS

    def post(self, request, pk: int):
        try:
            customer = selectors.customer_get(pk=pk)
        except Customer.DoesNotExist:
            raise Http404 from None
        form = CustomerAssignForm(request.POST)
        if form.is_valid():
            d = form.cleaned_data
            try:
                services.customer_assign(
                    customer=customer, user=request.user,
                    batches=[d["batch"]] if d.get("batch") else [],
                    devices=[d["device"]] if d.get("device") else [],
                    order_reference=d["order_reference"])
            except ValidationError as exc:
                apply_service_errors(form, exc)
            else:
                messages.success(request, _("Assigned to %(n)s.") % {"n": customer.name})
                return redirect("devices:customer_detail", pk=pk)
        view = CustomerDetailView()
        view.setup(request, pk=pk)
        view.object = customer
        ctx = view.get_context_data(object=customer, assign_form=form)
        return render(request, "devices/customer_detail.html", ctx, status=400)
