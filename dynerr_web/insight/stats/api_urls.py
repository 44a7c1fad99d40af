from django.urls import path

from . import api

urlpatterns = [
    path("stats/summary/", api.SummaryAPI.as_view(), name="stats-api-summary"),
    path("stats/capability/", api.CapabilityAPI.as_view(), name="stats-api-capability"),
    path("stats/histogram/", api.HistogramAPI.as_view(), name="stats-api-histogram"),
    path("stats/control-chart/", api.ControlChartAPI.as_view(), name="stats-api-control-chart"),
    path("stats/benches/", api.BenchComparisonAPI.as_view(), name="stats-api-benches"),
    path("stats/sea-trials/", api.SeaTrialComparisonAPI.as_view(), name="stats-api-sea-trials"),
    path("stats/failures/", api.FailureCategoriesAPI.as_view(), name="stats-api-failures"),
    path("stats/batches/", api.BatchListAPI.as_view(), name="stats-api-batches"),
    path("stats/batches/<int:pk>/", api.BatchDetailAPI.as_view(), name="stats-api-batch"),
    path("stats/devices/<int:pk>/", api.DeviceHistoryAPI.as_view(), name="stats-api-device"),
]
