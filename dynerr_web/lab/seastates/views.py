"""Sea-state profile and bench program pages.

A profile is made from a sea-trial record, a parametric sea state or a table; its page shows
the spectrum (raw and smoothed when from a record). A profile in use is never edited: its page
offers a new version instead. A bench program is generated within a bench's limits and its
time table downloaded as CSV. The services do the work; the views collect and render.
"""

from __future__ import annotations

from django.contrib import messages
from django.core.exceptions import ValidationError
from django.db.models import Count, Exists, OuterRef, Q
from django.http import HttpResponse, HttpResponseRedirect
from django.shortcuts import get_object_or_404
from django.urls import reverse
from django.utils.text import slugify
from django.utils.translation import gettext as _
from django.utils.translation import gettext_lazy
from django.views.generic import FormView, TemplateView

from analysis.errors import AnalysisError
from dynerr_web.core.audit import audit_event
from dynerr_web.core.permissions import role_required
from dynerr_web.core.relations import reverse_model
from dynerr_web.core.roles import EVERYONE, LEADS
from dynerr_web.core.views import (
    FilteredListView,
    RoleDetailView,
    RoleViewMixin,
    apply_service_errors,
    plot_labels,
)

from . import services
from .forms import (
    ParametricProfileForm,
    ProfileChangeForm,
    ProfileFilterForm,
    ProgramFilterForm,
    ProgramForm,
    RecordProfileForm,
    TableProfileForm,
)
from .models import BenchProgram, SeaStateProfile

__all__ = [
    "ProfileChangeView",
    "ProfileCreateView",
    "ProfileDetailView",
    "ProfileListView",
    "ProfileNewView",
    "ProgramCreateView",
    "ProgramDetailView",
    "ProgramListView",
    "limits_check",
    "program_csv",
]


# ---- profiles --------------------------------------------------------------------------------


class ProfileListView(FilteredListView):
    read_roles = EVERYONE
    template_name = "seastates/profile_list.html"
    context_object_name = "profiles"
    filter_form_class = ProfileFilterForm

    def base_queryset(self):
        newer = SeaStateProfile.objects.filter(
            family=OuterRef("family"), version__gt=OuterRef("version")
        )
        return SeaStateProfile.objects.annotate(
            n_programs=Count("programs", distinct=True),
            used_by_runs=Exists(
                reverse_model(SeaStateProfile, "bench_runs").objects.filter(profile=OuterRef("pk"))
            ),
            superseded=Exists(newer),
        ).order_by("family", "-version")

    def filter(self, qs, data):
        if data.get("q"):
            q = data["q"].strip()
            qs = qs.filter(Q(name__icontains=q) | Q(family__icontains=q) | Q(vessel__icontains=q))
        if data.get("axis"):
            qs = qs.filter(axis=data["axis"])
        if data.get("source"):
            qs = qs.filter(source=data["source"])
        if data.get("latest"):
            qs = qs.filter(superseded=False)
        return qs


class ProfileNewView(RoleViewMixin, TemplateView):
    """The three ways to make a profile."""

    read_roles = LEADS
    template_name = "seastates/profile_new.html"


_KINDS = {
    "parametric": (ParametricProfileForm, gettext_lazy("Profile from a parametric model")),
    "table": (TableProfileForm, gettext_lazy("Profile from a table")),
    "record": (RecordProfileForm, gettext_lazy("Profile from a sea-trial record")),
}


class ProfileCreateView(RoleViewMixin, FormView):
    read_roles = LEADS
    write_roles = LEADS
    template_name = "seastates/profile_form.html"
    kind = "parametric"

    def get_form_class(self):
        return _KINDS[self.kind][0]

    def get_initial(self):
        initial = super().get_initial()
        trial = self.request.GET.get("sea_trial", "")
        if self.kind == "record" and trial.isdigit():
            initial["sea_trial"] = int(trial)
        return initial

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["kind"] = self.kind
        ctx["heading"] = _KINDS[self.kind][1]
        return ctx

    def form_valid(self, form):
        common = form.common()
        user = self.request.user
        try:
            if self.kind == "parametric":
                profile = services.profile_create_parametric(**common, **form.params(), user=user)
            elif self.kind == "table":
                profile = services.profile_create_from_table(
                    **common, uploaded=form.cleaned_data["uploaded"], user=user
                )
            else:
                d = form.cleaned_data
                profile = services.profile_create_from_record(
                    **common,
                    uploaded=d.get("uploaded"),
                    sea_trial=d.get("sea_trial"),
                    smoothing=d["smoothing"],
                    user=user,
                )
        except (ValidationError, AnalysisError) as err:
            apply_service_errors(form, err)
            return self.form_invalid(form)
        messages.success(self.request, _("Profile %(p)s created.") % {"p": profile})
        return HttpResponseRedirect(reverse("seastates:profile_detail", args=[profile.pk]))


class ProfileDetailView(RoleDetailView):
    read_roles = EVERYONE
    template_name = "seastates/profile_detail.html"
    context_object_name = "profile"

    def get_queryset(self):
        return SeaStateProfile.objects.select_related("supersedes", "created_by")

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        p = self.object
        ctx["in_use"] = p.is_in_use()
        ctx["versions"] = list(
            SeaStateProfile.objects.filter(family=p.family)
            .order_by("-version")
            .only("pk", "version", "name", "sigma_deg", "created_at", "family")
        )
        ctx["latest"] = ctx["versions"][0] if ctx["versions"] else p
        ctx["programs"] = list(p.programs.select_related("bench").order_by("-created_at")[:20])
        ctx["sea_trials"] = list(p.derived_from_trials.all()[:5])
        ctx["spectrum"] = p.spectrum
        ctx["meta"] = (p.spectrum or {}).get("meta") or {}
        ctx["peak_period_s"] = 1.0 / p.peak_hz if p.peak_hz else None
        ctx["plot_labels"] = plot_labels()
        return ctx


class ProfileChangeView(RoleViewMixin, FormView):
    """A new version of a profile; or, with ``edit=True`` and while nothing uses it, an edit."""

    read_roles = LEADS
    write_roles = LEADS
    template_name = "seastates/profile_change.html"
    form_class = ProfileChangeForm
    edit = False

    def dispatch(self, request, *args, **kwargs):
        self.profile = get_object_or_404(SeaStateProfile, pk=kwargs["pk"])
        return super().dispatch(request, *args, **kwargs)

    def get_form_kwargs(self):
        kw = super().get_form_kwargs()
        kw["profile"] = self.profile
        return kw

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["profile"] = self.profile
        ctx["edit"] = self.edit
        ctx["in_use"] = self.profile.is_in_use()
        return ctx

    def form_valid(self, form):
        changes = form.changes()
        if not changes:
            form.add_error(None, _("Nothing was changed."))
            return self.form_invalid(form)
        try:
            if self.edit:
                profile = services.profile_update(
                    profile=self.profile, user=self.request.user, **changes
                )
            else:
                profile = services.profile_new_version(
                    profile=self.profile, user=self.request.user, **changes
                )
        except (ValidationError, AnalysisError) as err:
            apply_service_errors(form, err)
            return self.form_invalid(form)
        if self.edit:
            messages.success(self.request, _("Profile %(p)s saved.") % {"p": profile})
        else:
            messages.success(
                self.request,
                _("Version %(v)s of %(p)s created.") % {"v": profile.version, "p": profile.name},
            )
        return HttpResponseRedirect(reverse("seastates:profile_detail", args=[profile.pk]))


# ---- programs --------------------------------------------------------------------------------


class ProgramCreateView(RoleViewMixin, FormView):
    """Generate a bench program for a profile within the chosen bench's limits."""

    read_roles = LEADS
    write_roles = LEADS
    template_name = "seastates/program_form.html"
    form_class = ProgramForm

    def dispatch(self, request, *args, **kwargs):
        self.profile = get_object_or_404(SeaStateProfile, pk=kwargs["pk"])
        return super().dispatch(request, *args, **kwargs)

    def get_form_kwargs(self):
        kw = super().get_form_kwargs()
        kw["profile"] = self.profile
        return kw

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["profile"] = self.profile
        ctx["benches"] = list(ctx["form"].fields["bench"].queryset)
        return ctx

    def form_valid(self, form):
        d = form.cleaned_data
        try:
            program = services.program_create(
                profile=self.profile,
                bench=d["bench"],
                seed=d["seed"],
                duration_s=d["duration_s"],
                n_components=d.get("n_components"),
                on_exceed=d["on_exceed"],
                alarm_db=d["alarm_db"],
                abort_db=d["abort_db"],
                notes=d.get("notes") or "",
                user=self.request.user,
            )
        except (ValidationError, AnalysisError) as err:
            apply_service_errors(form, err)
            return self.form_invalid(form)
        messages.success(self.request, _("Program %(c)s generated.") % {"c": program.code})
        return HttpResponseRedirect(reverse("seastates:program_detail", args=[program.pk]))


class ProgramListView(FilteredListView):
    read_roles = EVERYONE
    template_name = "seastates/program_list.html"
    context_object_name = "programs"
    filter_form_class = ProgramFilterForm

    def base_queryset(self):
        return (
            BenchProgram.objects.select_related("profile", "bench")
            .annotate(n_runs=Count("bench_runs"))
            .order_by("-created_at")
        )

    def filter(self, qs, data):
        if data.get("profile"):
            qs = qs.filter(profile=data["profile"])
        if data.get("bench"):
            qs = qs.filter(bench=data["bench"])
        return qs


def limits_check(program: BenchProgram) -> list[dict]:
    """The program's peak angle, rate and acceleration against the bench's limits.

    The peaks are the upper bounds :func:`analysis.program.synthesize_program` computed; the
    limits are those stored with the program (the bench's when it was generated).
    """
    peaks = (program.program or {}).get("peaks") or {}
    limits = program.limits or {}
    rows = []
    for peak_key, limit_key, label, unit in (
        ("angle_deg", "max_angle_deg", _("angle"), "°"),
        ("rate_dps", "max_rate_dps", _("rate"), "°/s"),
        ("accel_dps2", "max_accel_dps2", _("acceleration"), "°/s²"),
    ):
        peak, limit = peaks.get(peak_key), limits.get(limit_key)
        rows.append(
            {
                "label": label,
                "unit": unit,
                "peak": peak,
                "limit": limit,
                "use": (peak / limit) if peak is not None and limit else None,
                "ok": None if peak is None or limit is None else peak <= limit * (1 + 1e-9),
            }
        )
    f = (program.program or {}).get("f_hz") or []
    lo, hi = limits.get("f_min_hz"), limits.get("f_max_hz")
    if f:
        ok = (lo is None or min(f) >= lo - 1e-12) and (hi is None or max(f) <= hi + 1e-12)
        rows.append(
            {
                "label": _("frequencies"),
                "unit": "Hz",
                "peak": [min(f), max(f)],
                "limit": [lo, hi],
                "use": None,
                "ok": ok,
                "range": True,
            }
        )
    return rows


class ProgramDetailView(RoleDetailView):
    read_roles = EVERYONE
    template_name = "seastates/program_detail.html"
    context_object_name = "program"

    def get_queryset(self):
        return BenchProgram.objects.select_related("profile", "bench", "created_by")

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        prog = self.object
        data = prog.program or {}
        ctx["data"] = data
        ctx["limits_check"] = limits_check(prog)
        ctx["components"] = {
            "frequencies_hz": data.get("f_hz", []),
            "amplitudes_deg": data.get("amplitude_deg", []),
        }
        ctx["spectrum"] = prog.profile.spectrum
        ctx["n_runs"] = prog.bench_runs.count()
        ctx["plot_labels"] = plot_labels()
        return ctx


@role_required(read=EVERYONE)
def program_csv(request, pk: int):
    """The program's time table for the bench controller (t, angle, rate), as a CSV download."""
    program = get_object_or_404(BenchProgram.objects.select_related("bench"), pk=pk)
    try:
        text = services.program_csv(program=program)
    except (ValidationError, AnalysisError) as err:
        messages.error(request, " ".join(getattr(err, "messages", [str(err)])))
        return HttpResponseRedirect(reverse("seastates:program_detail", args=[pk]))
    audit_event(program, "download_csv", actor=request.user)
    resp = HttpResponse(text, content_type="text/csv; charset=utf-8")
    resp["Content-Disposition"] = f'attachment; filename="{slugify(program.code)}.csv"'
    return resp
