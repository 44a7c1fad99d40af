"""API serializers of the notifications."""

from __future__ import annotations

from rest_framework import serializers

from .models import (
    Event,
    NotificationPreference,
    WebhookAttempt,
    WebhookDelivery,
    WebhookSubscriber,
)


class WebhookSubscriberSerializer(serializers.ModelSerializer):
    class Meta:
        model = WebhookSubscriber
        fields = ["id", "name", "url", "events", "active", "created_at"]


class WebhookSubscriberCreated(WebhookSubscriberSerializer):
    """The created subscriber with its secret (shown this once)."""

    class Meta(WebhookSubscriberSerializer.Meta):
        fields = [*WebhookSubscriberSerializer.Meta.fields, "secret"]


class WebhookSubscriberInput(serializers.Serializer):
    name = serializers.CharField(max_length=120)
    url = serializers.URLField(max_length=500)
    events = serializers.ListField(
        child=serializers.ChoiceField(choices=Event.choices), allow_empty=False
    )
    secret = serializers.CharField(min_length=16, max_length=128, required=False)


class WebhookSubscriberUpdateInput(WebhookSubscriberInput):
    active = serializers.BooleanField(required=False)


class WebhookAttemptSerializer(serializers.ModelSerializer):
    class Meta:
        model = WebhookAttempt
        fields = ["at", "status_code", "error", "duration_ms"]


class WebhookDeliverySerializer(serializers.ModelSerializer):
    """One delivery of the log: the event, the body sent, its state and every attempt with
    the receiver's HTTP status code (null when no answer came)."""

    attempt_log = WebhookAttemptSerializer(many=True, read_only=True)

    class Meta:
        model = WebhookDelivery
        fields = [
            "id",
            "subscriber",
            "event",
            "object_type",
            "object_pk",
            "payload",
            "state",
            "attempts",
            "last_status_code",
            "created_at",
            "delivered_at",
            "attempt_log",
        ]


class NotificationPreferenceSerializer(serializers.ModelSerializer):
    email_events = serializers.ListField(child=serializers.ChoiceField(choices=Event.choices))

    class Meta:
        model = NotificationPreference
        fields = ["email_events"]
