"""Forms of the bench-run pages: the run upload, the deterministic series upload, list filters.

The forms only collect and type the user's choices; every check of the files and of their
consistency is made by :mod:`dynerr_web.testing.benchruns.services`, every check of the
analysis options by :class:`analysis.options.AnalysisOptions` (the form words its refusals).
"""

from __future__ import annotations

import uuid
from typing import TYPE_CHECKING, cast

from django import forms
from django.utils.translation import gettext_lazy as _

from analysis.errors import OptionError
from analysis.estimators import BLACKMAN_TUKEY, DEFAULT_ESTIMATOR, ESTIMATORS, WELCH
from analysis.options import COLUMN_OPTIONS, AnalysisOptions
from dynerr_web.core.refusals import SPLIT_CONTROL
from dynerr_web.lab.benches.models import Bench
from dynerr_web.lab.seastates.models import BenchProgram, SeaStateProfile
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.registry.models import Device, DeviceModel

from .models import Status
from .services import option_text

if TYPE_CHECKING:
    from django.http import QueryDict

__all__ = [
    "COLUMN_FIELDS",
    "ESTIMATOR_CHOICES",
    "HEADING_CHOICES",
    "ColumnPickerField",
    "IdempotentUploadForm",
    "MultipleFileField",
    "PreviewForm",
    "RunFilterForm",
    "RunUploadForm",
    "SeriesUploadForm",
    "heading_value",
]

# The names are analysis.estimators'; the words for them are ours (translated).
_ESTIMATOR_LABELS = {
    BLACKMAN_TUKEY: _("Blackman–Tukey (correlation functions, formula 2)"),
    WELCH: _("Welch (averaged segments)"),
}
ESTIMATOR_CHOICES = [(name, _ESTIMATOR_LABELS[name]) for name in ESTIMATORS]
HEADING_CHOICES = [
    ("auto", _("from the device type")),
    ("yes", _("yes: heading, the error wraps at ±180°")),
    ("no", _("no: roll or pitch angle")),
]


def heading_value(choice: str) -> bool | None:
    """The service's ``heading`` argument for a HEADING_CHOICES value."""
    return {"yes": True, "no": False}.get(choice)


class DeviceChoiceField(forms.ModelChoiceField):
    """The device picker: a ``<select>`` that static/js/picker.js makes searchable (a filter
    box above it narrows hundreds of serials as one types; without script it is a plain
    select)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault(
            "widget",
            forms.Select(
                attrs={
                    "data-searchable": "",
                    "data-search-label": _("Find a serial number or model"),
                }
            ),
        )
        super().__init__(*args, **kwargs)

    def label_from_instance(self, obj: Device) -> str:
        return f"{obj.device_model} #{obj.serial}"


class ProgramChoiceField(forms.ModelChoiceField):
    def label_from_instance(self, obj: BenchProgram) -> str:
        return f"{obj.code} ({obj.bench.code}, {obj.profile})"


class BenchChoiceField(forms.ModelChoiceField):
    def label_from_instance(self, obj: Bench) -> str:
        return f"{obj.code} · {obj.name} ({obj.get_axis_display()})"


#: The column pickers of the upload form, named as the reader's (and the API's) options.
COLUMN_FIELDS = COLUMN_OPTIONS
#: The upload form's field showing a refused analysis option (the option's own field else).
_OPTION_FIELDS = {"band": "band_hi_hz", "on_gap": "split_at_gap"}


class ColumnPickerField(forms.CharField):
    """One of the log's columns, chosen by the operator when the reader does not recognise
    its name. A ``<select>`` whose options are the columns the preview found: the page's
    script fills them from the preview (static/js/upload.js); without script the server
    fills them after a refusal that lists the columns (:meth:`set_columns`). Empty: the
    reader recognises the column by its name. Any text is accepted here: the reader refuses
    a name the file does not have, with the columns it has."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("required", False)
        kwargs.setdefault("max_length", 200)
        kwargs.setdefault("widget", forms.Select(attrs={"data-column-picker": ""}))
        super().__init__(*args, **kwargs)
        self.set_columns([])

    def set_columns(self, names, chosen: str | None = None) -> None:
        """The select's options: "by its name" and `names` (and `chosen`, kept when sent)."""
        options = [str(n) for n in names]
        if chosen and chosen not in options:
            options.append(chosen)
        self.widget.choices = [("", _("recognised by its name")), *((n, n) for n in options)]


class MultipleFileInput(forms.ClearableFileInput):
    allow_multiple_selected = True


class MultipleFileField(forms.FileField):
    """A file input that takes several files at once (returns a list)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("widget", MultipleFileInput())
        super().__init__(*args, **kwargs)

    def clean(self, data, initial=None):
        single = super().clean
        if isinstance(data, (list, tuple)):
            return [single(d, initial) for d in data]
        return [single(data, initial)] if data else single(data, initial)


def _devices():
    return Device.objects.select_related("device_model").order_by(
        "device_model__manufacturer", "device_model__name", "serial"
    )


def new_upload_token() -> str:
    return uuid.uuid4().hex


class IdempotentUploadForm(forms.Form):
    """An upload form with a hidden per-form token: submitting the same form twice (a double
    click, a browser re-post after a timeout) makes one object, not two
    (:mod:`dynerr_web.core.idempotency`)."""

    idempotency_key = forms.CharField(
        widget=forms.HiddenInput, required=False, max_length=200, initial=new_upload_token
    )

    def renew_token(self) -> None:
        """A fresh token for the form shown again (the sent one belongs to another upload)."""
        if self.is_bound:
            # a bound upload form's data is the request's QueryDict
            data = cast("QueryDict", self.data).copy()
            data[self.add_prefix("idempotency_key")] = new_upload_token()
            self.data = data


class RunUploadForm(IdempotentUploadForm):
    device = DeviceChoiceField(label=_("Device"), queryset=_devices())
    bench = BenchChoiceField(label=_("Bench"), queryset=Bench.objects.order_by("code"))
    program = ProgramChoiceField(
        label=_("Bench program"),
        required=False,
        queryset=BenchProgram.objects.select_related("bench", "profile").order_by("code"),
        help_text=_("What the bench ran. A program implies its profile."),
    )
    profile = forms.ModelChoiceField(
        label=_("or sea-state profile"),
        required=False,
        queryset=SeaStateProfile.objects.order_by("family", "-version"),
        help_text=_("When the motion was not one of the stored programs."),
    )
    estimator = forms.ChoiceField(
        label=_("Method"), choices=ESTIMATOR_CHOICES, initial=DEFAULT_ESTIMATOR
    )
    heading = forms.ChoiceField(label=_("Heading"), choices=HEADING_CHOICES, initial="auto")
    log = forms.FileField(
        label=_("Log file"),
        widget=forms.ClearableFileInput(attrs={"data-preview-role": RawFile.Role.LOG}),
        help_text=_(
            "CSV with time, bench reference and device columns; or the device log "
            "(CSV or NMEA 0183) when the bench log comes separately."
        ),
    )
    bench_log = forms.FileField(
        label=_("Bench log (optional)"),
        required=False,
        widget=forms.ClearableFileInput(attrs={"data-preview-role": RawFile.Role.BENCH_LOG}),
        help_text=_("The bench reference on its own clock; the two logs are aligned."),
    )
    time_col = ColumnPickerField(label=_("Time column"))
    reference_col = ColumnPickerField(label=_("Reference column (bench)"))
    device_col = ColumnPickerField(label=_("Device column"))
    split_at_gap = forms.BooleanField(
        label=SPLIT_CONTROL,
        required=False,
        help_text=_(
            "When the logs have a hole in time: evaluate the longest part between holes "
            "instead of refusing them (the result says so)."
        ),
    )
    max_lag_s = forms.FloatField(
        label=_("Maximum lag, s"),
        required=False,
        min_value=0.01,
        help_text=_("Blackman–Tukey only; default from the record."),
    )
    band_lo_hz = forms.FloatField(label=_("Band of interest from, Hz"), required=False, min_value=0)
    band_hi_hz = forms.FloatField(label=_("to, Hz"), required=False, min_value=0)
    compensate_latency = forms.BooleanField(
        label=_("Compensate the device's latency"),
        required=False,
        help_text=_("Shift the device by its estimated delay before computing the error."),
    )
    tested_at = forms.DateTimeField(
        label=_("Tested at"),
        required=False,
        widget=forms.DateTimeInput(attrs={"type": "datetime-local"}),
        help_text=_("Default: now. The bench's calibration is checked on this date."),
    )
    ambient_temperature_c = forms.FloatField(
        label=_("Ambient temperature, °C"),
        required=False,
        min_value=-80,
        max_value=100,
        help_text=_("During the run; required when the device model limits it."),
    )
    relative_humidity_pct = forms.FloatField(
        label=_("Relative humidity, %"), required=False, min_value=0, max_value=100
    )
    supply_voltage_v = forms.FloatField(
        label=_("Supply voltage, V"), required=False, min_value=0, max_value=1000
    )

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if self.is_bound:  # a column sent is kept among the options of its picker
            for name in COLUMN_FIELDS:
                chosen = self.data.get(self.add_prefix(name)) or None
                self.fields[name].set_columns([], chosen)  # type: ignore[attr-defined]

    def offer_columns(self, names) -> None:
        """The pickers list `names` (the columns a refusal found), each keeping its choice."""
        for name in COLUMN_FIELDS:
            chosen = self.data.get(self.add_prefix(name)) if self.is_bound else None
            self.fields[name].set_columns(names, chosen or None)  # type: ignore[attr-defined]

    def environment(self) -> dict:
        """Conditions for ``bench_run_create(environment=...)``."""
        d = self.cleaned_data
        return {
            "temperature": d.get("ambient_temperature_c"),
            "humidity": d.get("relative_humidity_pct"),
            "supply_voltage": d.get("supply_voltage_v"),
        }

    def clean(self):
        data = super().clean()
        assert data is not None  # Form.clean returns cleaned_data
        lo, hi = data.get("band_lo_hz"), data.get("band_hi_hz")
        if (lo is None) != (hi is None):
            self.add_error(
                "band_hi_hz",
                forms.ValidationError(
                    _("Give both ends of the band, or neither."), code="band_incomplete"
                ),
            )
        else:
            self._check_options()
        if not data.get("program") and not data.get("profile"):
            self.add_error(
                "program",
                forms.ValidationError(
                    _("Name the program or the sea-state profile the bench ran."),
                    code="program_or_profile_required",
                ),
            )
        return data

    def _check_options(self) -> None:
        """The options chosen, checked by :class:`~analysis.options.AnalysisOptions`; a refusal
        on its control, in the service's words (a band that does not end above its start in
        the form's own)."""
        try:
            AnalysisOptions.from_params(self._stated_params())
        except OptionError as err:
            field = _OPTION_FIELDS.get(err.option, err.option)
            text = (
                _("The band must end above where it starts.")
                if err.code == "band_order"
                else option_text(err)
            )
            self.add_error(
                field if field in self.fields else None,
                forms.ValidationError(text, code=err.code),
            )

    def params(self) -> dict:
        """Analysis options for ``bench_run_create(params=...)`` (checked by :meth:`clean`)."""
        return AnalysisOptions.from_params(self._stated_params()).to_params()

    def _stated_params(self) -> dict:
        """The ``params`` the form's controls state (a control left empty states nothing)."""
        d = self.cleaned_data
        params: dict = {"estimator": d["estimator"]} if d.get("estimator") else {}
        if d.get("max_lag_s"):
            params["max_lag_s"] = d["max_lag_s"]
        if d.get("band_lo_hz") is not None and d.get("band_hi_hz") is not None:
            params["band"] = [d["band_lo_hz"], d["band_hi_hz"]]
        if d.get("compensate_latency"):
            params["compensate_latency"] = True
        for name in COLUMN_FIELDS:
            if d.get(name):
                params[name] = d[name]
        if d.get("split_at_gap"):
            params["on_gap"] = "split"
        return params


class SeriesUploadForm(IdempotentUploadForm):
    device = DeviceChoiceField(label=_("Device"), queryset=_devices())
    bench = BenchChoiceField(label=_("Bench"), queryset=Bench.objects.order_by("code"))
    heading = forms.ChoiceField(label=_("Heading"), choices=HEADING_CHOICES, initial="auto")
    # a field named like BaseForm.files (the uploads): the metaclass moves the field into
    # base_fields, so the attribute stays the uploads at run time; the stubs see a clash
    files = MultipleFileField(  # type: ignore[assignment]
        label=_("Harmonic run logs"),
        widget=MultipleFileInput(attrs={"data-preview-role": RawFile.Role.HARMONIC_LOG}),
        help_text=_(
            "One log per amplitude × period, named like A5_T7.csv (±5°, 7 s), or one zip of them."
        ),
    )
    tested_at = forms.DateTimeField(
        label=_("Tested at"),
        required=False,
        widget=forms.DateTimeInput(attrs={"type": "datetime-local"}),
    )


class PreviewForm(forms.Form):
    file = forms.FileField()
    role = forms.ChoiceField(choices=RawFile.Role.choices)
    time_col = forms.CharField(required=False, max_length=200)
    reference_col = forms.CharField(required=False, max_length=200)
    device_col = forms.CharField(required=False, max_length=200)

    def columns(self) -> dict:
        """The column choices sent with the file (empty ones left out)."""
        return {k: self.cleaned_data[k] for k in COLUMN_FIELDS if self.cleaned_data.get(k)}


class RunFilterForm(forms.Form):
    status = forms.ChoiceField(
        label=_("Status"), required=False, choices=[("", _("any")), *list(Status.choices)]
    )
    device_model = forms.ModelChoiceField(
        label=_("Device model"), required=False, queryset=DeviceModel.objects.all()
    )
    serial = forms.CharField(
        label=_("Serial number"),
        required=False,
        widget=forms.TextInput(attrs={"type": "search", "size": 12}),
    )
    bench = forms.ModelChoiceField(
        label=_("Bench"), required=False, queryset=Bench.objects.order_by("code")
    )
    profile = forms.ModelChoiceField(
        label=_("Profile"), required=False, queryset=SeaStateProfile.objects.all()
    )
    sigma_min = forms.FloatField(
        label=_("σ from, °"),
        required=False,
        widget=forms.NumberInput(attrs={"step": "any", "size": 6}),
    )
    sigma_max = forms.FloatField(
        label=_("σ to, °"),
        required=False,
        widget=forms.NumberInput(attrs={"step": "any", "size": 6}),
    )
    flagged = forms.BooleanField(label=_("flagged only"), required=False)
    tested_from = forms.DateField(
        label=_("Tested from"), required=False, widget=forms.DateInput(attrs={"type": "date"})
    )
    tested_to = forms.DateField(
        label=_("to"), required=False, widget=forms.DateInput(attrs={"type": "date"})
    )
    q = forms.CharField(
        label=_("Text"),
        required=False,
        max_length=100,
        help_text=_("Serial, model, bench, program, profile or operator"),
        widget=forms.TextInput(attrs={"type": "search", "size": 14}),
    )

    def clean(self):
        data = super().clean()
        assert data is not None  # Form.clean returns cleaned_data
        lo, hi = data.get("tested_from"), data.get("tested_to")
        if lo and hi and hi < lo:
            self.add_error(
                "tested_to",
                forms.ValidationError(
                    _("The date range ends before it starts."), code="empty_date_range"
                ),
            )
        lo, hi = data.get("sigma_min"), data.get("sigma_max")
        if lo is not None and hi is not None and hi < lo:
            self.add_error(
                "sigma_max",
                forms.ValidationError(
                    _("The σ range ends below where it starts."), code="empty_sigma_range"
                ),
            )
        return data
