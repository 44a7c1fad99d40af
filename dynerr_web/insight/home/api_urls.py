"""home has no API of its own."""

urlpatterns: list = []
