"""The reference-standard pages (namespace ``standards``): the lab's list, form, file and due
list, and certification's standard and impact pages (URLs unchanged)."""

from django.urls import path

from dynerr_web.certification import standard_pages
from dynerr_web.lab.standards import views

app_name = "standards"
urlpatterns = [
    path("standards/", views.StandardListView.as_view(), name="standard_list"),
    path("standards/new/", views.StandardCreateView.as_view(), name="standard_create"),
    path("standards/due/", views.DueView.as_view(), name="due"),
    path(
        "standards/<int:pk>/", standard_pages.StandardDetailView.as_view(), name="standard_detail"
    ),
    path("standards/<int:pk>/impact/", standard_pages.ImpactView.as_view(), name="impact"),
    path(
        "standards/calibrations/<int:pk>/file",
        views.calibration_file_download,
        name="calibration_file",
    ),
]
