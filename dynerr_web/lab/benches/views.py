"""Bench pages: limits, reference sensor, calibration interval (a bench out of calibration is
flagged: its runs cannot be certified), the programs made for it and its recent runs."""

from __future__ import annotations

import datetime as dt

from django.db.models import Count
from django.shortcuts import get_object_or_404
from django.urls import reverse
from django.utils import timezone
from django.utils.translation import gettext as _

from dynerr_web.core.roles import EVERYONE
from dynerr_web.core.views import FilteredListView, RegistryFormView, RoleDetailView

from . import services
from .forms import BenchFilterForm, BenchForm
from .models import CALIBRATION_WARNING_DAYS, Bench

__all__ = ["BenchCreateView", "BenchDetailView", "BenchEditView", "BenchListView"]

READ = EVERYONE


class BenchListView(FilteredListView):
    read_roles = READ
    template_name = "benches/bench_list.html"
    context_object_name = "benches"
    filter_form_class = BenchFilterForm
    sort_fields = {
        "bench": "code",
        "axis": "axis",
        "calibration": "calibration_due",
        "runs": "n_runs",
    }

    def base_queryset(self):
        return Bench.objects.annotate(n_runs=Count("bench_runs")).order_by("code")

    def filter(self, qs, data):
        today = timezone.localdate()
        soon = today + dt.timedelta(days=CALIBRATION_WARNING_DAYS)
        if data.get("axis"):
            qs = qs.filter(axis=data["axis"])
        state = data.get("calibration")
        if state == "out":
            qs = qs.filter(calibration_due__lt=today)
        elif state == "soon":
            qs = qs.filter(calibration_due__gte=today, calibration_due__lte=soon)
        elif state == "ok":
            qs = qs.filter(calibration_due__gte=today)
        return qs

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["today"] = timezone.localdate()
        ctx["soon"] = ctx["today"] + dt.timedelta(days=CALIBRATION_WARNING_DAYS)
        return ctx


class BenchDetailView(RoleDetailView):
    read_roles = READ
    template_name = "benches/bench_detail.html"
    context_object_name = "bench"
    model = Bench

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        today = timezone.localdate()
        ctx["today"] = today
        ctx["in_calibration"] = self.object.in_calibration(today)
        ctx["due_soon"] = ctx[
            "in_calibration"
        ] and self.object.calibration_due <= today + dt.timedelta(days=CALIBRATION_WARNING_DAYS)
        ctx["programs"] = list(
            self.object.programs.select_related("profile").order_by("-created_at")[:20]
        )
        ctx["runs"] = list(
            self.object.bench_runs.select_related(
                "device__device_model", "bench", "program", "profile", "operator"
            ).order_by("-tested_at")[:20]
        )
        return ctx


_BENCH_FIELDS = tuple(f for f in BenchForm.base_fields if f != "reason")


class BenchCreateView(RegistryFormView):
    """Register a bench (QA leads); audited through the service."""

    form_class = BenchForm

    def get_heading(self):
        return _("Register a bench")

    def cancel_url(self):
        return reverse("benches:bench_list")

    def breadcrumbs(self):
        return [(reverse("benches:bench_list"), _("Benches"))]

    def save(self, data, *, reason):
        return services.bench_create(user=self.request.user, **data)

    def done_url(self, obj):
        return reverse("benches:bench_detail", args=[obj.pk])


class BenchEditView(RegistryFormView):
    """A bench's limits, reference sensor and calibration (the code and axis are fixed)."""

    form_class = BenchForm
    editing = True

    def get_object(self):
        return get_object_or_404(Bench, pk=self.kwargs["pk"])

    def initial_from(self, obj):
        return {f: getattr(obj, f) for f in _BENCH_FIELDS if f not in ("code", "axis")}

    def get_heading(self):
        return _("Edit bench %(bench)s") % {"bench": self.object.code}

    def cancel_url(self):
        return reverse("benches:bench_detail", args=[self.object.pk])

    def breadcrumbs(self):
        return [
            (reverse("benches:bench_list"), _("Benches")),
            (self.cancel_url(), self.object.code),
        ]

    def save(self, data, *, reason):
        return services.bench_update(
            bench=self.object, user=self.request.user, reason=reason, **data
        )

    def done_url(self, obj):
        return reverse("benches:bench_detail", args=[obj.pk])
