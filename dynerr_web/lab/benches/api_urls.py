from rest_framework.routers import SimpleRouter

from . import api

router = SimpleRouter(trailing_slash=True)
router.register("benches", api.BenchViewSet, basename="api-bench")
urlpatterns = router.urls
