"""URL map. Each domain app owns its HTML routes (``urls.py``) and API routes (``api_urls.py``)."""

from django.apps import apps as django_apps
from django.contrib import admin
from django.contrib.auth import views as auth_views
from django.contrib.auth.decorators import login_not_required
from django.urls import include, path
from django.views.generic import RedirectView
from django.views.i18n import set_language
from drf_spectacular.views import SpectacularAPIView, SpectacularSwaggerSplitView

from dynerr_web.core import views as core_views
from dynerr_web.core.audit import audit_label
from dynerr_web.core.lockout import LockoutAuthenticationForm

# The page and API URL modules, in the order their patterns are tried.
PAGE_URLS = (
    "dynerr_web.core.urls",
    "dynerr_web.registry.urls",
    "dynerr_web.lab.benches.urls",
    "dynerr_web.lab.seastates.urls",
    "dynerr_web.testing.benchruns.urls",
    "dynerr_web.testing.seatrials.urls",
    "dynerr_web.testing.typetests.urls",
    "dynerr_web.certification.urls",
    "dynerr_web.certification.standards_urls",
    "dynerr_web.insight.notifications.urls",
    "dynerr_web.insight.stats.urls",
    "dynerr_web.insight.home.urls",
)
API_URLS = (
    "dynerr_web.core.api_urls",
    "dynerr_web.registry.api_urls",
    "dynerr_web.lab.benches.api_urls",
    "dynerr_web.lab.seastates.api_urls",
    "dynerr_web.lab.standards.api_urls",
    "dynerr_web.testing.benchruns.api_urls",
    "dynerr_web.testing.seatrials.api_urls",
    "dynerr_web.testing.typetests.api_urls",
    "dynerr_web.certification.api_urls",
    "dynerr_web.insight.notifications.api_urls",
    "dynerr_web.insight.stats.api_urls",
    "dynerr_web.insight.home.api_urls",
)

handler404 = "dynerr_web.core.views.page_not_found"


def former_admin_redirects() -> list:
    """The admin addresses of a model's former app (its audit label's: ``/admin/benchruns/
    benchrun/…``) redirect to its context's (``/admin/testing/benchrun/…``): links kept from
    before the raw files (issue 10) and the contexts (issue 20) moved still land."""
    out = []
    for model in django_apps.get_models():
        former, _, name = audit_label(model).partition(".")
        if former == model._meta.app_label:
            continue
        new = f"/admin/{model._meta.app_label}/{name}/"
        for suffix, target in (("", new), ("<path:rest>", new + "%(rest)s")):
            view = RedirectView.as_view(
                url=target, permanent=True, query_string=True, http_method_names=["get", "head"]
            )
            out.append(path(f"admin/{former}/{name}/{suffix}", view))
    return out


api_patterns = [path("", include(module)) for module in API_URLS]

urlpatterns = [
    # The language is chosen before logging in too (login and public verification pages).
    path("i18n/setlang/", login_not_required(set_language), name="set_language"),
    path("healthz", core_views.healthz, name="healthz"),
    path("api/v1/", include(api_patterns)),
    path("api/schema/", SpectacularAPIView.as_view(), name="api-schema"),
    # The split view serves its start-up script as a file: no inline script under the CSP.
    path("api/docs/", SpectacularSwaggerSplitView.as_view(url_name="api-schema"), name="api-docs"),
    *former_admin_redirects(),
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
urlpatterns += [path("", include(module)) for module in PAGE_URLS]
# MEDIA is never served directly: raw files and PDFs go through role-checked views.
