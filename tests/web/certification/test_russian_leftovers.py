"""Issue 17 item 9: no English left in the Russian interface where the analysis or the system
wrote it (the motion check, how the motion band was chosen, the window's name, the preset's
comparison note, the system's audit reasons, standard device types, the run-rule set); and the
QA lead's menu offers exactly the pages the lead may open."""

from __future__ import annotations

import re

import pytest
from django.conf import settings
from django.urls import reverse
from django.utils import translation

from dynerr_web.certification import services as cert_services
from dynerr_web.core import roles
from dynerr_web.core.audit import audit_context
from dynerr_web.core.wording import (
    audit_reason_text,
    motion_band_source_text,
    motion_check_text,
)
from dynerr_web.insight.stats.selectors import ControlChart
from dynerr_web.registry.services import device_model_create, device_type_create
from tests.web import factories as F

from .factories import make_done_run, make_draft

pytestmark = pytest.mark.django_db

#: English the issue found in the Russian pages (analysis/system texts, codes, names).
LEFTOVERS = (
    "motion matches the target",
    "worst band",
    "widened by",
    "resolution bandwidths",
    "Parzen",
    "western_electric",
    "analysis by worker",
    "The standard states an amplitude",
    "the limit is applied to",
    "Gyrocompass",
    "Error variance split",
)


def _visible(html: str) -> str:
    """The page's text as read: no scripts, no attributes, no English technical-notes block."""
    html = re.sub(r"<script.*?</script>|<style.*?</style>", " ", html, flags=re.S)
    html = re.sub(r'<details class="technical-notes".*?</details>', " ", html, flags=re.S)
    return re.sub(r"<[^>]+>", " ", html)


@pytest.fixture
def ru(client):
    client.cookies[settings.LANGUAGE_COOKIE_NAME] = "ru"
    return client


def test_the_main_pages_in_russian_hold_none_of_the_english_leftovers(ru, lead):
    gyro_type = device_type_create(
        code="gyro-std", name="Gyrocompass", kind="gyrocompass", quantity="heading"
    )
    device_model_create(device_type=gyro_type, manufacturer="Acme", name="GX")
    device, profile = F.make_device(), F.make_profile()
    tol = cert_services.tolerance_create_from_preset(  # chosen before the run
        actor=lead,
        preset="imo-msc363-inclinometer",
        device_model=device.device_model,
        profile=profile,
        decision_rule="simple",
    )
    run = make_done_run(device=device, profile=profile)
    draft = make_draft(run=run, tolerance=tol)
    with audit_context(reason="analysis by worker"):
        F.make_bench(code="worker-made")
    summary = run.result.summary
    assert summary.get("window") == "parzen"  # the pages below would show it
    assert run.result.motion_check and run.result.motion_check.get("message")

    admin = F.make_user(role=roles.ADMIN)
    ru.force_login(admin)
    pages = [
        "/",
        reverse("benchruns:run_list"),
        reverse("benchruns:run_detail", args=[run.pk]),
        reverse("certificates:certificate_detail", args=[draft.pk]),
        reverse("certificates:audit"),
        reverse("devices:model_list"),
        reverse("devices:device_detail", args=[run.device_id]),
        reverse("stats:dashboard"),
        reverse("certificates:tolerance_list"),
    ]
    for url in pages:
        resp = ru.get(url)
        assert resp.status_code == 200, url
        text = _visible(resp.content.decode())
        for phrase in LEFTOVERS:
            if url == reverse("certificates:audit") and phrase == "Gyrocompass":
                continue  # the trail shows the values stored, as stored
            assert phrase not in text, (url, phrase)
    run_page = _visible(ru.get(pages[2]).content.decode())
    assert "окно Парзена" in run_page
    cert_page = _visible(ru.get(pages[3]).content.decode())
    assert "движение соответствует заданию" in cert_page or "ТРЕВОГА" in cert_page
    assert "Стандарт задаёт амплитуду" in cert_page
    assert "обработка фоновым обработчиком" in _visible(ru.get(pages[4]).content.decode())
    assert "Гирокомпас" in _visible(ru.get(pages[5]).content.decode())


def test_english_keeps_the_texts_as_stored():
    ok = (
        "motion matches the target: worst band 0.3047-0.6 Hz at -0.00 dB (alarm 3 dB, abort "
        "6 dB); total -0.00 dB"
    )
    with translation.override("en"):
        assert motion_check_text(ok) == ok
        assert audit_reason_text("analysis by worker") == "analysis by worker"


def test_the_motion_check_is_worded_from_its_numbers():
    ok = (
        "motion matches the target: worst band 0.3047-0.6 Hz at -0.00 dB (alarm 3 dB, abort "
        "6 dB); total +0.12 dB"
    )
    alarm = (
        "ALARM: band 0.1-0.2 Hz at +3.50 dB (a weak band, 2 % of the target variance, merged "
        "into 0.1-0.3 Hz at +1.20 dB) is beyond the alarm level 3 dB; the run is valid but the "
        "bench's reproduction should be checked"
    )
    with translation.override("ru"):
        assert motion_check_text(ok) == (
            "движение соответствует заданию: худшая полоса 0,3047–0,6 Гц при −0 дБ "
            "(тревога 3 дБ, прерывание 6 дБ); в целом +0,12 дБ"
        )
        worded = motion_check_text(alarm)
        assert worded.startswith("ТРЕВОГА: полоса 0,1–0,2 Гц при +3,5 дБ (слабая полоса, 2 %")
        assert "0,1–0,3 Гц при +1,2 дБ" in worded
        assert motion_check_text("something else") == "something else"
        given = "given 0.05–0.6 Hz, widened by 2.5 resolution bandwidths for the estimate's leakage"
        assert motion_band_source_text(given) == (
            "из профиля 0,05–0,6 Гц, расширен на 2,5 полосы разрешения с учётом утечки оценки"
        )


def test_the_run_rule_set_is_shown_by_its_label():
    chart = ControlChart(
        group=None,
        n=0,
        xbar=None,
        mr_bar=None,
        ucl_x=None,
        lcl_x=None,
        ucl_mr=None,
        beyond_x=0,
        beyond_mr=0,
        points=(),
        rule_set="western_electric",
    )
    with translation.override("ru"):
        assert chart.rule_set_label == "правила Western Electric 1–4"


# ---- the QA lead's menu ----------------------------------------------------------------------


def _menu(client) -> set[str]:
    html = client.get("/").content.decode()
    nav = re.search(r'<nav class="mainnav".*?</nav>', html, re.S).group(0)
    return set(re.findall(r'href="([^"#?]+)"', nav))


@pytest.mark.parametrize(
    "role", [roles.QA_OPERATOR, roles.QA_LEAD, roles.MANAGER, roles.AUDITOR, roles.ADMIN]
)
def test_every_menu_entry_opens_and_statistics_and_audit_show_where_they_open(client, role):
    client.force_login(F.make_user(role=role))
    menu = _menu(client)
    for url in sorted(menu):
        assert client.get(url).status_code == 200, (role, url)
    for url in (reverse("stats:dashboard"), reverse("certificates:audit")):
        opens = client.get(url).status_code == 200
        assert (url in menu) == opens, (role, url)
    if role == roles.QA_LEAD:  # issue 17: the lead's menu offers Statistics and Audit trail
        assert reverse("stats:dashboard") in menu and reverse("certificates:audit") in menu
    if role == roles.QA_OPERATOR:
        assert reverse("stats:dashboard") not in menu and reverse("certificates:audit") not in menu


# ---- issue 17 item 9, second walk: the upload preview, the certificate, the audit trail -----


def test_the_upload_preview_words_format_units_and_channels_in_russian(client, tmp_path):
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    sim = F.simulated_run(program=F.make_program())
    comma = F.simulated_csv(sim).read().decode()
    # The same log as a Russian Excel export writes it: semicolons and decimal commas.
    semicolon = comma.replace(",", ";").replace(".", ",")
    xhr = {"HTTP_X_REQUESTED_WITH": "XMLHttpRequest"}
    url = reverse("benchruns:run_preview")

    def preview(text: str, lang: str) -> dict:
        client.cookies[settings.LANGUAGE_COOKIE_NAME] = lang
        resp = client.post(url, {"file": F.uploaded("run.csv", text), "role": "log"}, **xhr)
        assert resp.status_code == 200, resp.content
        return resp.json()["preview"]

    ru_comma, ru_semi = preview(comma, "ru"), preview(semicolon, "ru")
    # The reader's data stay in English (they are data); the labels are the page's words.
    assert (ru_semi["delimiter"], ru_semi["decimal"]) == ("semicolon", ",")
    assert ru_comma["format_label"] == "CSV, запятая, десятичный разделитель “.”"
    assert ru_semi["format_label"] == "CSV, точка с запятой, десятичный разделитель “,”"
    units = {c["name"]: (c["unit"], c["unit_label"]) for c in ru_comma["columns"]}
    assert units["time_s"] == ("s", "с") and units["device_deg"] == ("deg", "°")
    chans = ru_comma["channels"]
    assert {k: (c["label"], c["unit_label"]) for k, c in chans.items()} == {
        "reference": ("эталон", "°"),
        "device": ("прибор", "°"),
    }
    en = preview(comma, "en")
    assert en["format_label"] == "CSV, comma, decimal “.”"
    assert {c["label"] for c in en["channels"].values()} == {"reference", "device"}
    # The page's script shows those labels, not the reader's names and units.
    js = (settings.BASE_DIR / "static" / "js" / "upload.js").read_text(encoding="utf-8")
    for used in ("p.format_label", "c.unit_label || c.unit", "c.label || k"):
        assert used in js, used


def test_the_certificate_shows_the_frozen_device_type_and_signature_meaning_in_russian(ru):
    std = device_type_create(
        code="incl-std", name="Electronic inclinometer", kind="inclinometer", quantity="roll"
    )
    model = device_model_create(device_type=std, manufacturer="Acme", name="INC")
    from .factories import make_issued, make_tolerance

    tol = make_tolerance(device_model=model, profile=F.make_profile())  # before the run
    cert = make_issued(draft=make_draft(tolerance=tol))
    cert.refresh_from_db()
    assert cert.figures["device"]["type"] == "Electronic inclinometer"  # stored as frozen
    assert cert.signature_meaning == "approved"
    ru.force_login(F.make_user(role=roles.QA_LEAD))
    for url in (
        reverse("certificates:certificate_detail", args=[cert.pk]),
        reverse("certificates:verify", args=[cert.number]),
    ):
        text = _visible(ru.get(url).content.decode())
        assert "Электронный инклинометр" in text, url
        assert "Electronic inclinometer" not in text, url
    detail = _visible(
        ru.get(reverse("certificates:certificate_detail", args=[cert.pk])).content.decode()
    )
    assert "“утверждено”" in detail
    assert "approved" not in detail
    ru.cookies[settings.LANGUAGE_COOKIE_NAME] = "en"
    en = _visible(
        ru.get(reverse("certificates:certificate_detail", args=[cert.pk])).content.decode()
    )
    assert "Electronic inclinometer" in en and "“approved”" in en
    cert.refresh_from_db()
    assert cert.figures["device"]["type"] == "Electronic inclinometer"


def test_the_audit_trail_names_fields_and_yes_no_in_russian(ru):
    from dynerr_web.core.audit import audit_record
    from dynerr_web.core.models import AuditEntry

    audit_record(
        action=AuditEntry.Action.UPDATE,
        model="devices.customer",
        object_pk=1,
        object_repr="ACME",
        changes={"active": [True, False], "contact_name": ["", "Ivanov"]},
    )
    audit_record(
        action=AuditEntry.Action.EVENT,
        model="gone.model",  # a model that no longer exists: its keys as stored
        object_pk=2,
        object_repr="old",
        changes={"flagged": True},
    )
    ru.force_login(F.make_user(role=roles.AUDITOR))
    html = ru.get(reverse("certificates:audit")).content.decode()
    lines = re.findall(r"<code>(.*?)</code>", html)
    assert "активен: Да → Нет" in lines, lines
    assert "контактное лицо:  → Ivanov" in lines, lines
    assert "flagged: Да" in lines, lines
    assert not any(w in line for line in lines for w in ("True", "False", "contact_name")), lines
    ru.cookies[settings.LANGUAGE_COOKIE_NAME] = "en"
    en = re.findall(r"<code>(.*?)</code>", ru.get(reverse("certificates:audit")).content.decode())
    assert "active: True → False" in en and "flagged: True" in en, en
    stored = AuditEntry.objects.get(model="devices.customer").changes
    assert stored == {"active": [True, False], "contact_name": ["", "Ivanov"]}
