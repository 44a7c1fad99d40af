from rest_framework.routers import SimpleRouter

from . import api

router = SimpleRouter(trailing_slash=True)
router.register("profiles", api.ProfileViewSet, basename="api-profile")
router.register("programs", api.ProgramViewSet, basename="api-program")
urlpatterns = router.urls
