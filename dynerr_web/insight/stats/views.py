"""Managers' statistics pages: the dashboard, a batch, a device, and their CSV/XLSX exports.

Managers, auditors and administrators read them; nobody else reaches them (QA roles get 403).
Each page and its export are built from one selector call, so the file holds the page's
numbers.
"""

from __future__ import annotations

import datetime as dt
import json
from typing import cast

from django import forms
from django.core.exceptions import ValidationError
from django.core.paginator import Paginator
from django.http import FileResponse, Http404, HttpResponse, HttpResponseBadRequest, JsonResponse
from django.shortcuts import get_object_or_404, redirect
from django.urls import reverse
from django.utils import timezone, translation
from django.utils.html import format_html_join
from django.utils.translation import gettext as _
from django.views.generic import TemplateView

from dynerr_web.core.jobs import Status
from dynerr_web.core.permissions import RoleRequiredMixin, role_required
from dynerr_web.core.roles import LEADS, MANAGEMENT, STATS_READERS, has_role
from dynerr_web.core.views import status_json, status_labels

from . import exportjobs, exports, plots, selectors, services
from .filters import StatsFilter, StatsFilterForm
from .models import Disposition, StatsExport

#: Batches per page of the dashboard's batch table (the exports hold every batch).
BATCHES_PER_PAGE = 50

#: Non-conformances: QA leads set the disposition; managers and auditors read.
NC_READERS = tuple(dict.fromkeys(LEADS + MANAGEMENT))

__all__ = [
    "BatchStatsView",
    "DashboardView",
    "DeviceStatsView",
    "ExportView",
    "NonConformanceDetailView",
    "NonConformanceListView",
    "batch_export",
    "dashboard_export",
    "device_export",
    "export_download",
    "export_start",
    "export_status",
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


# ---- dashboard exports written by a worker ------------------------------------------------------

#: An export of the same filter and format asked again by the same user within this many
#: seconds, while the first is still queued or running, is that one (a reload, a double click).
EXPORT_REUSE_S = 600


@role_required(read=STATS_READERS)
def export_start(request, fmt: str):
    """``/stats/exports/new/<fmt>?<filter>``: a worker writes the dashboard's tables for the
    filter; the answer is the export's page, which shows its progress and offers the file.

    A GET: asking for an export is a read of the statistics (managers and auditors, who may
    change nothing, export), and what it records is the request itself, not a lab record.
    """
    if fmt not in exportjobs.WRITERS:
        raise Http404(_("Unknown export format."))
    form, f = _filter_from(request)
    if f is None:
        return HttpResponseBadRequest(
            "; ".join(f"{k}: {' '.join(cast('list[str]', v))}" for k, v in form.errors.items()),
            content_type="text/plain; charset=utf-8",
        )
    params = request.GET.copy()
    params.pop("page", None)
    query = params.urlencode()
    since = timezone.now() - dt.timedelta(seconds=EXPORT_REUSE_S)
    export = (
        StatsExport.objects.filter(
            requested_by=request.user,
            fmt=fmt,
            query=query,
            status__in=[Status.QUEUED, Status.RUNNING],
            created_at__gte=since,
        )
        .order_by("-created_at")
        .first()
    )
    if export is None:
        export = services.stats_export_request(
            user=request.user,
            query=query,
            fmt=fmt,
            labels=_filter_labels(form),
            language=translation.get_language() or "en",
        )
    return redirect("stats:export", pk=export.pk)


def _export_state(export: StatsExport) -> dict:
    state = status_json(export, "stats:export")
    labels = _export_step_labels()
    state["progress"] = export.progress
    state["step"], state["steps"] = export.step, export.steps
    if export.status in (Status.QUEUED, Status.RUNNING) and not state.get("stalled"):
        state["message"] = labels[min(export.step, len(labels) - 1)]
    if export.status == Status.DONE:
        state["message"] = labels[-1]
        state["download_url"] = reverse("stats:export_download", args=[export.pk])
    return state


def _export_step_labels() -> list[str]:
    return [
        _("Computing the dashboard's figures"),
        _("Listing the devices"),
        _("Writing the file"),
        _("Done"),
    ]


class ExportView(RoleRequiredMixin, TemplateView):
    """``/stats/exports/<id>/``: the export's progress (updated by itself), then its file."""

    template_name = "stats/export.html"
    read_roles = STATS_READERS

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        export = get_object_or_404(StatsExport.objects.select_related("requested_by"), **kwargs)
        ctx.update(
            export=export,
            state=_export_state(export),
            status_labels_json=json.dumps(status_labels(), ensure_ascii=False),
            dashboard_url=reverse("stats:dashboard") + (f"?{export.query}" if export.query else ""),
        )
        return ctx


@role_required(read=STATS_READERS)
def export_status(request, pk: int):
    """The small JSON the export's page polls."""
    export = get_object_or_404(StatsExport, pk=pk)
    return JsonResponse(_export_state(export), headers={"Cache-Control": "no-store"})


@role_required(read=STATS_READERS)
def export_download(request, pk: int):
    """The export's file, as the worker wrote it (its SHA-256 in ``X-Content-SHA256``)."""
    export = get_object_or_404(StatsExport, pk=pk, status=Status.DONE)
    content_type = _FORMATS[export.fmt][0]
    stamp = timezone.localtime(export.finished_at or export.created_at).strftime("%Y%m%d-%H%M")
    resp = FileResponse(
        export.file.open("rb"),
        content_type=content_type,
        as_attachment=True,
        filename=f"dynerr-stats-{stamp}.{export.fmt}",
    )
    resp["X-Content-SHA256"] = export.sha256
    return resp
