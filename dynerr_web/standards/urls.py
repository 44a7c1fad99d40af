from django.urls import path

from . import views

app_name = "standards"
urlpatterns = [
    path("standards/", views.StandardListView.as_view(), name="standard_list"),
    path("standards/new/", views.StandardCreateView.as_view(), name="standard_create"),
    path("standards/due/", views.DueView.as_view(), name="due"),
    path("standards/<int:pk>/", views.StandardDetailView.as_view(), name="standard_detail"),
    path("standards/<int:pk>/impact/", views.ImpactView.as_view(), name="impact"),
    path(
        "standards/calibrations/<int:pk>/file",
        views.calibration_file_download,
        name="calibration_file",
    ),
]
