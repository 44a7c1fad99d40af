"""The insight context's models (Django finds an app's models here)."""

from .notifications.models import (
    Event,
    NotificationPreference,
    WebhookAttempt,
    WebhookDelivery,
    WebhookSubscriber,
)
from .stats.models import CountingRun, Disposition, NonConformance, RunTally, StatsExport

__all__ = [
    "CountingRun",
    "Disposition",
    "Event",
    "NonConformance",
    "NotificationPreference",
    "RunTally",
    "StatsExport",
    "WebhookAttempt",
    "WebhookDelivery",
    "WebhookSubscriber",
]
