"""core has no HTML page of its own (the start page is ``dynerr_web.insight.home``)."""

urlpatterns: list = []
