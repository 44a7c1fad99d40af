"""URL map. Each domain app owns its HTML routes (``urls.py``) and API routes (``api_urls.py``)."""

from django.contrib import admin
from django.contrib.auth import views as auth_views
from django.contrib.auth.decorators import login_not_required
from django.urls import include, path
from django.views.generic import RedirectView
from django.views.i18n import set_language
from drf_spectacular.views import SpectacularAPIView, SpectacularSwaggerSplitView

from dynerr_web.core import views as core_views
from dynerr_web.core.lockout import LockoutAuthenticationForm

DOMAIN_APPS = (
    "core",
    "devices",
    "benches",
    "seastates",
    "benchruns",
    "references",
    "certificates",
    "standards",
    "notifications",
    "stats",
    "home",
)

handler404 = "dynerr_web.core.views.page_not_found"

api_patterns = [path("", include(f"dynerr_web.{app}.api_urls")) for app in DOMAIN_APPS]

urlpatterns = [
    # The language is chosen before logging in too (login and public verification pages).
    path("i18n/setlang/", login_not_required(set_language), name="set_language"),
    path("healthz", core_views.healthz, name="healthz"),
    path("api/v1/", include(api_patterns)),
    path("api/schema/", SpectacularAPIView.as_view(), name="api-schema"),
    # The split view serves its start-up script as a file: no inline script under the CSP.
    path("api/docs/", SpectacularSwaggerSplitView.as_view(url_name="api-schema"), name="api-docs"),
    # Raw files moved from the benchruns app to their own (issue 10): old admin links still land.
    path(
        "admin/benchruns/rawfile/",
        RedirectView.as_view(
            url="/admin/rawfiles/rawfile/",
            permanent=True,
            query_string=True,
            http_method_names=["get", "head"],
        ),
    ),
    path(
        "admin/benchruns/rawfile/<path:rest>",
        RedirectView.as_view(
            url="/admin/rawfiles/rawfile/%(rest)s",
            permanent=True,
            query_string=True,
            http_method_names=["get", "head"],
        ),
    ),
    path("admin/", admin.site.urls),
    # Log in and out and change one's password; no e-mail password reset (accounts are
    # managed by the lab's administrator).
    path(
        "login/",
        auth_views.LoginView.as_view(authentication_form=LockoutAuthenticationForm),
        name="login",
    ),
    path("logout/", auth_views.LogoutView.as_view(), name="logout"),
    path("password_change/", auth_views.PasswordChangeView.as_view(), name="password_change"),
    path(
        "password_change/done/",
        auth_views.PasswordChangeDoneView.as_view(),
        name="password_change_done",
    ),
]
urlpatterns += [path("", include(f"dynerr_web.{app}.urls")) for app in DOMAIN_APPS]
# MEDIA is never served directly: raw files and PDFs go through role-checked views.
