"""Pages of the notifications: everyone's e-mail preference; the QA leads' and admins' own
webhook subscribers (list, create, edit) and their delivery log."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, cast

from django.contrib import messages
from django.core.exceptions import ValidationError
from django.http import Http404, HttpResponseRedirect
from django.shortcuts import render
from django.urls import reverse
from django.utils.translation import gettext as _
from django.views.generic import FormView

from dynerr_web.core.roles import EVERYONE, LEADS, has_role
from dynerr_web.core.views import RoleViewMixin, apply_service_errors

from . import selectors, services
from .forms import PreferenceForm, WebhookForm
from .models import NotificationPreference

if TYPE_CHECKING:
    from django.contrib.auth.models import User

__all__ = ["NotificationsView", "WebhookCreateView", "WebhookEditView"]

DELIVERIES_SHOWN = 50


class NotificationsView(RoleViewMixin, FormView):
    """Your e-mail events (every role); a lead's webhooks and their latest deliveries."""

    read_roles = EVERYONE
    write_roles = EVERYONE
    template_name = "notifications/notifications.html"
    form_class = PreferenceForm

    def get_initial(self):
        user = cast("User", self.request.user)  # behind the role check: signed in
        pref = NotificationPreference.objects.filter(user=user).first()
        return {"email_events": pref.email_events if pref else []}

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        user = self.request.user
        ctx["manages_webhooks"] = has_role(user, LEADS)
        if ctx["manages_webhooks"]:
            ctx["subscribers"] = list(
                selectors.visible_subscribers(user).select_related("created_by")
            )
            ctx["deliveries"] = list(
                selectors.visible_deliveries(user).select_related("subscriber")[:DELIVERIES_SHOWN]
            )
        return ctx

    def form_valid(self, form):
        try:
            services.notification_preference_set(
                user=self.request.user, email_events=form.cleaned_data["email_events"]
            )
        except ValidationError as err:
            apply_service_errors(form, err)
            return self.form_invalid(form)
        messages.success(self.request, _("Your e-mail notifications are saved."))
        return HttpResponseRedirect(reverse("notifications:settings"))


class _WebhookFormView(RoleViewMixin, FormView):
    read_roles = LEADS
    write_roles = LEADS
    template_name = "core/registry_form.html"
    form_class = WebhookForm
    editing = False
    object: Any = None

    if TYPE_CHECKING:

        def heading(self) -> str: ...  # given by each subclass

    def get_form_kwargs(self):
        kw = super().get_form_kwargs()
        kw["editing"] = self.editing
        return kw

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx.update(
            heading=self.heading(),
            object=self.object,
            cancel_url=reverse("notifications:settings"),
            submit=_("Save the changes") if self.editing else _("Create"),
            breadcrumbs=[(reverse("notifications:settings"), _("Notifications"))],
        )
        return ctx


class WebhookCreateView(_WebhookFormView):
    """A new webhook subscriber; its secret is shown once on the answer page."""

    def heading(self) -> str:
        return _("New webhook")

    def form_valid(self, form):
        data = form.cleaned_data
        try:
            sub = services.webhook_subscriber_create(
                name=data["name"],
                url=data["url"],
                events=data["events"],
                secret=data.get("secret") or None,
                user=self.request.user,
            )
        except ValidationError as err:
            apply_service_errors(form, err)
            return self.form_invalid(form)
        return render(
            self.request,
            "notifications/webhook_created.html",
            {"subscriber": sub, "secret": sub.secret},
        )


class WebhookEditView(_WebhookFormView):
    """Change one of your own webhook subscribers (any, for an administrator)."""

    editing = True

    def dispatch(self, request, *args, **kwargs):
        if request.user.is_authenticated:
            obj = selectors.visible_subscribers(request.user).filter(pk=kwargs["pk"]).first()
            if obj is None and has_role(request.user, LEADS):
                raise Http404  # another lead's subscriber is not theirs to see
            self.object = obj
        return super().dispatch(request, *args, **kwargs)

    def heading(self) -> str:
        return _("Webhook %(name)s") % {"name": self.object.name}

    def get_initial(self):
        sub = self.object
        return {"name": sub.name, "url": sub.url, "events": sub.events, "active": sub.active}

    def form_valid(self, form):
        data = dict(form.cleaned_data)
        if not data.get("secret"):
            data.pop("secret", None)
        changes = {k: v for k, v in data.items() if getattr(self.object, k) != v}
        if not changes:
            form.add_error(None, _("Nothing was changed."))
            return self.form_invalid(form)
        try:
            sub = services.webhook_subscriber_update(
                subscriber=self.object, user=self.request.user, **changes
            )
        except ValidationError as err:
            apply_service_errors(form, err)
            return self.form_invalid(form)
        messages.success(self.request, _("%(obj)s saved.") % {"obj": sub.name})
        return HttpResponseRedirect(reverse("notifications:settings"))
