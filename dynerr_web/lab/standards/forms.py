"""Forms of the reference-standard pages."""

from __future__ import annotations

from django import forms
from django.utils.translation import gettext_lazy as _

from dynerr_web.lab.benches.models import Bench

from .models import ReferenceStandard

__all__ = ["CalibrationDccForm", "CalibrationForm", "StandardForm"]

_DATE = forms.DateInput(attrs={"type": "date"})


class StandardForm(forms.Form):
    code = forms.SlugField(label=_("Code"), max_length=60)
    name = forms.CharField(label=_("Name"), max_length=200)
    manufacturer = forms.CharField(label=_("Manufacturer"), max_length=120, required=False)
    model_name = forms.CharField(label=_("Model"), max_length=120, required=False)
    serial = forms.CharField(label=_("Serial number"), max_length=100, required=False)
    kind = forms.ChoiceField(label=_("Kind"), choices=ReferenceStandard.Kind.choices)
    bench = forms.ModelChoiceField(
        label=_("Bench"), queryset=Bench.objects.order_by("code"), required=False
    )


class CalibrationForm(forms.Form):
    certificate_number = forms.CharField(
        label=_("Certificate number"), max_length=100, required=False
    )
    issuer = forms.CharField(label=_("Issued by"), max_length=200, required=False)
    calibrated_on = forms.DateField(label=_("Calibrated on"), widget=_DATE)
    due_on = forms.DateField(label=_("Calibration due"), widget=_DATE)
    uncertainty_deg = forms.FloatField(label=_("Expanded uncertainty, °"), required=False)
    uncertainty_k = forms.FloatField(label=_("Coverage factor k"), initial=2.0)
    file = forms.FileField(label=_("Certificate file"), required=False)


class CalibrationDccForm(forms.Form):
    """A calibration certificate imported from its DCC: the file is the only field."""

    dcc_file = forms.FileField(
        label=_("DCC file (XML)"),
        help_text=_(
            "PTB Digital Calibration Certificate 3.3.0: number, issuer, dates, the angle result "
            "with U and k are read from it."
        ),
        widget=forms.ClearableFileInput(attrs={"accept": ".xml,application/xml,text/xml"}),
    )
