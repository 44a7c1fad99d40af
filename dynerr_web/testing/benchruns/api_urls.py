from rest_framework.routers import SimpleRouter

from . import api

router = SimpleRouter(trailing_slash=True)
router.register("bench-runs", api.BenchRunViewSet, basename="api-bench-run")
router.register("raw-files", api.RawFileViewSet, basename="api-raw-file")
router.register(
    "deterministic-series", api.DeterministicSeriesViewSet, basename="api-deterministic-series"
)
urlpatterns = router.urls
