from django.urls import path
from rest_framework.routers import SimpleRouter

from . import api

router = SimpleRouter(trailing_slash=True)
router.register("certificates", api.CertificateViewSet, basename="api-certificate")
router.register("tolerances", api.ToleranceViewSet, basename="api-tolerance")
urlpatterns = [
    # The PDF without the trailing slash too, as documented: /api/v1/certificates/{number}/pdf
    path(
        "certificates/<str:ref>/pdf",
        api.CertificatePdfNoSlash.as_view({"get": "pdf"}),
        name="api-certificate-pdf-noslash",
    ),
    *router.urls,
]
