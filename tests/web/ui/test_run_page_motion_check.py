"""The run page lists the motion check's bands and, folded, each band's own level."""

from __future__ import annotations

import pytest
from django.urls import reverse


@pytest.mark.django_db
def test_the_run_page_shows_each_bands_own_level_before_merging(world, client):
    client.force_login(world.qa)
    html = client.get(reverse("benchruns:run_detail", args=[world.run.pk])).content.decode()
    mc = world.run.result.motion_check
    assert mc["sub_bands"], "the demo run's program has merged tail bands"
    assert "data-motion-sub-bands" in html
    assert html.count("</tr>", html.index("data-motion-sub-bands")) >= len(mc["sub_bands"])
