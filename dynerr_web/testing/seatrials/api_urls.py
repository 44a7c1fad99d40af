from rest_framework.routers import SimpleRouter

from . import api

router = SimpleRouter(trailing_slash=True)
router.register("sea-trials", api.SeaTrialViewSet, basename="api-sea-trial")
urlpatterns = router.urls
