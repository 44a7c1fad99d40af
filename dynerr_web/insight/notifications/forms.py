"""Forms of the notifications page: your e-mail events, a webhook subscriber."""

from __future__ import annotations

from django import forms
from django.utils.translation import gettext_lazy as _

from .models import Event


class PreferenceForm(forms.Form):
    email_events = forms.MultipleChoiceField(
        label=_("E-mail me when"),
        choices=Event.choices,
        required=False,
        widget=forms.CheckboxSelectMultiple,
        help_text=_("Sent to the e-mail address of your account; none by default."),
    )


class WebhookForm(forms.Form):
    name = forms.CharField(label=_("Name"), max_length=120)
    # A plain text field: the service words every refusal (scheme, https, address) with a code.
    url = forms.CharField(
        label=_("URL"),
        max_length=500,
        help_text=_("https:// and a public address; private and loopback hosts are refused."),
    )
    events = forms.MultipleChoiceField(
        label=_("Events"), choices=Event.choices, widget=forms.CheckboxSelectMultiple
    )
    secret = forms.CharField(
        label=_("Secret"),
        min_length=16,
        max_length=128,
        required=False,
        widget=forms.PasswordInput(render_value=False),
        help_text=_("At least 16 characters; leave empty for a random one (shown once)."),
    )

    def __init__(self, *args, editing: bool = False, **kwargs):
        super().__init__(*args, **kwargs)
        self.editing = editing
        if editing:
            self.fields["active"] = forms.BooleanField(label=_("Active"), required=False)
            self.fields["secret"].help_text = _("Leave empty to keep the current secret.")
