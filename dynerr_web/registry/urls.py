from django.urls import path

from . import views

app_name = "devices"
urlpatterns = [
    path("devices/", views.DeviceListView.as_view(), name="device_list"),
    path("devices/new/", views.DeviceCreateView.as_view(), name="device_new"),
    path("devices/<int:pk>/", views.DeviceDetailView.as_view(), name="device_detail"),
    path("devices/<int:pk>/edit/", views.DeviceEditView.as_view(), name="device_edit"),
    path("device-models/", views.DeviceModelListView.as_view(), name="model_list"),
    path("device-models/new/", views.DeviceModelCreateView.as_view(), name="model_new"),
    path("device-models/<int:pk>/edit/", views.DeviceModelEditView.as_view(), name="model_edit"),
    path("batches/", views.BatchListView.as_view(), name="batch_list"),
    path("batches/new/", views.BatchCreateView.as_view(), name="batch_new"),
    path("batches/<int:pk>/", views.BatchDetailView.as_view(), name="batch_detail"),
    path("batches/<int:pk>/edit/", views.BatchEditView.as_view(), name="batch_edit"),
    path("batches/<int:pk>/import/", views.BatchImportView.as_view(), name="batch_import"),
    path("batches/<int:pk>/labels.pdf", views.batch_labels_pdf, name="batch_labels"),
    path("customers/", views.CustomerListView.as_view(), name="customer_list"),
    path("customers/new/", views.CustomerEditView.as_view(), name="customer_new"),
    path("customers/<int:pk>/", views.CustomerDetailView.as_view(), name="customer_detail"),
    path("customers/<int:pk>/edit/", views.CustomerEditView.as_view(), name="customer_edit"),
    path("customers/<int:pk>/assign/", views.CustomerAssignView.as_view(), name="customer_assign"),
]
