from django.urls import path

from dynerr_web.core.views import job_status

from . import views
from .live import views as live_views
from .models import BenchRun, DeterministicSeries

app_name = "benchruns"
urlpatterns = [
    path("runs/", views.RunListView.as_view(), name="run_list"),
    path("runs/new/", views.RunCreateView.as_view(), name="run_new"),
    path("runs/preview/", views.run_preview, name="run_preview"),
    path("runs/check/", views.run_check, name="run_check"),
    path("runs/<int:pk>/", views.RunDetailView.as_view(), name="run_detail"),
    path(
        "runs/<int:pk>/status.json",
        job_status,
        {"model": BenchRun, "detail_url": "benchruns:run_detail"},
        name="run_status",
    ),
    path("runs/<int:pk>/shared-log/", views.run_justify_shared_log, name="run_justify_shared_log"),
    path("runs/<int:pk>/environment/", views.run_record_environment, name="run_record_environment"),
    path("runs/live/<int:pk>/", live_views.LiveRunDetailView.as_view(), name="live_detail"),
    path("runs/live/<int:pk>/state.json", live_views.live_run_state_json, name="live_state"),
    path("runs/live/<int:pk>/events/", live_views.live_run_events, name="live_events"),
    path("runs/live/<int:pk>/stop/", live_views.live_run_stop_view, name="live_stop"),
    path("series/", views.SeriesListView.as_view(), name="series_list"),
    path("series/new/", views.SeriesCreateView.as_view(), name="series_new"),
    path("series/<int:pk>/", views.SeriesDetailView.as_view(), name="series_detail"),
    path(
        "series/<int:pk>/status.json",
        job_status,
        {"model": DeterministicSeries, "detail_url": "benchruns:series_detail"},
        name="series_status",
    ),
    path("files/<int:pk>/download/", views.raw_file_download, name="raw_file_download"),
]
