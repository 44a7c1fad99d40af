"""Forms of the reference-standard pages."""

from __future__ import annotations

from django import forms
from django.utils.translation import gettext_lazy as _

from dynerr_web.benches.models import Bench

from .models import ImpactReview, ReferenceStandard

__all__ = ["CalibrationForm", "ImpactReviewForm", "OutOfToleranceForm", "StandardForm"]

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


class OutOfToleranceForm(forms.Form):
    since = forms.DateField(label=_("Out of tolerance since"), widget=_DATE)
    reason = forms.CharField(
        label=_("How was it found?"), max_length=2000, widget=forms.Textarea(attrs={"rows": 3})
    )


class ImpactReviewForm(forms.Form):
    """The review of one certificate (its id comes in the ``certificate`` POST field)."""

    decision = forms.ChoiceField(label=_("Decision"), choices=ImpactReview.Decision.choices)
    reason = forms.CharField(
        label=_("Reason"), max_length=2000, widget=forms.Textarea(attrs={"rows": 2})
    )
    password = forms.CharField(
        label=_("Your password"),
        strip=False,
        widget=forms.PasswordInput(attrs={"autocomplete": "current-password"}),
    )
