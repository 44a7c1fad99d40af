"""Type-test pages: a device's record (every planned test with its clause, status, result, U
and verdict), the upload of one planned test's record(s), a result with its figure, a device
model's plan and the settings of a planned test. Operators upload, leads make and edit plans,
managers and auditors read."""

from __future__ import annotations

from django.contrib import messages
from django.core.exceptions import ValidationError
from django.http import HttpResponseRedirect
from django.shortcuts import get_object_or_404
from django.urls import reverse
from django.utils.functional import cached_property
from django.utils.translation import gettext as _
from django.views.generic import FormView, TemplateView

from analysis.errors import AnalysisError
from dynerr_web.core import pages
from dynerr_web.core.roles import EVERYONE, LEADS, QA, has_role
from dynerr_web.core.views import RoleDetailView, RoleViewMixin, apply_service_errors
from dynerr_web.registry.models import Device, DeviceModel

from . import selectors, services
from .forms import PlanCreateForm, PlanItemAddForm, PlanItemForm, ResultUploadForm
from .kinds import kind_of
from .models import TypeTestPlan, TypeTestPlanItem, TypeTestResult

__all__ = [
    "DeviceRecordView",
    "PlanCreateView",
    "PlanDetailView",
    "PlanItemAddView",
    "PlanItemEditView",
    "ResultDetailView",
    "ResultUploadView",
]


class DeviceRecordView(RoleViewMixin, TemplateView):
    """The device's type test: each planned test with its clause, status and latest result."""

    read_roles = EVERYONE
    template_name = "typetests/record_detail.html"

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        device = get_object_or_404(
            Device.objects.select_related("device_model__device_type"), pk=kwargs["device_pk"]
        )
        record = selectors.record_of_device(device.pk)
        plan = record.plan if record else selectors.plan_of_model(device.device_model_id)
        rows = selectors.plan_rows(plan, record) if plan else []
        ctx.update(
            device=device,
            record=record,
            plan=plan,
            rows=rows,
            verdict=selectors.record_verdict(rows),
            can_upload=_has(self.request.user, QA),
            can_plan=_has(self.request.user, LEADS),
        )
        # what certification adds (the signed report's address), through the page registry
        ctx.update(pages.page_context("typetests.record", record=record, user=self.request.user))
        return ctx


def _has(user, roles) -> bool:
    return has_role(user, roles)


class PlanCreateView(RoleViewMixin, FormView):
    """A device model's plan, started with the tests of its type's kind."""

    read_roles = LEADS
    write_roles = LEADS
    template_name = "typetests/plan_form.html"
    form_class = PlanCreateForm

    # Looked up when first used, after the role check: a reader gets 403, not 404.
    @cached_property
    def device_model(self):
        return get_object_or_404(
            DeviceModel.objects.select_related("device_type"), pk=self.kwargs["model_pk"]
        )

    def get_initial(self):
        return {"name": _("Type test of %(m)s") % {"m": self.device_model}}

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["device_model"] = self.device_model
        ctx["planned"] = [
            kind_of(i["test"])
            for i in services.default_plan_items(self.device_model.device_type.kind)
        ]
        return ctx

    def form_valid(self, form):
        try:
            plan = services.type_test_plan_create(
                device_model=self.device_model,
                name=form.cleaned_data["name"],
                note=form.cleaned_data.get("note") or "",
                user=self.request.user,
            )
        except ValidationError as err:
            apply_service_errors(form, err)
            return self.form_invalid(form)
        messages.success(self.request, _("Plan %(p)s made.") % {"p": plan})
        return HttpResponseRedirect(reverse("typetests:plan_detail", args=[plan.pk]))


class PlanDetailView(RoleDetailView):
    read_roles = EVERYONE
    template_name = "typetests/plan_detail.html"
    context_object_name = "plan"

    def get_queryset(self):
        return TypeTestPlan.objects.select_related("device_model__device_type")

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["rows"] = selectors.plan_rows(self.object, None)
        ctx["can_plan"] = _has(self.request.user, LEADS)
        ctx["devices"] = list(self.object.device_model.devices.order_by("serial")[:50])
        return ctx


class PlanItemAddView(RoleViewMixin, FormView):
    """A test added at the end of the plan, with its kind's defaults; edited next."""

    read_roles = LEADS
    write_roles = LEADS
    template_name = "typetests/item_add.html"
    form_class = PlanItemAddForm

    @cached_property
    def plan(self):  # after the role check (a reader gets 403, not 404)
        return get_object_or_404(TypeTestPlan, pk=self.kwargs["pk"])

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["plan"] = self.plan
        return ctx

    def form_valid(self, form):
        try:
            item = services.type_test_plan_item_add(
                plan=self.plan, test=form.cleaned_data["test"], user=self.request.user
            )
        except ValidationError as err:
            apply_service_errors(form, err)
            return self.form_invalid(form)
        return HttpResponseRedirect(reverse("typetests:item_edit", args=[item.pk]))


class PlanItemEditView(RoleViewMixin, FormView):
    read_roles = LEADS
    write_roles = LEADS
    template_name = "typetests/item_form.html"
    form_class = PlanItemForm

    @cached_property
    def item(self):  # after the role check (a reader gets 403, not 404)
        return get_object_or_404(
            TypeTestPlanItem.objects.select_related("plan__device_model"), pk=self.kwargs["pk"]
        )

    def get_form_kwargs(self):
        kw = super().get_form_kwargs()
        kw["item"] = self.item
        return kw

    def get_initial(self):
        init = PlanItemForm.initial_of(self.item)
        form = PlanItemForm(item=self.item)
        for i, q in enumerate(form.quantities):
            if q in (self.item.limit_overrides or {}):
                init[f"limit_{i}"] = self.item.limit_overrides[q]
        return init

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["item"] = self.item
        ctx["sources"] = selectors.item_sources(self.item)
        return ctx

    def form_valid(self, form):
        try:
            services.type_test_plan_item_update(
                item=self.item,
                user=self.request.user,
                preset=form.cleaned_data["preset"],
                rule=form.cleaned_data["rule"],
                params=form.params(),
                limit_overrides=form.limit_overrides(),
                lab_clause=form.cleaned_data.get("lab_clause") or "",
                program=form.cleaned_data.get("program") or "",
            )
        except ValidationError as err:
            apply_service_errors(form, err)
            return self.form_invalid(form)
        messages.success(self.request, _("Planned test %(i)s saved.") % {"i": self.item})
        return HttpResponseRedirect(reverse("typetests:plan_detail", args=[self.item.plan_id]))


class ResultUploadView(RoleViewMixin, FormView):
    """The record(s) of one planned test: read, tested and kept, or refused with the reason."""

    read_roles = QA
    write_roles = QA
    template_name = "typetests/upload_form.html"
    form_class = ResultUploadForm

    @cached_property
    def device(self):  # after the role check (a reader gets 403, not 404)
        return get_object_or_404(
            Device.objects.select_related("device_model"), pk=self.kwargs["device_pk"]
        )

    @cached_property
    def item(self):
        return get_object_or_404(
            TypeTestPlanItem.objects.select_related("plan"),
            pk=self.kwargs["item_pk"],
            plan__device_model_id=self.device.device_model_id,
        )

    def get_form_kwargs(self):
        kw = super().get_form_kwargs()
        kw["item"] = self.item
        return kw

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx.update(
            device=self.device,
            item=self.item,
            kind=kind_of(self.item.test),
            sources=selectors.item_sources(self.item),
        )
        return ctx

    def form_valid(self, form):
        try:
            result = services.type_test_device_upload(
                device=self.device,
                item=self.item,
                files=[form.cleaned_data.get("log"), form.cleaned_data.get("log2")],
                user=self.request.user,
            )
        except (ValidationError, AnalysisError) as err:
            apply_service_errors(form, err)
            return self.form_invalid(form)
        messages.success(self.request, _("%(t)s tested.") % {"t": self.item.get_test_display()})
        return HttpResponseRedirect(reverse("typetests:result_detail", args=[result.pk]))


class ResultDetailView(RoleDetailView):
    read_roles = EVERYONE
    template_name = "typetests/result_detail.html"
    context_object_name = "result"

    def get_queryset(self):
        return TypeTestResult.objects.select_related(
            "record__device__device_model", "item__plan", "created_by"
        ).prefetch_related("file_links__raw_file")

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        res = self.object
        ctx["figure"] = res.figure
        ctx["figure_labels"] = selectors.figure_labels()
        ctx["sources"] = selectors.item_sources(res.item)
        ctx["parts"] = (res.result or {}).get("parts") or []
        ctx["files"] = list(res.file_links.all())
        return ctx
