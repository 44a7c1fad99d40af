"""Core pages (health check, 404) and the base classes of every HTML view.

Every HTML view declares ``read_roles`` (GET/HEAD) and ``write_roles`` (POST…); a view that
declares no write roles refuses every POST with 403, so read-only roles cannot change anything
even by crafting a request.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any, cast

from django.contrib import messages
from django.contrib.auth.decorators import login_not_required
from django.core.exceptions import ImproperlyConfigured, ValidationError
from django.db import connection
from django.db.models import F
from django.http import HttpResponseRedirect, JsonResponse
from django.shortcuts import get_object_or_404
from django.urls import reverse
from django.utils.translation import gettext as _
from django.views.generic import DetailView, FormView, ListView
from django.views.generic.base import ContextMixin

from analysis.errors import AnalysisError

from .jobs import JOB_STATUS_FIELDS, Status
from .permissions import RoleRequiredMixin, role_required
from .refusals import refusal_text
from .roles import EVERYONE, LEADS, QA, has_role

if TYPE_CHECKING:
    from django import forms

__all__ = [
    "FilteredListView",
    "RegistryFormView",
    "RoleDetailView",
    "RoleViewMixin",
    "UploadFormView",
    "apply_service_errors",
    "form_errors_json",
    "healthz",
    "job_status",
    "page_not_found",
    "plot_labels",
    "status_json",
    "status_labels",
    "upload_labels",
    "wants_json",
]


@login_not_required
def page_not_found(request, exception=None):
    """404: under /api/ the JSON body every API error has (``{"detail": ...}``), as the
    schema documents; elsewhere Django's page."""
    if request.path.startswith("/api/"):
        return JsonResponse({"detail": "Not found."}, status=404)
    from django.views.defaults import page_not_found as html_page_not_found

    return html_page_not_found(request, exception)


@login_not_required
def healthz(request):
    """Liveness for the load balancer: the database answers."""
    with connection.cursor() as cur:
        cur.execute("SELECT 1")
    return JsonResponse({"status": "ok"})


class RoleViewMixin(RoleRequiredMixin):
    """Role check plus ``can_write`` in the context, so templates hide what the user cannot do."""

    def get_context_data(self, **kwargs):
        # the views that render through get_context_data have a ContextMixin next in the MRO
        ctx = cast(ContextMixin, super()).get_context_data(**kwargs)
        ctx["can_write"] = has_role(self.request.user, self.write_roles)
        return ctx


class FilteredListView(RoleViewMixin, ListView):
    """A paginated list with a GET filter form (``filter_form_class``) and sortable columns.

    Subclasses give ``base_queryset()`` (with the ``select_related``/annotations the table
    needs, so the page costs the same number of queries whatever the number of rows),
    ``filter(qs, data)`` applying the form's cleaned data, and ``sort_fields`` (``?sort=key``
    or ``?sort=-key`` → the field to order by). A filter value or sort key that cannot be
    used is never ignored silently: ``filter_errors`` names it on the page and the other
    filters still apply.
    """

    paginate_by = 25
    filter_form_class: type[forms.Form] | None = None
    sort_fields: dict[str, str] = {}

    def base_queryset(self):
        raise ImproperlyConfigured(f"{type(self).__name__} must define base_queryset()")

    def filter(self, qs, data: dict):
        return qs

    def get_filter_form(self):
        if self.filter_form_class is None:
            return None
        if not hasattr(self, "_filter_form"):
            self._filter_form = self.filter_form_class(self.request.GET or None)
        return self._filter_form

    def filter_errors(self) -> list[tuple[str, str]]:
        """``(field name, "<label>: <why>")`` for each filter value that was not applied, and
        ``("sort", …)`` for a bad sort key."""
        out: list[tuple[str, str]] = []
        form = self.get_filter_form()
        if form is not None and form.is_bound and not form.is_valid():
            for name, errors in form.errors.items():
                label = form.fields[name].label if name in form.fields else ""
                for e in errors:
                    out.append(
                        (
                            name,
                            _("%(label)s: %(error)s This filter was not applied.")
                            % {"label": label, "error": e}
                            if label
                            else str(e),
                        )
                    )
        key = self.request.GET.get("sort", "")
        if key and key.lstrip("-") not in self.sort_fields:
            out.append(
                (
                    "sort",
                    _("The list cannot be sorted by “%(key)s”; it is shown in its usual order.")
                    % {"key": key},
                )
            )
        return out

    def sort_key(self) -> str:
        key = self.request.GET.get("sort", "")
        return key if key.lstrip("-") in self.sort_fields else ""

    def get_queryset(self):
        qs = self.base_queryset()
        form = self.get_filter_form()
        if form is not None and form.is_bound:
            form.is_valid()
            # The valid fields still apply; the invalid ones are named by filter_errors().
            qs = self.filter(
                qs, {k: v for k, v in form.cleaned_data.items() if k not in form.errors}
            )
        key = self.sort_key()
        if key:
            field = self.sort_fields[key.lstrip("-")]
            desc = key.startswith("-")
            qs = qs.order_by(
                F(field).desc(nulls_last=True) if desc else F(field).asc(nulls_last=True),
                ("-pk" if desc else "pk"),
            )
        return qs

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["filter_form"] = self.get_filter_form()
        ctx["filter_errors"] = self.filter_errors()
        ctx["sort"] = self.sort_key()
        ctx["sort_keys"] = tuple(self.sort_fields)
        return ctx


class RoleDetailView(RoleViewMixin, DetailView):
    """A detail page behind the role check."""


class RegistryFormView(RoleViewMixin, FormView):
    """A create or edit form of a registry object; the service validates and audits.

    Subclasses give ``heading``, ``save(form)`` returning the object, and ``done_url(obj)``;
    an edit view also ``get_object()`` and ``initial_from(obj)``.
    """

    read_roles = LEADS
    write_roles = LEADS
    template_name = "core/registry_form.html"
    editing = False
    object: Any = None

    if TYPE_CHECKING:
        # given by the subclasses (the class docstring); declared here for the type checker

        def get_heading(self) -> str: ...
        def cancel_url(self) -> str: ...
        def save(self, data: dict[str, Any], *, reason: str) -> Any: ...
        def done_url(self, obj: Any) -> str: ...
        def get_object(self) -> Any: ...
        def initial_from(self, obj: Any) -> dict[str, Any]: ...

    def dispatch(self, request, *args, **kwargs):
        if self.editing:
            self.object = self.get_object()
        return super().dispatch(request, *args, **kwargs)

    def get_form_kwargs(self):
        kw = super().get_form_kwargs()
        kw["editing"] = self.editing
        return kw

    def get_initial(self):
        if self.editing:
            return self.initial_from(self.object)
        return {k: v for k, v in self.request.GET.items() if k in self.prefill}

    prefill: tuple[str, ...] = ()

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx.update(
            heading=self.get_heading(),
            object=self.object,
            cancel_url=self.cancel_url(),
            submit=self.submit_label(),
            breadcrumbs=self.breadcrumbs(),
        )
        return ctx

    def submit_label(self) -> str:
        return _("Save the changes") if self.editing else _("Create")

    def breadcrumbs(self) -> list[tuple[str, str]]:
        return []

    def form_valid(self, form):
        data = dict(form.cleaned_data)
        reason = data.pop("reason", "") or ""
        if self.editing:
            changes = {k: v for k, v in data.items() if getattr(self.object, k) != v}
            if not changes:
                form.add_error(None, _("Nothing was changed."))
                return self.form_invalid(form)
            data = changes
        try:
            obj = self.save(data, reason=reason)
        except ValidationError as err:
            apply_service_errors(form, err)
            return self.form_invalid(form)
        messages.success(
            self.request,
            (_("%(obj)s saved.") if self.editing else _("%(obj)s created.")) % {"obj": obj},
        )
        return HttpResponseRedirect(self.done_url(obj))


def plot_labels() -> dict:
    """Translated axis and legend labels for static/js/plots.js (embedded with json_script)."""
    return {
        "frequency": str(_("frequency, Hz")),
        "psd_axis": str(_("PSD of the error, deg²/Hz")),
        "psd_error": str(_("error PSD G(f)")),
        "cumulative": str(_("cumulative variance")),
        "cumulative_axis": str(_("cumulative variance, deg²")),
        "motion_band": str(_("motion band")),
        "unit_psd": str(_("deg²/Hz")),
        "unit_var": str(_("deg²")),
        "time": str(_("time, s")),
        "angle": str(_("angle, °")),
        "reference": str(_("reference x(t)")),
        "device": str(_("device")),
        "error": str(_("error ε = y − x")),
        "error_axis": str(_("error, °")),
        "lag": str(_("lag τ, s")),
        "corr_axis": str(_("Rε(τ), deg²")),
        "gain": str(_("gain |H|")),
        "phase": str(_("phase, °")),
        "coherence": str(_("coherence")),
        "target": str(_("target spectrum")),
        "achieved": str(_("achieved by the bench")),
        "alarm": str(_("alarm")),
        "abort": str(_("abort")),
        "motion_axis": str(_("PSD of the motion, deg²/Hz")),
        "raw": str(_("raw estimate (Welch)")),
        "smoothed": str(_("smoothed, variance kept")),
        "profile": str(_("profile")),
        "profile_axis": str(_("PSD of the angle, deg²/Hz")),
        "amplitude": str(_("amplitude, °")),
        "reference_channel": str(_("reference instrument")),
        "no_data": str(_("No data for this figure.")),
    }


# ---- shared by the upload and analysis pages of every app -------------------------------


def wants_json(request) -> bool:
    """True for the upload script's requests (XMLHttpRequest, or JSON accepted)."""
    return request.headers.get(
        "x-requested-with"
    ) == "XMLHttpRequest" or "application/json" in request.headers.get("accept", "")


def apply_service_errors(form, err: ValidationError | AnalysisError) -> None:
    """Attach a service error to the form: to its field when it names one, else on top."""
    if isinstance(err, ValidationError) and hasattr(err, "error_dict"):
        for field, errors in err.error_dict.items():
            target = (
                field if field in form.fields and not form.fields[field].widget.is_hidden else None
            )
            if field == "idempotency_key" and hasattr(form, "renew_token"):
                form.renew_token()  # the form's token was spent on another upload
            for e in errors:
                form.add_error(target, e.messages[0] if hasattr(e, "messages") else str(e))
    elif isinstance(err, ValidationError):
        for msg in err.messages:
            form.add_error(None, msg)
    else:
        form.add_error(None, refusal_text(err))


def form_errors_json(form) -> dict:
    """``{field: [messages]}`` of a bound form, ``__all__`` for the non-field errors."""
    return {name: [str(e) for e in errs] for name, errs in form.errors.items()}


def upload_labels() -> dict:
    """Translated strings of static/js/upload.js."""
    return {
        "uploading": _("Uploading"),
        "uploading_preview": _("Reading"),
        "checking": _("Checking on the server…"),
        "queued": _("Queued, opening the run…"),
        "refused": _("The file was refused:"),
        "network": _("The server could not be reached."),
        "failed": _("The upload failed"),
        "format": _("format"),
        "columns": _("columns"),
        "channels": _("Channels"),
        "channel": _("channel"),
        "rate": _("sample rate, Hz"),
        "lines": _("lines"),
        "duration": _("duration, s"),
        "rejected": _("rejected lines"),
        "first_rows": _("First rows"),
        "role": _("role"),
        "unit": _("unit"),
        "name": _("column"),
        "columns_found": _("Detected columns and units"),
        "decimal": _("decimal"),
        "line": _("line"),
        "reason": _("reason"),
        "text": _("text"),
        "zip": _("a zip archive; its files are read when you confirm."),
        "check_title": _("Checked against the program and profile"),
        "check_refused": _("Confirm would refuse this upload:"),
        "check_ok": _("The logs fit the chosen program and profile: %(fs)s Hz, %(t)s s."),
        "sea_trial_link": _("Upload the pair as a sea trial"),
        "checking_pair": _("Checking the logs against the program…"),
    }


def status_labels() -> dict:
    """Translated strings of static/js/runstatus.js."""
    return {
        "queued": _("Waiting for a worker"),
        "running": _("Analysing"),
        "retry": _("Connection lost, retrying…"),
    }


def status_json(obj, url_name: str) -> dict:
    """The small JSON a page polls while an analysis is queued or running.

    ``obj`` is a job (:class:`~dynerr_web.core.jobs.AnalysisJob`: a bench run, a
    deterministic series or a sea trial).
    """
    labels = status_labels()
    out = {
        "id": obj.pk,
        "status": obj.status,
        "status_display": obj.get_status_display(),
        "done": obj.status in (Status.DONE, Status.FAILED),
        "error": obj.error or None,
        "message": obj.error if obj.status == Status.FAILED else labels.get(obj.status, ""),
        "attempts": obj.attempts,
        "started_at": obj.started_at.isoformat() if obj.started_at else None,
        "finished_at": obj.finished_at.isoformat() if obj.finished_at else None,
        "url": reverse(url_name, args=[obj.pk]),
    }
    if getattr(obj, "sigma_deg", None) is not None:
        out["sigma_deg"] = obj.sigma_deg
    # Stuck work says so while the page is open, and what happens next.
    stalled = getattr(obj, "stalled", "")
    out["stalled"] = stalled
    if stalled == "worker_lost":
        out["message"] = _(
            "The worker stopped answering; the run is re-queued automatically within a minute."
        )
    elif stalled:
        out["message"] = _("No worker has taken it yet; the message is sent again automatically.")
    return out


@role_required(read=EVERYONE)
def job_status(request, pk: int, *, model, detail_url: str):
    """The small JSON (:func:`status_json`) a job's page polls every 2 s; one view for every
    job model, parametrised in the URL conf: ``path(..., job_status, {"model": BenchRun,
    "detail_url": "benchruns:run_detail"}, name=...)``. Reads only the job's fields."""
    fields = [*JOB_STATUS_FIELDS, model.queued_field]
    if any(f.name == "sigma_deg" for f in model._meta.concrete_fields):
        fields.append("sigma_deg")
    obj = get_object_or_404(model.objects.only(*fields), pk=pk)
    return JsonResponse(status_json(obj, detail_url), headers={"Cache-Control": "no-store"})


class UploadFormView(RoleViewMixin, FormView):
    """Common behaviour of the upload forms: JSON answers for the script, HTML without it."""

    read_roles = QA
    write_roles = QA

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["upload_labels_json"] = json.dumps(upload_labels(), ensure_ascii=False)
        ctx["preview_url"] = reverse("benchruns:run_preview")
        return ctx

    def form_invalid(self, form):
        if wants_json(self.request):
            return JsonResponse({"errors": form_errors_json(form)}, status=400)
        return super().form_invalid(form)

    def created(self, obj, url: str):
        if wants_json(self.request):
            return JsonResponse({"id": obj.pk, "status": obj.status, "redirect": url}, status=201)
        return HttpResponseRedirect(url)
