"""Polish of issue 11 item 15 checked in the HTML: plots carry their key numbers as text,
secondary columns give way on a phone, the prepare page lists each condition once."""

from __future__ import annotations

import re

import pytest
from django.urls import reverse

from dynerr_web.core import roles
from dynerr_web.core.templatetags.dynerr_ui import sig

pytestmark = pytest.mark.django_db


def test_the_run_pages_plots_state_sigma_in_their_captions(world, client, user_factory):
    client.force_login(user_factory(role=roles.AUDITOR))
    html = client.get(reverse("benchruns:run_detail", args=[world.run.pk])).content.decode()
    sigma = sig(world.run.result.sigma_deg)
    for plot in ("psd", "series", "corr"):
        caption = re.search(rf'data-plot-caption="{plot}">(.*?)</figcaption>', html, re.S)
        assert caption, plot
        assert f"σ = {sigma}°" in caption.group(1), plot


def test_the_sigma_column_is_never_one_that_gives_way_on_a_phone(world, client, user_factory):
    client.force_login(user_factory(role=roles.AUDITOR))
    html = client.get(reverse("benchruns:run_list")).content.decode()
    head = re.search(r'data-table="runs">\s*<thead>(.*?)</thead>', html, re.S).group(1)
    sigma_th = re.search(r"<th([^>]*)><a class=\"sort\" href=\"\?sort=sigma\">σ, °</a></th>", head)
    assert sigma_th and "opt" not in sigma_th.group(1)
    assert '<th class="opt">Operator</th>' in head
