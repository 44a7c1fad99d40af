"""Device and production-batch pages: lists with filters, a device's test history, a batch's
devices with their latest σ (every role reads them); the registry forms — create and edit a
device model, a batch, a device — a batch's serial import (CSV/XLSX, previewed with per-row
errors) for the QA leads, and a batch's QR sticker sheet for QA staff."""

from __future__ import annotations

from django.contrib import messages
from django.core import signing
from django.core.exceptions import ValidationError
from django.core.paginator import Paginator
from django.db.models import Count, OuterRef, Q, Subquery
from django.http import Http404, HttpResponse, HttpResponseRedirect
from django.shortcuts import get_object_or_404, redirect, render
from django.urls import reverse
from django.utils import timezone
from django.utils.translation import gettext as _
from django.views import View
from django.views.generic import FormView

from dynerr_web.core import pages
from dynerr_web.core.jobs import Status
from dynerr_web.core.permissions import RoleRequiredMixin, role_required
from dynerr_web.core.relations import reverse_model
from dynerr_web.core.roles import ADMIN, AUDITOR, EVERYONE, LEADS, MANAGER, QA, QA_LEAD
from dynerr_web.core.views import (
    FilteredListView,
    RegistryFormView,
    RoleDetailView,
    RoleViewMixin,
    apply_service_errors,
)

from . import imports, selectors, services
from .forms import (
    BatchFilterForm,
    BatchForm,
    CustomerAssignForm,
    CustomerFilterForm,
    CustomerForm,
    DeviceFilterForm,
    DeviceForm,
    DeviceModelForm,
    SerialImportConfirmForm,
    SerialImportForm,
)
from .labels import render_labels_pdf
from .models import Customer, Device, DeviceModel, ProductionBatch

__all__ = [
    "BatchCreateView",
    "BatchDetailView",
    "BatchEditView",
    "BatchImportView",
    "BatchListView",
    "CustomerAssignView",
    "CustomerDetailView",
    "CustomerEditView",
    "CustomerListView",
    "DeviceCreateView",
    "DeviceDetailView",
    "DeviceEditView",
    "DeviceListView",
    "DeviceModelCreateView",
    "DeviceModelEditView",
    "DeviceModelListView",
    "batch_labels_pdf",
]

# Customers' names and contacts: the leads manage them, managers and auditors read.
CUSTOMER_READERS = (QA_LEAD, MANAGER, AUDITOR, ADMIN)

RUNS_PER_PAGE = 25


def _latest_done(field: str):
    """Subquery: ``field`` of the device's most recent finished run."""
    # Through the reverse relation: benchruns is above devices, so no import of BenchRun.
    runs = reverse_model(Device, "bench_runs").objects.filter(
        device=OuterRef("pk"), status=Status.DONE
    )
    return Subquery(runs.order_by("-tested_at", "-pk").values(field)[:1])


def _devices_with_latest():
    return Device.objects.select_related("device_model__device_type", "batch").annotate(
        n_runs=Count("bench_runs", distinct=True),
        latest_sigma=_latest_done("sigma_deg"),
        latest_mean=_latest_done("mean_deg"),
        latest_run_id=_latest_done("pk"),
        latest_tested_at=_latest_done("tested_at"),
        latest_motion_valid=_latest_done("motion_valid"),
    )


class DeviceListView(FilteredListView):
    read_roles = EVERYONE
    template_name = "devices/device_list.html"
    context_object_name = "devices"
    filter_form_class = DeviceFilterForm
    sort_fields = {
        "serial": "serial",
        "model": "device_model__name",
        "batch": "batch__code",
        "firmware": "firmware",
        "runs": "n_runs",
        "sigma": "latest_sigma",
        "tested": "latest_tested_at",
    }

    def base_queryset(self):
        return _devices_with_latest().order_by(
            "device_model__manufacturer", "device_model__name", "serial"
        )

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
        runs = device.bench_runs.select_related(
            "device__device_model", "bench", "program", "profile", "operator"
        ).order_by("-tested_at", "-pk")
        page = Paginator(runs, RUNS_PER_PAGE).get_page(self.request.GET.get("page"))
        ctx["page_obj"] = page
        ctx["runs"] = page.object_list
        ctx["series"] = list(
            device.deterministic_series.select_related("bench").order_by("-tested_at")[:20]
        )
        ctx["sea_trials"] = list(
            device.sea_trials.select_related("profile").order_by("-trial_date")[:20]
        )
        # Certification lists the device's certificates (core.pages).
        ctx.update(pages.page_context("devices.device_detail", device=device))
        ctx["stats"] = runs.aggregate(
            n=Count("pk"),
            n_done=Count("pk", filter=Q(status=Status.DONE)),
            n_failed=Count("pk", filter=Q(status=Status.FAILED)),
        )
        return ctx


class BatchListView(FilteredListView):
    read_roles = EVERYONE
    template_name = "devices/batch_list.html"
    context_object_name = "batches"
    filter_form_class = BatchFilterForm
    sort_fields = {
        "batch": "code",
        "model": "device_model__name",
        "produced": "produced_on",
        "devices": "n_devices",
        "tested": "n_tested",
    }

    def base_queryset(self):
        return (
            ProductionBatch.objects.select_related("device_model__device_type")
            .annotate(
                n_devices=Count("devices", distinct=True),
                n_tested=Count(
                    "devices", distinct=True, filter=Q(devices__bench_runs__status=Status.DONE)
                ),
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
            n_tested=Count("pk", distinct=True, filter=Q(bench_runs__status=Status.DONE)),
        )
        return ctx


# ---- registry: create and edit (QA leads) ----------------------------------------------------


class DeviceCreateView(RegistryFormView):
    form_class = DeviceForm
    prefill = ("device_model", "batch")

    def get_heading(self):
        return _("Register a device")

    def cancel_url(self):
        return reverse("devices:device_list")

    def breadcrumbs(self):
        return [(reverse("devices:device_list"), _("Devices"))]

    def save(self, data, *, reason):
        return services.device_create(user=self.request.user, **data)

    def done_url(self, obj):
        return reverse("devices:device_detail", args=[obj.pk])


class DeviceEditView(RegistryFormView):
    """``/devices/<pk>/edit/``: a device's batch, firmware and reception date — also how the
    wrong device data of a revoked certificate is corrected before its replacement."""

    form_class = DeviceForm
    editing = True

    def get_object(self):
        return get_object_or_404(
            Device.objects.select_related("device_model", "batch"), pk=self.kwargs["pk"]
        )

    def get_form_kwargs(self):
        kw = super().get_form_kwargs()
        kw["device"] = self.object
        return kw

    def initial_from(self, obj):
        return {"batch": obj.batch_id, "firmware": obj.firmware, "received_on": obj.received_on}

    def get_heading(self):
        return _("Edit device %(device)s") % {"device": self.object}

    def cancel_url(self):
        return reverse("devices:device_detail", args=[self.object.pk])

    def breadcrumbs(self):
        return [
            (reverse("devices:device_list"), _("Devices")),
            (self.cancel_url(), str(self.object)),
        ]

    def save(self, data, *, reason):
        return services.device_update(
            device=self.object, user=self.request.user, reason=reason, **data
        )

    def done_url(self, obj):
        return reverse("devices:device_detail", args=[obj.pk])


class BatchCreateView(RegistryFormView):
    form_class = BatchForm
    prefill = ("device_model",)

    def get_heading(self):
        return _("New production batch")

    def cancel_url(self):
        return reverse("devices:batch_list")

    def breadcrumbs(self):
        return [(reverse("devices:batch_list"), _("Production batches"))]

    def save(self, data, *, reason):
        return services.batch_create(user=self.request.user, **data)

    def done_url(self, obj):
        return reverse("devices:batch_detail", args=[obj.pk])


class BatchEditView(RegistryFormView):
    form_class = BatchForm
    editing = True

    def get_object(self):
        return get_object_or_404(
            ProductionBatch.objects.select_related("device_model"), pk=self.kwargs["pk"]
        )

    def initial_from(self, obj):
        return {"code": obj.code, "produced_on": obj.produced_on, "notes": obj.notes}

    def get_heading(self):
        return _("Edit batch %(batch)s") % {"batch": self.object.code}

    def cancel_url(self):
        return reverse("devices:batch_detail", args=[self.object.pk])

    def breadcrumbs(self):
        return [
            (reverse("devices:batch_list"), _("Production batches")),
            (self.cancel_url(), self.object.code),
        ]

    def save(self, data, *, reason):
        return services.batch_update(
            batch=self.object, user=self.request.user, reason=reason, **data
        )

    def done_url(self, obj):
        return reverse("devices:batch_detail", args=[obj.pk])


class DeviceModelListView(FilteredListView):
    read_roles = EVERYONE
    template_name = "devices/model_list.html"
    context_object_name = "device_models"
    sort_fields = {
        "model": "name",
        "manufacturer": "manufacturer",
        "type": "device_type__name",
        "batches": "n_batches",
        "devices": "n_devices",
    }

    def base_queryset(self):
        return (
            DeviceModel.objects.select_related("device_type")
            .annotate(
                n_devices=Count("devices", distinct=True), n_batches=Count("batches", distinct=True)
            )
            .order_by("manufacturer", "name")
        )


class DeviceModelCreateView(RegistryFormView):
    form_class = DeviceModelForm

    def get_heading(self):
        return _("New device model")

    def cancel_url(self):
        return reverse("devices:model_list")

    def breadcrumbs(self):
        return [(reverse("devices:model_list"), _("Device models"))]

    def save(self, data, *, reason):
        return services.device_model_create(user=self.request.user, **data)

    def done_url(self, obj):
        return reverse("devices:model_list")


class DeviceModelEditView(RegistryFormView):
    form_class = DeviceModelForm
    editing = True

    def get_object(self):
        return get_object_or_404(
            DeviceModel.objects.select_related("device_type"), pk=self.kwargs["pk"]
        )

    def initial_from(self, obj):
        return {
            "manufacturer": obj.manufacturer,
            "name": obj.name,
            "description": obj.description,
            "resolution_deg": obj.resolution_deg,
            "control_rules": obj.control_rules,
        }

    def get_heading(self):
        return _("Edit device model %(model)s") % {"model": self.object}

    def cancel_url(self):
        return reverse("devices:model_list")

    def breadcrumbs(self):
        return [(reverse("devices:model_list"), _("Device models"))]

    def save(self, data, *, reason):
        return services.device_model_update(
            device_model=self.object, user=self.request.user, reason=reason, **data
        )

    def done_url(self, obj):
        return reverse("devices:model_list")


# ---- a batch's serial import and labels ------------------------------------------------------

_IMPORT_SALT = "dynerr.devices.serial-import"


class BatchImportView(RoleViewMixin, FormView):
    """Upload a spreadsheet → a preview of every row with its errors → confirm (all rows valid)
    → the devices are registered in the batch, each insert audited."""

    read_roles = LEADS
    write_roles = LEADS
    template_name = "devices/batch_import.html"
    form_class = SerialImportForm

    def dispatch(self, request, *args, **kwargs):
        self.batch = get_object_or_404(
            ProductionBatch.objects.select_related("device_model"), pk=kwargs["pk"]
        )
        return super().dispatch(request, *args, **kwargs)

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["batch"] = self.batch
        return ctx

    def post(self, request, *args, **kwargs):
        if "payload" in request.POST:
            return self.confirm(SerialImportConfirmForm(request.POST))
        return super().post(request, *args, **kwargs)

    def form_valid(self, form):
        upload = form.cleaned_data["file"]
        try:
            rows = imports.read_rows(upload.read(), name=upload.name)
        except ValidationError as err:
            apply_service_errors(form, err)
            return self.form_invalid(form)
        imports.check_rows(rows, device_model=self.batch.device_model)
        n_bad = sum(1 for r in rows if r.errors)
        payload = signing.dumps(
            {"batch": self.batch.pk, "rows": [r.to_dict() for r in rows]},
            salt=_IMPORT_SALT,
            compress=True,
        )
        ctx = self.get_context_data(
            form=form,
            rows=rows,
            n_bad=n_bad,
            file_name=upload.name,
            confirm_form=SerialImportConfirmForm(initial={"payload": payload})
            if not n_bad
            else None,
        )
        return render(self.request, self.template_name, ctx)

    def confirm(self, confirm_form):
        def refused(messages_):
            return self.render_to_response(self.get_context_data(import_errors=messages_))

        try:
            if not confirm_form.is_valid():
                raise signing.BadSignature
            data = signing.loads(
                confirm_form.cleaned_data["payload"], salt=_IMPORT_SALT, max_age=3600
            )
            if data.get("batch") != self.batch.pk:
                raise signing.BadSignature
        except signing.BadSignature:
            return refused([_("The preview has expired or was altered; upload the file again.")])
        rows = [imports.ImportRow.from_dict(d) for d in data["rows"]]
        try:
            created = services.batch_import_serials(
                batch=self.batch, rows=rows, user=self.request.user
            )
        except ValidationError as err:
            return refused([*err.messages, _("Nothing was imported.")])
        messages.success(
            self.request,
            _("%(n)d devices registered in batch %(batch)s.")
            % {"n": len(created), "batch": self.batch.code},
        )
        return HttpResponseRedirect(reverse("devices:batch_detail", args=[self.batch.pk]))


def _labels_response(request, batch):
    devices = list(
        Device.objects.filter(batch=batch).select_related("device_model").order_by("serial")
    )
    calibrations = selectors.label_calibrations(devices=devices)
    labels = []
    for d in devices:
        number, on, due = calibrations.get(d.pk, ("", None, None))
        labels.append(
            {
                "url": request.build_absolute_uri(reverse("devices:device_detail", args=[d.pk])),
                "serial": d.serial,
                "model": str(d.device_model),
                "batch": batch.code,
                "certificate": number,
                "calibrated_on": on.isoformat() if on else "",
                "due_on": due.isoformat() if due else "",
            }
        )
    pdf = render_labels_pdf(
        labels=labels, title=_("Labels of batch %(batch)s") % {"batch": batch.code}
    )
    resp = HttpResponse(pdf, content_type="application/pdf")
    resp["Content-Disposition"] = f'inline; filename="labels-{batch.pk}.pdf"'
    return resp


@role_required(read=QA)
def batch_labels_pdf(request, pk: int):
    """A batch's QR sticker sheet (A4, 3 × 8): each code opens the device's page."""
    batch = get_object_or_404(ProductionBatch, pk=pk)
    return _labels_response(request, batch)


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
        ctx["batches"] = list(self.object.batches.select_related("device_model").order_by("code"))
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
        return render(
            request,
            "devices/customer_form.html",
            {"form": CustomerForm(instance=customer), "customer": customer},
        )

    def post(self, request, pk: int | None = None):
        customer = self._customer(pk)
        form = CustomerForm(request.POST, instance=customer)
        if form.is_valid():
            d = {k: form.cleaned_data[k] for k in services.CUSTOMER_FIELDS}
            try:
                if customer is None:
                    customer = services.customer_create(user=request.user, **d)
                else:
                    customer = services.customer_update(
                        customer=customer,
                        user=request.user,
                        reason=form.cleaned_data["reason"],
                        **d,
                    )
            except ValidationError as exc:
                apply_service_errors(form, exc)
            else:
                messages.success(request, _("Customer “%(n)s” saved.") % {"n": customer.name})
                return redirect("devices:customer_detail", pk=customer.pk)
        return render(
            request,
            "devices/customer_form.html",
            {"form": form, "customer": self._customer(pk)},
            status=400,
        )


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
                    customer=customer,
                    user=request.user,
                    batches=[d["batch"]] if d.get("batch") else [],
                    devices=[d["device"]] if d.get("device") else [],
                    order_reference=d["order_reference"],
                )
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
