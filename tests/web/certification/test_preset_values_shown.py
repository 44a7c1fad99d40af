"""Issue 17 item 9: the tolerance form shows a preset's values before it is saved — fetched
by its script as the preset is chosen, and, without script, by "Show the preset's values"
(which saves nothing). The truths are the standards' own numbers: ISO 22090-1 gives 1.5°·sec φ
(3.0° at 60°), MSC.116(73) gives 1.5° and 0.5° above 0.033 Hz, both on 2·σ (Gaussian, 95 %)."""

from __future__ import annotations

import re
from html import unescape

import pytest
from django.conf import settings
from django.urls import reverse

from dynerr_web.certification.models import Tolerance
from dynerr_web.core import roles
from tests.web import factories as F

pytestmark = pytest.mark.django_db


def _rows(html: str) -> dict[str, str]:
    block = re.search(
        r"<div class=\"card\" data-preset-shown>.*?</div>\s*</div>|"
        r"<div class=\"card\" data-preset-shown>.*$",
        html,
        re.S,
    )
    assert block, "no preset values shown"
    return {
        re.sub(r"\s+", " ", th).strip(): re.sub(r"\s+", " ", td).strip()
        for th, td in re.findall(r"<tr><th>(.*?)</th><td>(.*?)</td></tr>", block.group(0), re.S)
    }


def _deg(text: str) -> float:
    return float(text.rstrip("°").replace(",", "."))


@pytest.fixture
def gyro_form(lead):
    model = F.make_device_model(kind="gyrocompass")
    profile = F.make_profile(axis="yaw")
    return {
        "device_model": model.pk,
        "profile": profile.pk,
        "preset": "iso-22090-1-gyro",
        "error_model": "gaussian",
        "latitude_deg": "60",
        "decision_rule": "guarded",
    }


def test_the_script_gets_the_values_of_the_chosen_preset(client, lead, gyro_form):
    client.force_login(lead)
    html = client.get(reverse("certificates:tolerance_preset_values"), gyro_form).content.decode()
    rows = _rows(html)
    assert _deg(rows["Limit L on k·σ, °"]) == pytest.approx(3.0, abs=1e-3)  # 1.5° · sec 60°
    assert rows["k"] == "2"
    assert rows["Band, Hz"] == "0.033 – Nyquist" and rows["Limit on k·σ in the band, °"] == "0.5°"
    assert "ISO 22090-1" in rows["Source clause"]
    assert Tolerance.objects.count() == 0


def test_what_is_shown_is_what_is_saved(client, lead, gyro_form):
    client.force_login(lead)
    shown = _rows(
        client.get(reverse("certificates:tolerance_preset_values"), gyro_form).content.decode()
    )
    assert client.post(reverse("certificates:tolerance_new"), gyro_form).status_code == 302
    tol = Tolerance.objects.get()
    assert _deg(shown["Limit L on k·σ, °"]) == pytest.approx(tol.sigma_limit_deg, rel=1e-3)
    assert unescape(shown["Source clause"]) == tol.source_clause


def test_without_script_show_values_renders_them_and_saves_nothing(client, lead, gyro_form):
    client.force_login(lead)
    page = client.get(reverse("certificates:tolerance_new")).content.decode()
    assert 'name="show_values"' in page and "<noscript>" in page
    assert "js/tolerance.js" in page and "data-preset-values-url=" in page
    resp = client.post(reverse("certificates:tolerance_new"), {**gyro_form, "show_values": "1"})
    assert resp.status_code == 200
    rows = _rows(resp.content.decode())
    assert _deg(rows["Limit L on k·σ, °"]) == pytest.approx(3.0, abs=1e-3)
    assert Tolerance.objects.count() == 0


def test_a_missing_latitude_is_said_before_saving(client, lead, gyro_form):
    client.force_login(lead)
    del gyro_form["latitude_deg"]
    html = client.get(reverse("certificates:tolerance_preset_values"), gyro_form).content.decode()
    assert "data-preset-problem" in html and "latitude" in html
    assert "<tr><th>" not in html  # no limit without φ


def test_the_preset_values_speak_russian(client, lead):
    client.force_login(lead)
    client.cookies[settings.LANGUAGE_COOKIE_NAME] = "ru"
    model = F.make_device_model(kind="gyrocompass")
    html = client.get(
        reverse("certificates:tolerance_preset_values"),
        {"device_model": model.pk, "preset": "imo-msc116-thd", "error_model": "gaussian"},
    ).content.decode()
    assert "Что задаёт предустановка" in html
    assert "1,5°" in html and "0,5°" in html and "0,033 – частота Найквиста" in html
    assert "The standard states an amplitude" not in html  # the note is worded in Russian


def test_only_leads_get_the_values(client):
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    assert client.get(reverse("certificates:tolerance_preset_values")).status_code == 403
