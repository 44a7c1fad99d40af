from django.urls import path

from dynerr_web.core.views import job_status

from . import views
from .models import SeaTrialReference

app_name = "references"
urlpatterns = [
    path("sea-trials/", views.TrialListView.as_view(), name="trial_list"),
    path("sea-trials/new/", views.TrialCreateView.as_view(), name="trial_new"),
    path("sea-trials/<int:pk>/", views.TrialDetailView.as_view(), name="trial_detail"),
    path(
        "sea-trials/<int:pk>/status.json",
        job_status,
        {"model": SeaTrialReference, "detail_url": "references:trial_detail"},
        name="trial_status",
    ),
    path(
        "sea-trials/<int:pk>/derive-profile/",
        views.TrialDeriveProfileView.as_view(),
        name="trial_derive",
    ),
]
