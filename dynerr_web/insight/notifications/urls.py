from django.urls import path

from . import views

app_name = "notifications"
urlpatterns = [
    path("notifications/", views.NotificationsView.as_view(), name="settings"),
    path("notifications/webhooks/new/", views.WebhookCreateView.as_view(), name="webhook_new"),
    path(
        "notifications/webhooks/<int:pk>/edit/",
        views.WebhookEditView.as_view(),
        name="webhook_edit",
    ),
]
