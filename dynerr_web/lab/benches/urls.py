from django.urls import path

from . import views

app_name = "benches"
urlpatterns = [
    path("benches/", views.BenchListView.as_view(), name="bench_list"),
    path("benches/new/", views.BenchCreateView.as_view(), name="bench_new"),
    path("benches/<int:pk>/", views.BenchDetailView.as_view(), name="bench_detail"),
    path("benches/<int:pk>/edit/", views.BenchEditView.as_view(), name="bench_edit"),
]
