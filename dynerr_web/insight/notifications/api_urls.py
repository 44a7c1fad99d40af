from django.urls import path
from rest_framework.routers import SimpleRouter

from . import api

router = SimpleRouter(trailing_slash=True)
router.register("webhooks", api.WebhookSubscriberViewSet, basename="api-webhook")
router.register("webhook-deliveries", api.WebhookDeliveryViewSet, basename="api-webhook-delivery")
urlpatterns = [
    *router.urls,
    path(
        "notification-preferences/",
        api.NotificationPreferenceView.as_view(),
        name="api-notification-preferences",
    ),
]
