from django.urls import path

from . import views

app_name = "seastates"
urlpatterns = [
    path("profiles/", views.ProfileListView.as_view(), name="profile_list"),
    path("profiles/new/", views.ProfileNewView.as_view(), name="profile_new"),
    path(
        "profiles/new/parametric/",
        views.ProfileCreateView.as_view(kind="parametric"),
        name="profile_new_parametric",
    ),
    path(
        "profiles/new/table/",
        views.ProfileCreateView.as_view(kind="table"),
        name="profile_new_table",
    ),
    path(
        "profiles/new/record/",
        views.ProfileCreateView.as_view(kind="record"),
        name="profile_new_record",
    ),
    path("profiles/<int:pk>/", views.ProfileDetailView.as_view(), name="profile_detail"),
    path(
        "profiles/<int:pk>/new-version/",
        views.ProfileChangeView.as_view(),
        name="profile_new_version",
    ),
    path(
        "profiles/<int:pk>/edit/", views.ProfileChangeView.as_view(edit=True), name="profile_edit"
    ),
    path("profiles/<int:pk>/programs/new/", views.ProgramCreateView.as_view(), name="program_new"),
    path("programs/", views.ProgramListView.as_view(), name="program_list"),
    path("programs/<int:pk>/", views.ProgramDetailView.as_view(), name="program_detail"),
    path("programs/<int:pk>/table.csv", views.program_csv, name="program_csv"),
]
