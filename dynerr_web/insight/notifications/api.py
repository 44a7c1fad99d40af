"""API of the notifications: webhook subscribers (QA leads and admins), the delivery log
(status codes of every attempt), and each user's own e-mail preferences."""

from __future__ import annotations

from drf_spectacular.utils import extend_schema
from rest_framework import mixins, status, viewsets
from rest_framework.response import Response
from rest_framework.views import APIView

from dynerr_web.core.roles import EVERYONE, LEADS

from . import selectors, services
from .models import NotificationPreference
from .serializers import (
    NotificationPreferenceSerializer,
    WebhookDeliverySerializer,
    WebhookSubscriberCreated,
    WebhookSubscriberInput,
    WebhookSubscriberSerializer,
    WebhookSubscriberUpdateInput,
)

__all__ = ["NotificationPreferenceView", "WebhookDeliveryViewSet", "WebhookSubscriberViewSet"]


class WebhookSubscriberViewSet(
    mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet
):
    """Webhook subscribers: a URL (https, public addresses only), the events it wants and a
    secret for the HMAC-SHA256 signature in ``X-Dynerr-Signature`` over
    ``X-Dynerr-Timestamp`` and the body (see README, "Notifications"). A QA lead sees and
    changes the subscribers they created; an administrator all of them."""

    read_roles = LEADS
    write_roles = LEADS
    serializer_class = WebhookSubscriberSerializer

    def get_queryset(self):
        # A lead sees (and so can change) only their own subscribers; an admin sees all.
        return selectors.visible_subscribers(self.request.user)

    @extend_schema(request=WebhookSubscriberInput, responses={201: WebhookSubscriberCreated})
    def create(self, request):
        inp = WebhookSubscriberInput(data=request.data)
        inp.is_valid(raise_exception=True)
        sub = services.webhook_subscriber_create(user=request.user, **inp.validated_data)
        return Response(WebhookSubscriberCreated(sub).data, status=status.HTTP_201_CREATED)

    @extend_schema(request=WebhookSubscriberUpdateInput, responses=WebhookSubscriberSerializer)
    def partial_update(self, request, pk=None):
        inp = WebhookSubscriberUpdateInput(data=request.data, partial=True)
        inp.is_valid(raise_exception=True)
        sub = services.webhook_subscriber_update(
            subscriber=self.get_object(), user=request.user, **inp.validated_data
        )
        return Response(WebhookSubscriberSerializer(sub).data)


class WebhookDeliveryViewSet(
    mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet
):
    """The delivery log, newest first: each event sent to a subscriber, its body, state and
    every attempt with the HTTP status code the receiver answered (a lead's own subscribers;
    every subscriber for an administrator)."""

    read_roles = LEADS
    serializer_class = WebhookDeliverySerializer

    def get_queryset(self):
        return selectors.visible_deliveries(self.request.user)


class NotificationPreferenceView(APIView):
    """Your own e-mail notifications: the events you want by e-mail (none by default)."""

    read_roles = EVERYONE
    write_roles = EVERYONE

    @extend_schema(responses=NotificationPreferenceSerializer)
    def get(self, request):
        pref = NotificationPreference.objects.filter(user=request.user).first()
        return Response({"email_events": pref.email_events if pref else []})

    @extend_schema(
        request=NotificationPreferenceSerializer, responses=NotificationPreferenceSerializer
    )
    def put(self, request):
        inp = NotificationPreferenceSerializer(data=request.data)
        inp.is_valid(raise_exception=True)
        pref = services.notification_preference_set(
            user=request.user, email_events=inp.validated_data["email_events"]
        )
        return Response(NotificationPreferenceSerializer(pref).data)
