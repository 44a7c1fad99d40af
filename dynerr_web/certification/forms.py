"""Forms of the certificate pages: filters, prepare, sign, revoke, tolerances, verification."""

from __future__ import annotations

import re
from typing import cast

from django import forms
from django.utils.text import format_lazy
from django.utils.translation import gettext_lazy as _

from dynerr_web.core.models import AuditEntry
from dynerr_web.lab.seastates.models import SeaStateProfile
from dynerr_web.registry.models import DeviceModel

from .models import Certificate, DecisionRule, ImpactReview, Tolerance, Verdict
from .presets import TOLERANCE_PRESETS

__all__ = [
    "AuditFilterForm",
    "CertificateFilterForm",
    "DiscardForm",
    "ImpactReviewForm",
    "OutOfToleranceForm",
    "PrepareForm",
    "RevokeForm",
    "SignForm",
    "ToleranceForm",
    "VerifyLookupForm",
    "VerifyUploadForm",
    "normalise_certificate_number",
]

MAX_VERIFY_UPLOAD_MB = 20


_ANY = _("any")


def _blank(choices):
    return [("", _ANY), *choices]


class CertificateFilterForm(forms.Form):
    q = forms.CharField(label=_("Number or serial"), required=False)
    state = forms.ChoiceField(
        label=_("State"), required=False, choices=_blank(Certificate.State.choices)
    )
    verdict = forms.ChoiceField(label=_("Verdict"), required=False, choices=_blank(Verdict.choices))
    year = forms.IntegerField(label=_("Year"), required=False, min_value=2000, max_value=2999)
    device_model = forms.ModelChoiceField(
        label=_("Device model"),
        required=False,
        queryset=DeviceModel.objects.order_by("manufacturer", "name"),
    )
    issued_from = forms.DateField(
        label=_("Issued from"), required=False, widget=forms.DateInput(attrs={"type": "date"})
    )
    issued_to = forms.DateField(
        label=_("to"), required=False, widget=forms.DateInput(attrs={"type": "date"})
    )

    def filters(self) -> dict:
        """The valid fields' values (a bad one is shown with its error, not applied)."""
        if not self.is_bound:
            return {}
        self.is_valid()
        d = dict(self.cleaned_data)
        if d.get("device_model"):
            d["device_model"] = d["device_model"].pk
        return {k: v for k, v in d.items() if v not in (None, "")}


class PrepareForm(forms.Form):
    # the querysets come with the form (__init__)
    tolerance: forms.ModelChoiceField[Tolerance] = forms.ModelChoiceField(
        label=_("Tolerance"), queryset=None, empty_label=None
    )
    supersedes: forms.ModelChoiceField[Certificate] = forms.ModelChoiceField(
        label=_("Replaces (revoked certificate)"),
        queryset=None,
        required=False,
        help_text=_(
            "A revoked certificate of this device that this one corrects (ISO/IEC 17025 §7.8.8)."
        ),
    )
    remarks = forms.CharField(
        label=_("Remarks for the reviewer"),
        required=False,
        widget=forms.Textarea(attrs={"rows": 3}),
    )

    def __init__(self, *args, tolerances, replaceable, **kwargs):
        super().__init__(*args, **kwargs)
        cast(forms.ModelChoiceField, self.fields["tolerance"]).queryset = tolerances
        cast(forms.ModelChoiceField, self.fields["supersedes"]).queryset = replaceable


class SignForm(forms.Form):
    password = forms.CharField(
        label=_("Your password"),
        strip=False,
        widget=forms.PasswordInput(attrs={"autocomplete": "current-password"}),
        help_text=_("Re-entering your password signs the certificate with the meaning “approved”."),
    )
    function = forms.CharField(
        label=_("Your function"),
        max_length=120,
        required=False,
        help_text=_("Printed under your signature; empty: “Quality assurance lead”."),
    )
    confirm = forms.BooleanField(
        label=_("I have reviewed the figures and approve this certificate.")
    )


class RevokeForm(forms.Form):
    reason = forms.CharField(
        label=_("Reason"), widget=forms.Textarea(attrs={"rows": 3}), max_length=2000
    )
    prepare_replacement = forms.BooleanField(
        label=_("Prepare the replacement draft myself now"),
        required=False,
        initial=False,
        help_text=_(
            "Unticked, a QA operator prepares the replacement from this certificate's "
            "page, after correcting the device's data if that was wrong, and you can "
            "sign it. Ticked, you prepare it now with the device's current data, and "
            "another QA lead must sign it (the preparer never signs)."
        ),
    )
    password = forms.CharField(
        label=_("Your password"),
        strip=False,
        widget=forms.PasswordInput(attrs={"autocomplete": "current-password"}),
    )


class DiscardForm(forms.Form):
    reason = forms.CharField(label=_("Why is the draft set aside?"), max_length=2000)


def normalise_certificate_number(text: str) -> str:
    """``DE-YYYY-NNNNNN`` from what a person types: case, spaces and missing dashes forgiven.

    ``" de 2026 000123 "``, ``"de-2026-000123"`` and ``"DE2026000123"`` all give
    ``"DE-2026-000123"``; anything else is returned upper-cased without spaces (and then
    simply not found).
    """
    compact = re.sub(r"[\s\-‐-―]+", "", text or "").upper()
    m = re.fullmatch(r"DE(\d{4})(\d{6})", compact)
    if m:
        return f"DE-{m.group(1)}-{m.group(2)}"
    return re.sub(r"\s+", "", text or "").upper()


class VerifyLookupForm(forms.Form):
    number = forms.CharField(
        label=_("Certificate number"),
        max_length=40,
        strip=True,
        widget=forms.TextInput(attrs={"placeholder": "DE-2026-000123"}),
    )

    def clean_number(self):
        number = normalise_certificate_number(self.cleaned_data["number"])
        if not re.fullmatch(r"DE-\d{4}-\d{6}", number):
            raise forms.ValidationError(_("A number reads DE-YYYY-NNNNNN."), code="invalid")
        return number


class VerifyUploadForm(forms.Form):
    pdf = forms.FileField(
        label=_("The PDF you hold"),
        help_text=format_lazy(
            _(
                "It is compared with the one issued (SHA-256) "
                "and its digital signature is validated. Up "
                "to {mb} MB."
            ),
            mb=MAX_VERIFY_UPLOAD_MB,
        ),
    )

    def clean_pdf(self):
        f = self.cleaned_data["pdf"]
        if f.size > MAX_VERIFY_UPLOAD_MB * 1024 * 1024:
            raise forms.ValidationError(
                _("The file is larger than %(mb)s MB.") % {"mb": MAX_VERIFY_UPLOAD_MB},
                code="file_too_large",
            )
        return f


class ToleranceForm(forms.Form):
    """A tolerance from a preset (limits from the standard) or with limits typed in."""

    device_model = forms.ModelChoiceField(
        label=_("Device model"),
        queryset=DeviceModel.objects.select_related("device_type").order_by("manufacturer", "name"),
    )
    profile = forms.ModelChoiceField(
        label=_("Sea-state profile"),
        queryset=SeaStateProfile.objects.defer("spectrum").order_by("family", "-version"),
    )
    preset = forms.ChoiceField(
        label=_("Standard (preset)"),
        required=False,
        choices=[
            ("", _("none: type the limits")),
            *[(k, p.name) for k, p in TOLERANCE_PRESETS.items()],
        ],
    )
    error_model = forms.ChoiceField(
        label=_("How an amplitude limit is compared with σ"),
        required=False,
        choices=[
            ("gaussian", _("Gaussian error, 95 % bound: k = 2")),
            ("sinusoidal", _("sinusoidal error, amplitude: k = √2")),
        ],
        initial="gaussian",
    )
    latitude_deg = forms.FloatField(
        label=_("Latitude of the test, °"),
        required=False,
        min_value=-70,
        max_value=70,
        help_text=_("For limits stated as … · sec φ."),
    )
    decision_rule = forms.ChoiceField(
        label=_("Decision rule"), choices=DecisionRule.choices, initial=DecisionRule.GUARDED
    )
    name = forms.CharField(label=_("Name"), required=False, max_length=160)
    sigma_limit_deg = forms.FloatField(label=_("Limit L on k·σ, °"), required=False, min_value=0)
    sigma_factor = forms.FloatField(label=_("k"), required=False, initial=1.0, min_value=0)
    source_clause = forms.CharField(label=_("Source clause"), required=False, max_length=300)
    comparison_note = forms.CharField(label=_("How σ is compared"), required=False, max_length=500)
    band_lo_hz = forms.FloatField(label=_("Band from, Hz"), required=False, min_value=0)
    band_hi_hz = forms.FloatField(
        label=_("Band to, Hz (empty: Nyquist)"), required=False, min_value=0
    )
    band_sigma_limit_deg = forms.FloatField(
        label=_("Limit on k·σ in the band, °"), required=False, min_value=0
    )
    mean_limit_deg = forms.FloatField(label=_("Limit on |mean|, °"), required=False, min_value=0)
    reason = forms.CharField(label=_("Reason (audit trail)"), required=False, max_length=500)

    def clean(self):
        d = super().clean()
        assert d is not None  # Form.clean returns cleaned_data
        if not d.get("preset"):
            if not d.get("sigma_limit_deg"):
                self.add_error(
                    "sigma_limit_deg",
                    forms.ValidationError(
                        _("Give the limit, or choose a preset."), code="limit_or_preset_required"
                    ),
                )
            if not d.get("name"):
                self.add_error(
                    "name", forms.ValidationError(_("Name the tolerance."), code="name_required")
                )
        return d


class AuditFilterForm(forms.Form):
    model = forms.ChoiceField(label=_("Record type"), required=False)
    action = forms.ChoiceField(
        label=_("Action"), required=False, choices=_blank(AuditEntry.Action.choices)
    )
    actor = forms.CharField(label=_("User"), required=False, max_length=150)
    object_pk = forms.CharField(label=_("Record id"), required=False, max_length=64)
    since = forms.DateField(
        label=_("From"), required=False, widget=forms.DateInput(attrs={"type": "date"})
    )
    until = forms.DateField(
        label=_("to"), required=False, widget=forms.DateInput(attrs={"type": "date"})
    )
    q = forms.CharField(label=_("Text"), required=False, max_length=200)

    def __init__(self, *args, models: list[str], labels: dict[str, str] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        labels = labels or {}
        cast(forms.ChoiceField, self.fields["model"]).choices = _blank(
            sorted(((m, labels.get(m, m)) for m in models), key=lambda c: str(c[1]))
        )

    def filters(self) -> dict:
        """The valid filters; the invalid ones are named by :meth:`filter_errors`."""
        if not self.is_bound:
            return {}
        self.is_valid()
        return {
            k: v
            for k, v in self.cleaned_data.items()
            if v not in (None, "") and k not in self.errors
        }

    def filter_errors(self) -> list[tuple[str, str]]:
        """``(field name, "<label>: <why> This filter was not applied.")`` per refused value."""
        if not self.is_bound or self.is_valid():
            return []
        return [
            (
                name,
                _("%(label)s: %(error)s This filter was not applied.")
                % {"label": self.fields[name].label, "error": e},
            )
            for name, errors in self.errors.items()
            if name in self.fields
            for e in errors
        ]


_DATE = forms.DateInput(attrs={"type": "date"})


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
