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
    """A calibration certificate imported from its DCC: the file; when the DCC states several
    angle results (a calibration at several points), the page holds the file (``held``, its
    SHA-256) and asks which result the bench uses (``result``, one choice per result)."""

    dcc_file = forms.FileField(
        label=_("DCC file (XML)"),
        required=False,
        help_text=_(
            "PTB Digital Calibration Certificate 3.3.0: number, issuer, dates, the angle result "
            "with U and k are read from it."
        ),
        widget=forms.ClearableFileInput(attrs={"accept": ".xml,application/xml,text/xml"}),
    )
    held = forms.CharField(required=False, widget=forms.HiddenInput, max_length=64)
    result = forms.ChoiceField(
        label=_("Result the bench uses"),
        required=False,
        help_text=_(
            "The DCC states several angle results with an uncertainty: choose the point (or "
            "quantity) whose U the bench's uncertainty budget takes."
        ),
    )

    def __init__(self, *args, results=(), held_name: str = "", **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if results:
            field = self.fields["result"]
            assert isinstance(field, forms.ChoiceField)
            field.choices = [("", "—")] + [(r.key, r.label) for r in results]
            self.fields["result"].required = True
            if held_name:
                self.fields["dcc_file"].help_text = _(
                    "Held: %(name)s. Leave empty to import the held file, or choose another."
                ) % {"name": held_name}
        else:
            del self.fields["result"]

    def clean(self):
        data = super().clean() or {}
        if not data.get("dcc_file") and not data.get("held"):
            self.add_error("dcc_file", forms.ValidationError(_("Choose a file."), code="required"))
        return data
