"""Sea-trial reference pages: upload two logs on their own clocks, see σ and the spectra,
derive a sea-state profile from the reference channel, compare with bench results of the same
device model and profile. The services read, store, analyse; the views collect and render."""

from __future__ import annotations

import json

from django.contrib import messages
from django.core.exceptions import ValidationError
from django.db.models import Q
from django.http import HttpResponseRedirect, JsonResponse
from django.shortcuts import get_object_or_404
from django.urls import reverse
from django.utils.translation import gettext as _
from django.views.generic import FormView

from analysis.errors import AnalysisError
from dynerr_web.core.roles import EVERYONE, LEADS
from dynerr_web.core.views import (
    FilteredListView,
    RoleDetailView,
    RoleViewMixin,
    UploadFormView,
    apply_service_errors,
    form_errors_json,
    plot_labels,
    status_labels,
    wants_json,
)
from dynerr_web.lab.benches.models import Axis
from dynerr_web.registry.models import DeviceModel
from dynerr_web.testing.benchruns.forms import heading_value
from dynerr_web.testing.benchruns.models import BenchRun, Status
from dynerr_web.testing.benchruns.summary import ResultSummary
from dynerr_web.testing.benchruns.views import AXIS_OF_QUANTITY, band_labels

from . import services
from .forms import DeriveProfileForm, SeaTrialForm, TrialFilterForm
from .models import SeaTrialReference

__all__ = ["TrialCreateView", "TrialDeriveProfileView", "TrialDetailView", "TrialListView"]


class TrialListView(FilteredListView):
    read_roles = EVERYONE
    template_name = "references/trial_list.html"
    context_object_name = "trials"
    filter_form_class = TrialFilterForm

    def base_queryset(self):
        return SeaTrialReference.objects.select_related(
            "device_model", "device", "profile", "derived_profile"
        ).order_by("-trial_date", "-pk")

    def filter(self, qs, data):
        if data.get("device_model"):
            qs = qs.filter(device_model=data["device_model"])
        if data.get("axis"):
            qs = qs.filter(axis=data["axis"])
        return qs


class TrialCreateView(UploadFormView):
    """Upload of a sea trial: the reference instrument's log and the device's, each on its clock."""

    template_name = "references/trial_form.html"
    form_class = SeaTrialForm

    def get_initial(self):
        # The bench-run upload sends a two-clock pair it cannot analyse here with its device.
        # It keeps the profile chosen there, and the axis of the device (yaw for a heading).
        initial = super().get_initial()
        for key in ("device_model", "device", "profile"):
            if self.request.GET.get(key, "").isdigit():
                initial[key] = int(self.request.GET[key])
        axis = self.request.GET.get("axis", "")
        if axis in Axis.values:
            initial["axis"] = axis
        elif "device_model" in initial:
            quantity = (
                DeviceModel.objects.filter(pk=initial["device_model"])
                .values_list("device_type__quantity", flat=True)
                .first()
            )
            if quantity is not None:
                initial["axis"] = AXIS_OF_QUANTITY.get(quantity, Axis.ROLL)
        return initial

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["from_bench"] = self.request.GET.get("from") == "bench"
        ctx["duplicate_of"] = self.duplicate_of
        return ctx

    duplicate_of: SeaTrialReference | None = None

    def form_invalid(self, form):
        """The form again; a duplicate upload also links the sea trial that holds the logs."""
        existing = self.duplicate_of
        if existing is not None and wants_json(self.request):
            return JsonResponse(
                {
                    "errors": form_errors_json(form),
                    "existing": {
                        "id": existing.pk,
                        "name": existing.name,
                        "url": reverse("references:trial_detail", args=[existing.pk]),
                        "label": _("Open sea trial “%(n)s”") % {"n": existing.name},
                    },
                },
                status=400,
            )
        return super().form_invalid(form)

    def form_valid(self, form):
        d = form.cleaned_data
        try:
            trial = services.sea_trial_create(
                name=d["name"],
                device_model=d["device_model"],
                device=d.get("device"),
                vessel=d["vessel"],
                displacement_t=d.get("displacement_t"),
                axis=d["axis"],
                heading=heading_value(d["heading"]),
                reference_instrument=d["reference_instrument"],
                trial_date=d["trial_date"],
                profile=d.get("profile"),
                estimator=d["estimator"],
                compensate_latency=d.get("compensate_latency", False),
                reference_log=d["reference_log"],
                device_log=d["device_log"],
                user=self.request.user,
                idempotency_key=d.get("idempotency_key"),
            )
        except (ValidationError, AnalysisError) as err:
            if isinstance(err, services.DuplicateSeaTrial):
                self.duplicate_of = err.existing
            apply_service_errors(form, err)
            return self.form_invalid(form)
        if getattr(trial, "replayed", False):
            messages.info(
                self.request,
                _("This form was already sent: it made sea trial %(n)s, nothing more was added.")
                % {"n": trial.name},
            )
        else:
            messages.success(
                self.request, _("Sea trial %(n)s is queued for analysis.") % {"n": trial.name}
            )
        return self.created(trial, reverse("references:trial_detail", args=[trial.pk]))


class TrialDetailView(RoleDetailView):
    read_roles = EVERYONE
    template_name = "references/trial_detail.html"
    context_object_name = "trial"

    def get_queryset(self):
        return SeaTrialReference.objects.select_related(
            "device_model__device_type", "device", "profile", "derived_profile", "created_by"
        ).prefetch_related("file_links__raw_file")

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        trial = self.object
        # the same shape as a bench run's result summary (benchruns.summary)
        summary = ResultSummary.of(trial)
        names = band_labels()
        ctx["summary"] = summary
        # A band of zero width (e.g. no drift band when the motion band starts at 0 Hz) is
        # not a band: it is left out rather than shown as "0.00 – 0.00".
        ctx["bands"] = [
            {"key": k, "label": names.get(k, k), **v}
            for k, v in (summary.bands or {}).items()
            if (v.get("f2_hz") or 0) > (v.get("f1_hz") or 0)
        ]
        latency = summary.latency or {}
        pair = summary.pair or {}
        if latency.get("latency_s") is None and pair.get("latency_s") is not None:
            latency = {
                "latency_s": pair["latency_s"],
                "compensated": bool(pair.get("latency_compensated")),
            }
        ctx["latency"] = latency if latency.get("latency_s") is not None else None
        ctx["curves"] = trial.curves or {}
        # as this trial names them (its links): the same bytes may be a run's file too
        ctx["raw_files"] = sorted(trial.file_links.all(), key=lambda f: f.file_role)
        ctx["plot_labels"] = plot_labels()
        ctx["status_labels_json"] = json.dumps(status_labels(), ensure_ascii=False)
        profiles = [p for p in (trial.profile, trial.derived_profile) if p is not None]
        runs = BenchRun.objects.none()
        if profiles:
            runs = (
                BenchRun.objects.filter(
                    device__device_model=trial.device_model_id, status=Status.DONE
                )
                .filter(Q(profile__in=profiles) | Q(program__profile__in=profiles))
                .select_related(
                    "device__device_model", "bench", "program", "profile", "operator", "result"
                )
                .order_by("-tested_at")
            )
        ctx["bench_runs"] = list(runs[:25])
        sigmas = [r.sigma_deg for r in ctx["bench_runs"] if r.sigma_deg is not None]
        ctx["bench_sigma_range"] = (min(sigmas), max(sigmas)) if sigmas else None
        ctx["derive_form"] = DeriveProfileForm(
            initial={
                "name": _("%(vessel)s %(axis)s, sea trial %(date)s")
                % {
                    "vessel": trial.vessel,
                    "axis": trial.get_axis_display(),
                    "date": trial.trial_date.isoformat(),
                },
            }
        )
        return ctx


class TrialDeriveProfileView(RoleViewMixin, FormView):
    """A sea-state profile from the trial's reference channel (Welch, smoothed, area kept)."""

    read_roles = LEADS
    write_roles = LEADS
    template_name = "references/trial_derive.html"
    form_class = DeriveProfileForm

    def dispatch(self, request, *args, **kwargs):
        self.trial = get_object_or_404(SeaTrialReference, pk=kwargs["pk"])
        return super().dispatch(request, *args, **kwargs)

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["trial"] = self.trial
        return ctx

    def form_valid(self, form):
        d = form.cleaned_data
        try:
            profile = services.sea_trial_derive_profile(
                reference=self.trial,
                name=d["name"],
                family=d.get("family") or "",
                user=self.request.user,
                band=form.band(),
                smoothing=d["smoothing"],
            )
        except (ValidationError, AnalysisError) as err:
            apply_service_errors(form, err)
            return self.form_invalid(form)
        messages.success(
            self.request, _("Profile %(p)s derived from the reference channel.") % {"p": profile}
        )
        return HttpResponseRedirect(reverse("seastates:profile_detail", args=[profile.pk]))
