from rest_framework.routers import SimpleRouter

from . import api

router = SimpleRouter(trailing_slash=True)
router.register("standards", api.ReferenceStandardViewSet, basename="api-standard")
router.register("calibrations", api.StandardCalibrationViewSet, basename="api-calibration")
urlpatterns = router.urls
