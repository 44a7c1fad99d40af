"""Bench-run pages: the upload with its preview, the live run page with the result and its
figures, raw-file downloads, deterministic series, and the list of runs.

Views only collect input and render; reading logs, storing files and queueing the analysis
is :mod:`dynerr_web.testing.benchruns.services`' work. A bad file is refused by the service with the
reader's message (file, line, what was expected) and nothing is stored.
"""

from __future__ import annotations

import json
import logging
from urllib.parse import urlencode

from django.contrib import messages
from django.core.exceptions import ValidationError
from django.db.models import Q
from django.http import Http404, HttpResponseRedirect, JsonResponse
from django.shortcuts import get_object_or_404
from django.urls import reverse
from django.utils.translation import gettext as _
from django.utils.translation import gettext_lazy

from analysis.errors import AnalysisError
from analysis.estimators import BLACKMAN_TUKEY, WELCH
from dynerr_web.core import pages
from dynerr_web.core.findings import finding_text
from dynerr_web.core.permissions import role_required
from dynerr_web.core.refusals import COLUMNS_CONTROL, form_refusal_text
from dynerr_web.core.roles import ADMIN, EVERYONE, QA, QA_LEAD, RAW_READERS
from dynerr_web.core.views import (
    FilteredListView,
    RoleDetailView,
    UploadFormView,
    apply_service_errors,
    form_errors_json,
    plot_labels,
    status_labels,
)
from dynerr_web.core.wording import motion_band_source_text
from dynerr_web.lab.seastates.models import BenchProgram
from dynerr_web.rawfiles.downloads import raw_file_response
from dynerr_web.rawfiles.integrity import IntegrityFailure
from dynerr_web.rawfiles.models import RawFile

from . import integrity, selectors, services
from .budget import budget_context
from .downloads import integrity_error_page
from .environment import environment_check
from .forms import PreviewForm, RunFilterForm, RunUploadForm, SeriesUploadForm, heading_value
from .models import BenchRun, DeterministicSeries, Status
from .summary import ResultSummary

__all__ = [
    "RunCreateView",
    "RunDetailView",
    "RunListView",
    "SeriesCreateView",
    "SeriesDetailView",
    "SeriesListView",
    "band_labels",
    "deterministic_rows",
    "raw_file_download",
    "run_check",
    "run_justify_shared_log",
    "run_preview",
    "run_record_environment",
]

log = logging.getLogger(__name__)


# ---- upload ----------------------------------------------------------------------------------


@role_required(read=QA, write=QA)
def run_preview(request):
    """``POST file, role`` → the reader's view of the file (nothing is stored).

    200 ``{"ok": true, "preview": {...}}``; 400 ``{"ok": false, "error": "<file>, line <n>:
    <message> (expected …)", "code", "columns"}`` for a file the reader refuses (``columns``:
    those it found, for the column pickers). The log (``role=log``) is read with the column
    choices sent with it (``time_col``, ``reference_col``, ``device_col``).
    """
    if request.method != "POST":
        return JsonResponse({"ok": False, "error": _("POST a file.")}, status=405)
    form = PreviewForm(request.POST, request.FILES)
    if not form.is_valid():
        return JsonResponse(
            {
                "ok": False,
                "error": "; ".join(
                    f"{k}: {' '.join(v)}" for k, v in form_errors_json(form).items()
                ),
            },
            status=400,
        )
    try:
        role = form.cleaned_data["role"]
        preview = services.log_preview(
            uploaded=form.cleaned_data["file"],
            role=role,
            columns=form.columns() if role == RawFile.Role.LOG else None,
        )
    except AnalysisError as err:
        # "error" is worded in the page's language, naming the form's controls.
        return JsonResponse(
            {
                "ok": False,
                "error": form_refusal_text(err),
                "code": err.code,
                "columns": list((err.params or {}).get("columns") or []),
            },
            status=400,
        )
    except ValidationError as err:
        return JsonResponse({"ok": False, "error": " ".join(err.messages)}, status=400)
    return JsonResponse({"ok": True, "preview": preview})


def _is_rate_refusal(err) -> bool:
    return (
        isinstance(err, ValidationError)
        and hasattr(err, "error_dict")
        and any(
            getattr(e, "code", None) == "rate_below_band"
            for errors in err.error_dict.values()
            for e in errors
        )
    )


#: The axis a sea trial compares for a device's measured quantity (heading: yaw).
AXIS_OF_QUANTITY = {"heading": "yaw", "roll": "roll", "pitch": "pitch"}


def _sea_trial_url(device, profile=None) -> str:
    """The sea-trial upload form with the device, its axis (yaw for a heading device) and the
    profile chosen for the bench run (a two-clock pair goes there)."""
    query = {"device_model": device.device_model_id, "device": device.pk, "from": "bench"}
    axis = AXIS_OF_QUANTITY.get(device.device_model.device_type.quantity)
    if axis:
        query["axis"] = axis
    if profile is not None:
        query["profile"] = profile.pk
    return reverse("references:trial_new") + "?" + urlencode(query)


def _chosen_profile(data: dict):
    """The profile of the upload form: the one chosen, else the program's."""
    if data.get("profile") is not None:
        return data["profile"]
    program = data.get("program")
    return program.profile if program is not None else None


@role_required(read=QA, write=QA)
def run_check(request):
    """``POST`` the whole upload form → what Confirm would answer (nothing is stored).

    200 ``{"ok": bool, "refusals": [{code, field, text, …}], "findings": [text…], "fs_hz",
    "duration_s"}``; a refusal ``rate_below_band`` of two logs carries ``sea_trial_url``, the
    sea-trial upload form where the same pair is analysed at its own rate. 400
    ``{"errors": {field: [messages]}}`` while the form itself is incomplete.
    """
    if request.method != "POST":
        return JsonResponse({"ok": False, "error": _("POST the upload form.")}, status=405)
    form = RunUploadForm(request.POST, request.FILES)
    if not form.is_valid():
        return JsonResponse({"ok": False, "errors": form_errors_json(form)}, status=400)
    d = form.cleaned_data
    try:
        out = services.bench_run_check(
            device=d["device"],
            bench=d["bench"],
            log=d["log"],
            bench_log=d.get("bench_log"),
            program=d.get("program"),
            profile=d.get("profile"),
            heading=heading_value(d["heading"]),
            params=form.params(),
            wording=form_refusal_text,
        )
    except ValidationError as err:
        return JsonResponse({"ok": False, "error": " ".join(err.messages)}, status=400)
    for r in out["refusals"]:
        if r["code"] == "rate_below_band" and r.get("two_clocks"):
            r["sea_trial_url"] = _sea_trial_url(d["device"], _chosen_profile(d))
            r["sea_trial_text"] = _(
                "Two logs on their own clocks at this rate are a sea trial, not a bench run: "
                "the sea-trial form analyses the pair at its own rate and estimates the motion "
                "band from the reference."
            )
    out["findings"] = [{"code": f["code"], "text": finding_text(f)} for f in out["findings"]]
    return JsonResponse(out)


class RunCreateView(UploadFormView):
    """QA upload of a bench run (``/runs/new/``): choose, drop the logs, preview, confirm."""

    template_name = "benchruns/run_form.html"
    form_class = RunUploadForm

    def get_initial(self):
        initial = super().get_initial()
        for key in ("device", "bench", "program", "profile"):
            if self.request.GET.get(key, "").isdigit():
                initial[key] = int(self.request.GET[key])
        return initial

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["program_benches"] = dict(BenchProgram.objects.values_list("pk", "bench_id"))
        ctx["columns_control"] = COLUMNS_CONTROL
        return ctx

    def form_valid(self, form):
        d = form.cleaned_data
        try:
            run = services.bench_run_create(
                device=d["device"],
                bench=d["bench"],
                operator=self.request.user,
                log=d["log"],
                bench_log=d.get("bench_log"),
                program=d.get("program"),
                profile=d.get("profile"),
                method="spectral",
                heading=heading_value(d["heading"]),
                params=form.params(),
                tested_at=d.get("tested_at"),
                idempotency_key=d.get("idempotency_key"),
                environment=form.environment(),
                wording=form_refusal_text,
            )
        except (ValidationError, AnalysisError) as err:
            two_logs = d.get("bench_log") is not None  # add_error drops it from cleaned_data
            profile = _chosen_profile(d)
            cause = err.__cause__ if isinstance(err, ValidationError) else err
            found = (getattr(cause, "params", None) or {}).get("columns")
            if found:  # without the page's script: the pickers offer the columns found
                form.offer_columns(found)
            apply_service_errors(form, err)
            if two_logs and _is_rate_refusal(err):
                # Without the page's script the check before Confirm did not run: say here
                # where the same pair is analysed.
                form.add_error(
                    None,
                    _(
                        "Two logs on their own clocks at this rate are a sea "
                        "trial: upload them at %(url)s"
                    )
                    % {"url": _sea_trial_url(d["device"], profile)},
                )
            return self.form_invalid(form)
        if getattr(run, "replayed", False):
            messages.info(
                self.request,
                _("This form was already sent: it made run %(id)s, nothing more was added.")
                % {"id": run.pk},
            )
        else:
            messages.success(self.request, _("Run %(id)s is queued for analysis.") % {"id": run.pk})
        return self.created(run, reverse("benchruns:run_detail", args=[run.pk]))


class SeriesCreateView(UploadFormView):
    """Upload of a deterministic series: several harmonic logs, or one zip."""

    template_name = "benchruns/series_form.html"
    form_class = SeriesUploadForm

    def get_initial(self):
        initial = super().get_initial()
        for key in ("device", "bench"):
            if self.request.GET.get(key, "").isdigit():
                initial[key] = int(self.request.GET[key])
        return initial

    def form_valid(self, form):
        d = form.cleaned_data
        try:
            series = services.deterministic_series_create(
                device=d["device"],
                bench=d["bench"],
                operator=self.request.user,
                files=d["files"],
                heading=heading_value(d["heading"]),
                tested_at=d.get("tested_at"),
                idempotency_key=d.get("idempotency_key"),
            )
        except (ValidationError, AnalysisError) as err:
            two_logs = d.get("bench_log") is not None  # add_error drops it from cleaned_data
            apply_service_errors(form, err)
            if two_logs and _is_rate_refusal(err):
                # Without the page's script the check before Confirm did not run: say here
                # where the same pair is analysed.
                form.add_error(
                    None,
                    _(
                        "Two logs on their own clocks at this rate are a sea "
                        "trial: upload them at %(url)s"
                    )
                    % {"url": _sea_trial_url(d["device"])},
                )
            return self.form_invalid(form)
        if getattr(series, "replayed", False):
            messages.info(
                self.request,
                _("This form was already sent: it made series %(id)s, nothing more was added.")
                % {"id": series.pk},
            )
        else:
            messages.success(
                self.request, _("Series %(id)s is queued for analysis.") % {"id": series.pk}
            )
        return self.created(series, reverse("benchruns:series_detail", args=[series.pk]))


# ---- run page --------------------------------------------------------------------------------


def deterministic_rows(table: dict | None) -> list[dict]:
    """Rows of the amplitude × period table for the template, the worst cell marked."""
    if not table:
        return []
    worst = table.get("worst") or {}
    rows = []
    for amp, values in zip(table.get("amplitudes_deg", []), table.get("rms_deg", []), strict=False):
        cells = []
        for per, v in zip(table.get("periods_s", []), values, strict=False):
            cells.append(
                {
                    "period_s": per,
                    "rms_deg": v,
                    "worst": (
                        v is not None
                        and amp == worst.get("amplitude_deg")
                        and per == worst.get("period_s")
                    ),
                }
            )
        rows.append({"amplitude_deg": amp, "cells": cells})
    return rows


_BAND_ORDER = {"drift": 0, "motion": 1, "noise": 2}
# Proper names of the estimators, as the literature writes them.
ESTIMATOR_NAMES = {BLACKMAN_TUKEY: gettext_lazy("Blackman–Tukey"), WELCH: gettext_lazy("Welch")}


def band_labels() -> dict:
    """Names of the three frequency bands the error's variance is split into."""
    return {
        "drift": _("below the motion band (drift)"),
        "motion": _("motion band"),
        "noise": _("above the motion band (noise)"),
    }


class RunDetailView(RoleDetailView):
    """The run page: live state until done, then σ, the figures and the comparisons."""

    read_roles = EVERYONE
    template_name = "benchruns/run_detail.html"
    context_object_name = "run"

    def get_queryset(self):
        return BenchRun.objects.select_related(
            "device__device_model__device_type",
            "device__batch",
            "bench",
            "program__profile",
            "program__bench",
            "profile",
            "operator",
            "result",
        ).prefetch_related("file_links__raw_file")

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        run = self.object
        result = getattr(run, "result", None) if run.status == Status.DONE else None
        profile = run.profile or (run.program.profile if run.program else None)
        ctx["profile"] = profile
        ctx["result"] = result
        ctx["status_labels_json"] = json.dumps(status_labels(), ensure_ascii=False)
        ctx["plot_labels"] = plot_labels()
        # as this run names them (its links): the same bytes may be another run's too
        ctx["raw_files"] = selectors.run_files(run)
        # Every showing recomputes the result's and the files' hashes (failures are audited).
        failures = integrity.check_run(run)
        ctx["integrity_failures"] = [{"code": c.code, "message": c.message()} for c in failures]
        ctx["shared_log"] = selectors.shared_log(run=run)
        ctx["live_run"] = selectors.live_run_of(run)
        ctx["environment"] = environment_check(run)
        if result is not None:
            summary = ResultSummary.of(result)
            bands = summary.bands or {}
            names = band_labels()
            ctx["bands"] = sorted(
                ({"key": k, "label": names.get(k, k), **v} for k, v in bands.items()),
                key=lambda b: _BAND_ORDER.get(b["key"], 9),
            )
            ctx["summary"] = summary
            ctx["curves"] = result.curves or {}
            ctx["motion_check"] = result.motion_check
            ctx["motion_invalid"] = run.motion_valid is False
            ctx["prediction"] = summary.prediction
            ctx.update(budget_context(summary))
            method = summary.method
            ctx["estimator"] = ESTIMATOR_NAMES.get(method or "", method)
            source = summary.motion_band_source or ""
            ctx["motion_band_source"] = motion_band_source_text(source)
            # How σ stands against the device's tolerance, and whether a certificate can pass
            # (certification provides it: core.pages).
            ctx.update(
                pages.page_context(
                    "benchruns.run_detail.result", run=run, integrity_failures=failures
                )
            )
        # Beside the result: the sea trials of this device model under the same profile…
        # (through the device model's reverse relation ``sea_trials``).
        trials = run.device.device_model.sea_trials.none()
        if profile is not None:
            trials = (
                run.device.device_model.sea_trials.filter(status=Status.DONE)
                .filter(Q(profile=profile) | Q(derived_profile=profile))
                .select_related("profile", "device")
                .order_by("-trial_date")
            )
        ctx["sea_trials"] = list(trials[:10])
        # …and the device's latest deterministic table.
        series = (
            DeterministicSeries.objects.filter(device=run.device_id, status=Status.DONE)
            .select_related("bench")
            .order_by("-tested_at")
            .first()
        )
        ctx["series"] = series
        ctx["deterministic_rows"] = deterministic_rows(series.table if series else None)
        return ctx


@role_required(read=(QA_LEAD, ADMIN), write=(QA_LEAD, ADMIN))
def run_justify_shared_log(request, pk: int):
    """``POST reason`` → a QA lead's justification for certifying a run whose log is another
    device's too; back to the run page with what happened."""
    run = get_object_or_404(BenchRun, pk=pk)
    back = reverse("benchruns:run_detail", args=[run.pk]) + "#shared-log"
    if request.method != "POST":
        return HttpResponseRedirect(back)
    try:
        services.bench_run_justify_shared_log(
            run=run, lead=request.user, reason=request.POST.get("reason", "")
        )
    except ValidationError as err:
        messages.error(request, " ".join(err.messages))
    else:
        messages.success(
            request,
            _(
                "The justification is recorded; the run may be certified "
                "if its other conditions hold."
            ),
        )
    return HttpResponseRedirect(back)


def _float_or_none(text: str | None):
    text = (text or "").strip().replace(",", ".")
    if not text:
        return None
    try:
        return float(text)
    except ValueError:
        raise ValidationError(
            _("“%(v)s” is not a number.") % {"v": text}, code="environment_not_a_number"
        ) from None


@role_required(read=QA, write=QA)
def run_record_environment(request, pk: int):
    """``POST temperature, humidity, supply_voltage[, reason]`` → the run's conditions
    recorded by QA (audited); back to the run page."""
    run = get_object_or_404(BenchRun, pk=pk)
    back = reverse("benchruns:run_detail", args=[run.pk]) + "#environment"
    if request.method != "POST":
        return HttpResponseRedirect(back)
    try:
        services.bench_run_record_environment(
            run=run,
            operator=request.user,
            temperature=_float_or_none(request.POST.get("temperature")),
            humidity=_float_or_none(request.POST.get("humidity")),
            supply_voltage=_float_or_none(request.POST.get("supply_voltage")),
            reason=request.POST.get("reason", ""),
        )
    except ValidationError as err:
        messages.error(request, " ".join(err.messages))
    else:
        messages.success(request, _("The environmental conditions are recorded."))
    return HttpResponseRedirect(back)


# ---- raw files -------------------------------------------------------------------------------


@role_required(read=RAW_READERS)
def raw_file_download(request, pk: int):
    """Stream a raw file from storage, byte for byte, and record the download in the audit.

    Its bytes are hashed before and while they are served; a changed file is refused (409).
    """
    raw = get_object_or_404(RawFile, pk=pk)
    # ?run=<id> / ?trial=<id>: the name that run or trial uploaded the file under
    found, name = selectors.raw_file_owner_name(raw=raw, query=request.GET)
    if not found:
        raise Http404
    try:
        return raw_file_response(raw=raw, user=request.user, via="web", name=name)
    except IntegrityFailure as exc:
        return integrity_error_page(request, [exc.check])


# ---- lists -----------------------------------------------------------------------------------


class RunListView(FilteredListView):
    read_roles = EVERYONE
    template_name = "benchruns/run_list.html"
    context_object_name = "runs"
    filter_form_class = RunFilterForm
    sort_fields = {
        "run": "pk",
        "tested": "tested_at",
        "device": "device__serial",
        "bench": "bench__code",
        "status": "status",
        "sigma": "sigma_deg",
        "mean": "mean_deg",
    }

    def base_queryset(self):
        return BenchRun.objects.select_related(
            "device__device_model", "bench", "program", "profile", "operator"
        ).order_by("-tested_at", "-pk")

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["live_runs"] = selectors.live_runs_listed()
        return ctx

    def filter(self, qs, data):
        if data.get("status"):
            qs = qs.filter(status=data["status"])
        if data.get("device_model"):
            qs = qs.filter(device__device_model=data["device_model"])
        if data.get("serial"):
            qs = qs.filter(device__serial__icontains=data["serial"].strip())
        if data.get("bench"):
            qs = qs.filter(bench=data["bench"])
        if data.get("profile"):
            p = data["profile"]
            qs = qs.filter(Q(profile=p) | Q(program__profile=p))
        if data.get("sigma_min") is not None:
            qs = qs.filter(sigma_deg__gte=data["sigma_min"])
        if data.get("sigma_max") is not None:
            qs = qs.filter(sigma_deg__lte=data["sigma_max"])
        if data.get("flagged"):
            qs = qs.filter(Q(bench_in_calibration=False) | Q(motion_valid=False))
        if data.get("tested_from"):
            qs = qs.filter(tested_at__date__gte=data["tested_from"])
        if data.get("tested_to"):
            qs = qs.filter(tested_at__date__lte=data["tested_to"])
        if data.get("q"):
            text = data["q"].strip()
            qs = qs.filter(
                Q(device__serial__icontains=text)
                | Q(device__device_model__name__icontains=text)
                | Q(device__device_model__manufacturer__icontains=text)
                | Q(bench__code__icontains=text)
                | Q(program__code__icontains=text)
                | Q(profile__name__icontains=text)
                | Q(operator__username__icontains=text)
                | Q(operator__last_name__icontains=text)
            )
        return qs


class SeriesListView(FilteredListView):
    read_roles = EVERYONE
    template_name = "benchruns/series_list.html"
    context_object_name = "series_list"

    def base_queryset(self):
        return DeterministicSeries.objects.select_related(
            "device__device_model", "bench", "operator"
        ).order_by("-tested_at", "-pk")


class SeriesDetailView(RoleDetailView):
    read_roles = EVERYONE
    template_name = "benchruns/series_detail.html"
    context_object_name = "series"

    def get_queryset(self):
        return DeterministicSeries.objects.select_related(
            "device__device_model__device_type", "bench", "operator"
        )

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["cells"] = list(self.object.runs.select_related("raw_file"))
        ctx["rows"] = deterministic_rows(self.object.table)
        ctx["status_labels_json"] = json.dumps(status_labels(), ensure_ascii=False)
        return ctx
