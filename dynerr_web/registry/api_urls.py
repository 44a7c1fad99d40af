from rest_framework.routers import SimpleRouter

from . import api

router = SimpleRouter(trailing_slash=True)
router.register("device-types", api.DeviceTypeViewSet, basename="api-device-type")
router.register("device-models", api.DeviceModelViewSet, basename="api-device-model")
router.register("batches", api.BatchViewSet, basename="api-batch")
router.register("devices", api.DeviceViewSet, basename="api-device")
router.register("customers", api.CustomerViewSet, basename="api-customer")
urlpatterns = router.urls
