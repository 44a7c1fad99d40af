"""Managers' statistics pages: the dashboard, a batch, a device, and their CSV/XLSX exports.

Managers, auditors and administrators read them; nobody else reaches them (QA roles get 403).
Each page and its export are built from one selector call, so the file holds the page's
numbers.
"""

from __future__ import annotations

from typing import cast

from django import forms
from django.core.exceptions import ValidationError
from django.core.paginator import Paginator
from django.http import Http404, HttpResponse, HttpResponseBadRequest
from django.shortcuts import redirect
from django.urls import reverse
from django.utils import timezone
from django.utils.html import format_html_join
from django.utils.translation import gettext as _
from django.views.generic import TemplateView

from dynerr_web.core.permissions import RoleRequiredMixin, role_required
from dynerr_web.core.roles import LEADS, MANAGEMENT, STATS_READERS, has_role

from . import exports, plots, selectors, services
from .filters import StatsFilter, StatsFilterForm
from .models import Disposition

#: Batches per page of the dashboard's batch table (the exports hold every batch).
BATCHES_PER_PAGE = 50

#: Non-conformances: QA leads set the disposition; managers and auditors read.
NC_READERS = tuple(dict.fromkeys(LEADS + MANAGEMENT))

__all__ = [
    "BatchStatsView",
    "DashboardView",
    "DeviceStatsView",
    "NonConformanceDetailView",
    "NonConformanceListView",
    "batch_export",
    "dashboard_export",
    "device_export",
]

_FORMATS = {
    "csv": ("text/csv; charset=utf-8", exports.to_csv),
    "xlsx": ("application/vnd.openxmlformats-officedocument.spreadsheetml.sheet", exports.to_xlsx),
}


def _filter_from(request) -> tuple[StatsFilterForm, StatsFilter | None]:
    """The bound filter form and its filter (None when the form has errors)."""
    form = StatsFilterForm(request.GET or None)
    if not form.is_bound:
        return form, StatsFilter()
    return form, form.to_filter() if form.is_valid() else None


def _filter_bar(form: StatsFilterForm) -> list[dict]:
    """The filter form's fields with their options, for the page's own filter bar.

    Rendered from plain strings: Django's select widgets render one sub-template per option,
    which costs more than every figure on the page with a few hundred batches.
    """
    data = form.data if form.is_bound else {}
    out = []
    for name, field in form.fields.items():
        current = str(data.get(name) or "")
        item = {"name": name, "label": field.label, "value": current, "id": f"id_{name}"}
        if isinstance(field, forms.ModelChoiceField):
            assert field.queryset is not None  # every model field of the filter has its rows
            options = [("", str(field.empty_label), current == "")] + [
                (str(obj.pk), field.label_from_instance(obj), str(obj.pk) == current)
                for obj in field.queryset
            ]
            # The <option> elements joined here, escaped as the template would: one template
            # loop per option cost more than the figures with a thousand batches.
            item["options"] = format_html_join(
                "",
                '<option value="{}"{}>{}</option>',
                (
                    (value, " selected" if selected else "", label)
                    for value, label, selected in options
                ),
            )
        out.append(item)
    return out


def _filter_labels(form: StatsFilterForm) -> dict[str, str]:
    if not form.is_bound or not form.is_valid():
        return {}
    return {name: str(v) for name, v in form.cleaned_data.items() if v not in (None, "")}


def _download(tables, fmt: str, stem: str) -> HttpResponse:
    if fmt not in _FORMATS:
        raise Http404(_("Unknown export format."))
    content_type, writer = _FORMATS[fmt]
    resp = HttpResponse(writer(tables), content_type=content_type)
    stamp = timezone.now().strftime("%Y%m%d-%H%M")
    resp["Content-Disposition"] = f'attachment; filename="{stem}-{stamp}.{fmt}"'
    return resp


class DashboardView(RoleRequiredMixin, TemplateView):
    """``/stats/``: pass rates, σ distribution, control chart, capability, benches, failures."""

    template_name = "stats/dashboard.html"
    read_roles = STATS_READERS

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        form, f = _filter_from(self.request)
        dash = selectors.dashboard(f) if f is not None else None
        # The filters without the batch table's page: what the exports and links carry.
        params = self.request.GET.copy()
        params.pop("page", None)
        ctx.update(
            filter_form=form,
            filter_bar=_filter_bar(form),
            dash=dash,
            query=params.urlencode(),
            nonconformances=selectors.nonconformances(open_only=True, limit=20),
        )
        if dash is not None:
            tables = {t.key: t for t in exports.dashboard_tables(dash)}
            ctx.update(
                plot_data=plots.dashboard_plot_data(dash),
                # Capability is computed per group in the same order as the groups.
                group_rows=list(zip(dash.summary.groups, dash.capability, strict=True)),
                histogram_rows=tables["histogram"].rows,
                # The batch table a page at a time (``?page=``, the filters kept in the links).
                batch_page=Paginator(dash.batches, BATCHES_PER_PAGE).get_page(
                    self.request.GET.get("page")
                ),
                # /stats/batches/<id>/ for each of a few hundred rows, without a reverse() each.
                stats_root=reverse("stats:dashboard"),
            )
        return ctx


class BatchStatsView(RoleRequiredMixin, TemplateView):
    """``/stats/batches/<id>/``: every device of a batch with its latest result and verdict."""

    template_name = "stats/batch.html"
    read_roles = STATS_READERS

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        detail = selectors.batch_detail(kwargs["pk"])
        ctx.update(
            detail=detail,
            batch=detail.batch,
            plot_data=plots.batch_plot_data(detail),
            nonconformances=selectors.nonconformances(batch_id=detail.batch.pk),
        )
        return ctx


class DeviceStatsView(RoleRequiredMixin, TemplateView):
    """``/stats/devices/<id>/``: a device's history of runs and certificates."""

    template_name = "stats/device.html"
    read_roles = STATS_READERS

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        history = selectors.device_history(kwargs["pk"])
        ctx.update(
            history=history, device=history.device, plot_data=plots.device_plot_data(history)
        )
        return ctx


class DispositionForm(forms.Form):
    disposition = forms.ChoiceField(
        label=_("Disposition"), choices=[c for c in Disposition.choices if c[0] != Disposition.OPEN]
    )
    reason = forms.CharField(
        label=_("Reason"), max_length=2000, widget=forms.Textarea(attrs={"rows": 3})
    )


class NonConformanceListView(RoleRequiredMixin, TemplateView):
    """``/stats/nonconformances/``: batches a control-chart run rule signalled."""

    template_name = "stats/nonconformance_list.html"
    read_roles = NC_READERS

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["nonconformances"] = selectors.nonconformances(
            open_only=self.request.GET.get("open") == "1"
        )
        return ctx


class NonConformanceDetailView(RoleRequiredMixin, TemplateView):
    """``/stats/nonconformances/<id>/``: the record; QA leads post its disposition."""

    template_name = "stats/nonconformance_detail.html"
    read_roles = NC_READERS
    write_roles = LEADS

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        nc = selectors.nonconformance(kwargs["pk"])
        ctx.update(
            nc=nc,
            form=kwargs.get("form") or DispositionForm(),
            can_dispose=has_role(self.request.user, LEADS),
        )
        return ctx

    def post(self, request, *args, **kwargs):
        form = DispositionForm(request.POST)
        if form.is_valid():
            try:
                services.nonconformance_dispose(
                    nonconformance=selectors.nonconformance(kwargs["pk"]),
                    disposition=form.cleaned_data["disposition"],
                    reason=form.cleaned_data["reason"],
                    user=request.user,
                )
            except ValidationError as e:
                for field, errors in e.message_dict.items():
                    form.add_error(
                        "reason"
                        if field == "disposition_reason"
                        else field
                        if field in form.fields
                        else None,
                        errors,
                    )
            else:
                return redirect("stats:nonconformance", pk=kwargs["pk"])
        return self.render_to_response(self.get_context_data(form=form, **kwargs))


@role_required(read=STATS_READERS)
def dashboard_export(request, fmt: str):
    """The dashboard's tables for the same filter, as CSV or XLSX."""
    form, f = _filter_from(request)
    if f is None:
        return HttpResponseBadRequest(
            # an ErrorList iterates over its messages (str)
            "; ".join(f"{k}: {' '.join(cast('list[str]', v))}" for k, v in form.errors.items()),
            content_type="text/plain; charset=utf-8",
        )
    tables = exports.dashboard_tables(
        selectors.dashboard(f), labels=_filter_labels(form), devices=selectors.device_rows(f)
    )
    return _download(tables, fmt, "dynerr-stats")


@role_required(read=STATS_READERS)
def batch_export(request, pk: int, fmt: str):
    detail = selectors.batch_detail(pk)
    return _download(exports.batch_tables(detail), fmt, f"dynerr-batch-{detail.batch.code}")


@role_required(read=STATS_READERS)
def device_export(request, pk: int, fmt: str):
    history = selectors.device_history(pk)
    return _download(exports.device_tables(history), fmt, f"dynerr-device-{history.device.serial}")
