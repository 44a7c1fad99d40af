"""Filter forms of the device and batch lists."""

from __future__ import annotations

from typing import cast

from django import forms
from django.utils.translation import gettext_lazy as _

from dynerr_web.core.wording import device_type_name

from .models import ControlRules, Customer, Device, DeviceModel, DeviceType, ProductionBatch

__all__ = [
    "BatchFilterForm",
    "BatchForm",
    "CustomerAssignForm",
    "CustomerFilterForm",
    "CustomerForm",
    "DeviceFilterForm",
    "DeviceForm",
    "DeviceModelForm",
    "SerialImportConfirmForm",
    "SerialImportForm",
]


class DeviceTypeChoiceField(forms.ModelChoiceField):
    """Device types named as the lists name them: a standard type in the active language."""

    def label_from_instance(self, obj) -> str:
        return device_type_name(obj)


class DeviceFilterForm(forms.Form):
    q = forms.CharField(
        label=_("Serial number"),
        required=False,
        widget=forms.TextInput(attrs={"type": "search", "size": 14}),
    )
    device_model = forms.ModelChoiceField(
        label=_("Device model"),
        required=False,
        queryset=DeviceModel.objects.select_related("device_type"),
    )
    batch = forms.ModelChoiceField(
        label=_("Batch"), required=False, queryset=ProductionBatch.objects.all()
    )
    device_type = DeviceTypeChoiceField(
        label=_("Device type"), required=False, queryset=DeviceType.objects.all()
    )


class BatchFilterForm(forms.Form):
    q = forms.CharField(
        label=_("Batch"),
        required=False,
        widget=forms.TextInput(attrs={"type": "search", "size": 14}),
    )
    device_model = forms.ModelChoiceField(
        label=_("Device model"), required=False, queryset=DeviceModel.objects.all()
    )


# ---- registry forms (QA leads): the services do the checks, the forms only type the input ----

_DATE = forms.DateInput(attrs={"type": "date"})


class DeviceModelForm(forms.Form):
    device_type = DeviceTypeChoiceField(label=_("Device type"), queryset=DeviceType.objects.all())
    manufacturer = forms.CharField(label=_("Manufacturer"), max_length=120)
    name = forms.CharField(label=_("Model"), max_length=120)
    description = forms.CharField(
        label=_("Description"), required=False, widget=forms.Textarea(attrs={"rows": 3})
    )
    resolution_deg = forms.FloatField(
        label=_("Resolution, °"),
        required=False,
        help_text=_(
            "Quantisation step of the device's output (for the uncertainty budget); "
            "empty when finer than its log's digits."
        ),
    )
    control_rules = forms.ChoiceField(
        label=_("Control-chart run rules"),
        choices=ControlRules.choices,
        required=False,
        initial=ControlRules.WESTERN_ELECTRIC,
        help_text=_(
            "Patterns of the statistics page's control chart that signal a batch out of control."
        ),
    )
    reason = forms.CharField(label=_("Reason for the change"), required=False, max_length=200)

    def __init__(self, *args, editing: bool = False, **kwargs):
        super().__init__(*args, **kwargs)
        if editing:
            del self.fields["device_type"]  # what it measures is fixed
        else:
            del self.fields["reason"]

    def clean_control_rules(self) -> str:
        """Not posted: the model's current rules (editing) or Western Electric (new)."""
        return (
            self.cleaned_data.get("control_rules")
            or self.initial.get("control_rules")
            or ControlRules.WESTERN_ELECTRIC
        )


class BatchForm(forms.Form):
    device_model = forms.ModelChoiceField(
        label=_("Device model"), queryset=DeviceModel.objects.all()
    )
    code = forms.CharField(label=_("Batch"), max_length=60)
    produced_on = forms.DateField(label=_("Produced on"), required=False, widget=_DATE)
    notes = forms.CharField(
        label=_("Notes"), required=False, widget=forms.Textarea(attrs={"rows": 3})
    )
    reason = forms.CharField(label=_("Reason for the change"), required=False, max_length=200)

    def __init__(self, *args, editing: bool = False, **kwargs):
        super().__init__(*args, **kwargs)
        if editing:
            del self.fields["device_model"]  # its devices are of that model
        else:
            del self.fields["reason"]


class DeviceForm(forms.Form):
    device_model = forms.ModelChoiceField(
        label=_("Device model"), queryset=DeviceModel.objects.all()
    )
    serial = forms.CharField(label=_("Serial number"), max_length=60)
    batch = forms.ModelChoiceField(
        label=_("Batch"),
        required=False,
        queryset=ProductionBatch.objects.select_related("device_model"),
    )
    firmware = forms.CharField(label=_("Firmware"), required=False, max_length=60)
    received_on = forms.DateField(label=_("Received on"), required=False, widget=_DATE)
    reason = forms.CharField(
        label=_("Reason for the change"),
        required=False,
        max_length=200,
        help_text=_(
            "Recorded in the audit trail, e.g. “firmware was wrong on certificate DYN-2026-0012”."
        ),
    )

    def __init__(self, *args, editing: bool = False, device=None, **kwargs):
        super().__init__(*args, **kwargs)
        if device is not None:
            # The serial and the model identify the device: only its data changes.
            del self.fields["device_model"]
            del self.fields["serial"]
            batch = cast(forms.ModelChoiceField, self.fields["batch"])
            batch.queryset = ProductionBatch.objects.filter(device_model_id=device.device_model_id)
        else:
            del self.fields["reason"]


class SerialImportForm(forms.Form):
    file = forms.FileField(
        label=_("Spreadsheet of serial numbers (CSV or XLSX)"),
        help_text=_(
            "A header row with “serial” and optionally “firmware” and “received_on” "
            "(YYYY-MM-DD), or one column of serials."
        ),
        widget=forms.ClearableFileInput(attrs={"accept": ".csv,.txt,.xlsx"}),
    )


class SerialImportConfirmForm(forms.Form):
    payload = forms.CharField(widget=forms.HiddenInput)


class CustomerFilterForm(forms.Form):
    q = forms.CharField(
        label=_("Name or contact"),
        required=False,
        widget=forms.TextInput(attrs={"type": "search", "size": 18}),
    )


class CustomerForm(forms.ModelForm):
    reason = forms.CharField(label=_("Reason for the change"), required=False, max_length=500)

    class Meta:
        model = Customer
        fields = [
            "name",
            "address",
            "contact_name",
            "contact_email",
            "contact_phone",
            "notes",
            "active",
        ]
        widgets = {
            "address": forms.Textarea(attrs={"rows": 3}),
            "notes": forms.Textarea(attrs={"rows": 2}),
        }

    def validate_unique(self):
        """The service refuses a taken name with its own message and code."""


class CustomerAssignForm(forms.Form):
    batch = forms.ModelChoiceField(
        label=_("Batch"), required=False, queryset=ProductionBatch.objects.order_by("code")
    )
    device = forms.ModelChoiceField(
        label=_("or device"),
        required=False,
        queryset=Device.objects.select_related("device_model").order_by(
            "device_model__name", "serial"
        ),
    )
    order_reference = forms.CharField(
        label=_("Order / reference number"), required=False, max_length=80
    )

    def clean(self):
        data = super().clean()
        assert data is not None  # Form.clean returns cleaned_data
        if not data.get("batch") and not data.get("device"):
            raise forms.ValidationError(_("Choose a batch or a device."), code="nothing_chosen")
        return data
