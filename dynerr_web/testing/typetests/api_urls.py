from rest_framework.routers import SimpleRouter

from . import api

router = SimpleRouter(trailing_slash=True)
router.register("type-test-records", api.TypeTestRecordViewSet, basename="api-type-test-record")
router.register("type-test-results", api.TypeTestResultViewSet, basename="api-type-test-result")
urlpatterns = router.urls
