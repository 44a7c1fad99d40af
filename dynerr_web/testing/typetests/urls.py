from django.urls import path

from . import views

app_name = "typetests"
urlpatterns = [
    path("type-tests/devices/<int:device_pk>/", views.DeviceRecordView.as_view(), name="record"),
    path(
        "type-tests/devices/<int:device_pk>/tests/<int:item_pk>/upload/",
        views.ResultUploadView.as_view(),
        name="upload",
    ),
    path("type-tests/results/<int:pk>/", views.ResultDetailView.as_view(), name="result_detail"),
    path(
        "type-tests/models/<int:model_pk>/plan/new/",
        views.PlanCreateView.as_view(),
        name="plan_new",
    ),
    path("type-tests/plans/<int:pk>/", views.PlanDetailView.as_view(), name="plan_detail"),
    path("type-tests/plans/<int:pk>/add/", views.PlanItemAddView.as_view(), name="item_add"),
    path("type-tests/planned/<int:pk>/edit/", views.PlanItemEditView.as_view(), name="item_edit"),
]
