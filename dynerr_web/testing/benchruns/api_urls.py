from rest_framework.routers import SimpleRouter

from . import api
from .live import api as live_api

router = SimpleRouter(trailing_slash=True)
router.register("bench-runs", api.BenchRunViewSet, basename="api-bench-run")
router.register("raw-files", api.RawFileViewSet, basename="api-raw-file")
router.register(
    "deterministic-series", api.DeterministicSeriesViewSet, basename="api-deterministic-series"
)
router.register("live-runs", live_api.LiveRunViewSet, basename="api-live-run")
urlpatterns = router.urls
