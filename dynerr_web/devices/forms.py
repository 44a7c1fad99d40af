"""Filter forms of the device and batch lists."""

from __future__ import annotations

from django import forms
from django.utils.translation import gettext_lazy as _

from .models import Customer, Device, DeviceModel, DeviceType, ProductionBatch

__all__ = ["BatchFilterForm", "CustomerAssignForm", "CustomerFilterForm", "CustomerForm",
           "DeviceFilterForm"]


class DeviceFilterForm(forms.Form):
    q = forms.CharField(label=_("Serial number"), required=False,
                        widget=forms.TextInput(attrs={"type": "search", "size": 14}))
    device_model = forms.ModelChoiceField(
        label=_("Device model"), required=False,
        queryset=DeviceModel.objects.select_related("device_type"))
    batch = forms.ModelChoiceField(label=_("Batch"), required=False,
                                   queryset=ProductionBatch.objects.all())
    device_type = forms.ModelChoiceField(label=_("Device type"), required=False,
                                         queryset=DeviceType.objects.all())


class BatchFilterForm(forms.Form):
    q = forms.CharField(label=_("Batch"), required=False,
                        widget=forms.TextInput(attrs={"type": "search", "size": 14}))
    device_model = forms.ModelChoiceField(label=_("Device model"), required=False,
                                          queryset=DeviceModel.objects.all())


class CustomerFilterForm(forms.Form):
    q = forms.CharField(label=_("Name or contact"), required=False,
                        widget=forms.TextInput(attrs={"type": "search", "size": 18}))


class CustomerForm(forms.ModelForm):
    reason = forms.CharField(label=_("Reason for the change"), required=False, max_length=500)

    class Meta:
        model = Customer
        fields = ["name", "address", "contact_name", "contact_email", "contact_phone", "notes",
                  "active"]
        widgets = {"address": forms.Textarea(attrs={"rows": 3}),
                   "notes": forms.Textarea(attrs={"rows": 2})}

    def validate_unique(self):
        """The service refuses a taken name with its own message and code."""


class CustomerAssignForm(forms.Form):
    batch = forms.ModelChoiceField(label=_("Batch"), required=False,
                                   queryset=ProductionBatch.objects.order_by("code"))
    device = forms.ModelChoiceField(label=_("or device"), required=False,
                                    queryset=Device.objects.select_related("device_model")
                                    .order_by("device_model__name", "serial"))
    order_reference = forms.CharField(label=_("Order / reference number"), required=False,
                                      max_length=80)

    def clean(self):
        data = super().clean()
        if not data.get("batch") and not data.get("device"):
            raise forms.ValidationError(_("Choose a batch or a device."), code="nothing_chosen")
        return data
