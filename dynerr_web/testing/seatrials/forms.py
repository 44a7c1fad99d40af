"""Forms of the sea-trial pages (input only; the services read and check the logs)."""

from __future__ import annotations

from django import forms
from django.utils.translation import gettext_lazy as _

from analysis.estimators import DEFAULT_ESTIMATOR
from dynerr_web.lab.benches.models import Axis
from dynerr_web.lab.seastates.forms import SMOOTHING
from dynerr_web.lab.seastates.models import SeaStateProfile
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.registry.models import Device, DeviceModel
from dynerr_web.testing.benchruns.forms import (
    ESTIMATOR_CHOICES,
    HEADING_CHOICES,
    DeviceChoiceField,
    IdempotentUploadForm,
)

__all__ = ["DeriveProfileForm", "SeaTrialForm", "TrialFilterForm"]


class SeaTrialForm(IdempotentUploadForm):
    name = forms.CharField(label=_("Name"), max_length=160)
    device_model = forms.ModelChoiceField(
        label=_("Device model"), queryset=DeviceModel.objects.all()
    )
    device = DeviceChoiceField(
        label=_("Device (optional)"),
        required=False,
        queryset=Device.objects.select_related("device_model").order_by("device_model", "serial"),
    )
    vessel = forms.CharField(label=_("Vessel"), max_length=160)
    displacement_t = forms.FloatField(label=_("Displacement, t"), required=False, min_value=0)
    axis = forms.ChoiceField(
        label=_("Axis compared"),
        choices=Axis.choices,
        help_text=_("Yaw compares headings (the error wraps at ±180°)."),
    )
    heading = forms.ChoiceField(label=_("Heading"), choices=HEADING_CHOICES, initial="auto")
    reference_instrument = forms.CharField(
        label=_("Reference instrument"),
        max_length=200,
        help_text=_("E.g. a FOG strapdown INS, a Seapath, a gyrocompass."),
    )
    trial_date = forms.DateField(
        label=_("Trial date"), widget=forms.DateInput(attrs={"type": "date"})
    )
    profile = forms.ModelChoiceField(
        label=_("Compared under profile"),
        required=False,
        queryset=SeaStateProfile.objects.order_by("family", "-version"),
        help_text=_("Bench runs of the same model under this profile are shown beside it."),
    )
    estimator = forms.ChoiceField(
        label=_("Method"), choices=ESTIMATOR_CHOICES, initial=DEFAULT_ESTIMATOR
    )
    compensate_latency = forms.BooleanField(
        label=_("Compensate the device's latency"), required=False
    )
    reference_log = forms.FileField(
        label=_("Reference instrument log"),
        widget=forms.ClearableFileInput(attrs={"data-preview-role": RawFile.Role.REFERENCE_LOG}),
        help_text=_("NMEA 0183 or CSV, on its own clock."),
    )
    device_log = forms.FileField(
        label=_("Device log"),
        widget=forms.ClearableFileInput(attrs={"data-preview-role": RawFile.Role.DEVICE_LOG}),
        help_text=_("NMEA 0183 or CSV, on its own clock; aligned to the reference."),
    )

    def clean(self):
        data = super().clean()
        assert data is not None  # Form.clean returns cleaned_data
        dev, model = data.get("device"), data.get("device_model")
        if dev is not None and model is not None and dev.device_model_id != model.pk:
            self.add_error(
                "device",
                forms.ValidationError(
                    _("This device is not of the chosen model."), code="device_wrong_model"
                ),
            )
        return data


class DeriveProfileForm(forms.Form):
    name = forms.CharField(label=_("Profile name"), max_length=160)
    family = forms.SlugField(label=_("Profile family"), max_length=80, required=False)
    band_lo_hz = forms.FloatField(label=_("Band from, Hz"), required=False, min_value=0)
    band_hi_hz = forms.FloatField(label=_("Band to, Hz"), required=False, min_value=0)
    smoothing = forms.ChoiceField(
        label=_("Smoothing (the variance is kept)"), choices=SMOOTHING, initial="log"
    )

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
        elif lo is not None and hi <= lo:
            self.add_error(
                "band_hi_hz",
                forms.ValidationError(
                    _("The band must end above where it starts."), code="band_order"
                ),
            )
        return data

    def band(self):
        d = self.cleaned_data
        if d.get("band_lo_hz") is None:
            return None
        return (d["band_lo_hz"], d["band_hi_hz"])


class TrialFilterForm(forms.Form):
    device_model = forms.ModelChoiceField(
        label=_("Device model"), required=False, queryset=DeviceModel.objects.all()
    )
    axis = forms.ChoiceField(
        label=_("Axis"), required=False, choices=[("", _("any")), *Axis.choices]
    )
