"""Filter form of the bench list."""

from __future__ import annotations

from django import forms
from django.utils.translation import gettext_lazy as _

from .models import Axis

__all__ = ["BenchFilterForm", "BenchForm"]


class BenchFilterForm(forms.Form):
    CALIBRATION_CHOICES = [
        ("", _("any")),
        ("out", _("out of calibration")),
        ("soon", _("due within 30 days")),
        ("ok", _("in calibration")),
    ]
    axis = forms.ChoiceField(
        label=_("Axis"), required=False, choices=[("", _("any")), *list(Axis.choices)]
    )
    calibration = forms.ChoiceField(
        label=_("Calibration"), required=False, choices=CALIBRATION_CHOICES
    )


class BenchForm(forms.Form):
    """A bench's registry data (QA leads); the code and axis are fixed once created."""

    code = forms.SlugField(label=_("Code"), max_length=50)
    name = forms.CharField(label=_("Name"), max_length=120)
    axis = forms.ChoiceField(label=_("Axis"), choices=Axis.choices)
    max_angle_deg = forms.FloatField(label=_("Max angle, °"))
    max_rate_dps = forms.FloatField(label=_("Max rate, °/s"))
    max_accel_dps2 = forms.FloatField(label=_("Max acceleration, °/s²"))
    f_min_hz = forms.FloatField(label=_("Lowest frequency, Hz"))
    f_max_hz = forms.FloatField(label=_("Highest frequency, Hz"))
    reference_sensor = forms.CharField(label=_("Reference sensor"), max_length=200)
    calibration_certificate = forms.CharField(
        label=_("Calibration certificate"), required=False, max_length=100
    )
    calibrated_on = forms.DateField(
        label=_("Calibrated on"), required=False, widget=forms.DateInput(attrs={"type": "date"})
    )
    calibration_due = forms.DateField(
        label=_("Calibration due"), widget=forms.DateInput(attrs={"type": "date"})
    )
    ref_uncertainty_deg = forms.FloatField(label=_("Reference uncertainty, °"), required=False)
    ref_uncertainty_k = forms.FloatField(
        label=_("Coverage factor of the reference uncertainty"), initial=2.0
    )
    ref_scale_error = forms.FloatField(
        label=_("Reference scale error limit (relative)"), required=False
    )
    timing_uncertainty_s = forms.FloatField(
        label=_("Synchronisation uncertainty limit, s"), required=False
    )
    reason = forms.CharField(label=_("Reason for the change"), required=False, max_length=200)

    def __init__(self, *args, editing: bool = False, **kwargs):
        super().__init__(*args, **kwargs)
        if editing:
            del self.fields["code"]
            del self.fields["axis"]
        else:
            del self.fields["reason"]
