from django.urls import path

from . import views

app_name = "stats"
urlpatterns = [
    path("stats/", views.DashboardView.as_view(), name="dashboard"),
    path("stats/export.<str:fmt>", views.dashboard_export, name="dashboard_export"),
    path("stats/exports/new/<str:fmt>", views.export_start, name="export_start"),
    path("stats/exports/<int:pk>/", views.ExportView.as_view(), name="export"),
    path("stats/exports/<int:pk>/status.json", views.export_status, name="export_status"),
    path("stats/exports/<int:pk>/download", views.export_download, name="export_download"),
    path("stats/batches/<int:pk>/", views.BatchStatsView.as_view(), name="batch"),
    path("stats/batches/<int:pk>/export.<str:fmt>", views.batch_export, name="batch_export"),
    path("stats/devices/<int:pk>/", views.DeviceStatsView.as_view(), name="device"),
    path("stats/devices/<int:pk>/export.<str:fmt>", views.device_export, name="device_export"),
    path(
        "stats/nonconformances/", views.NonConformanceListView.as_view(), name="nonconformance_list"
    ),
    path(
        "stats/nonconformances/<int:pk>/",
        views.NonConformanceDetailView.as_view(),
        name="nonconformance",
    ),
]
