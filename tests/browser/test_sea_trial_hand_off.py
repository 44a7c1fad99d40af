"""Issue 17 item 9 in the browser, as a QA operator, in English and Russian: a gyrocompass's
two low-rate logs on the bench upload are refused with a hand-off to the sea-trial form; the
form arrives with the device, the chosen profile and the yaw axis selected; the trial is
stored; the same two logs uploaded again are refused, the message naming the trial and a
button opening it — and no second record is made."""

from __future__ import annotations

import re

import pytest

from dynerr_web.core import roles
from dynerr_web.testing.seatrials import tasks as ref_tasks
from dynerr_web.testing.seatrials.models import SeaTrialReference
from tests.browser.conftest import signed_in_page
from tests.web import factories as F

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]

GYRO = "openrvdas-nbp1406/NBP1406_gyr1-2014-08-01.log"
SEAPATH = "openrvdas-nbp1406/NBP1406_s330-2014-08-01.log"


@pytest.fixture
def deferred_trials(monkeypatch):
    """The trial's analysis is queued, not run: this test is about the forms."""
    queued: list[int] = []
    monkeypatch.setattr(ref_tasks.analyse_sea_trial, "delay", queued.append)
    return queued


def _selected(page, name: str) -> str:
    return page.eval_on_selector(f'select[name="{name}"]', "s => s.value")


@pytest.mark.parametrize("lang", ["en", "ru"])
def test_a_gyrocompass_is_handed_to_the_sea_trial_form_and_a_duplicate_is_refused(
    live_server, browser, media_root, real_data, deferred_trials, lang
):
    qa = F.make_user(role=roles.QA_OPERATOR, username=f"qa-handoff-{lang}")
    gyro = F.make_device(device_model=F.make_device_model(kind="gyrocompass", name="G-1"))
    bench = F.make_bench(axis="yaw")
    profile = F.make_profile(axis="yaw", band=(0.05, 0.6))  # a 1 Hz pair cannot show 0.6 Hz
    gyro_log, seapath_log = real_data / GYRO, real_data / SEAPATH

    ctx, page = signed_in_page(browser, live_server.url, qa, lang=lang)

    # The bench upload: the pair check refuses the two logs and offers the sea-trial form.
    page.goto(f"{live_server.url}/runs/new/")
    page.select_option("#id_device", str(gyro.pk))
    page.select_option("#id_bench", str(bench.pk))
    page.select_option("#id_profile", str(profile.pk))
    page.set_input_files("#id_log", str(gyro_log))
    page.set_input_files("#id_bench_log", str(seapath_log))
    hand_off = page.locator('a[data-action="sea-trial"]')
    hand_off.wait_for()
    hand_off.click()
    page.wait_for_url(re.compile(r"/sea-trials/new/"))
    trial_form_url = page.url
    assert page.locator("[data-from-bench]").is_visible()
    assert _selected(page, "device") == str(gyro.pk)
    assert _selected(page, "profile") == str(profile.pk)
    assert _selected(page, "axis") == "yaw"

    # The trial itself, then the same two logs again.
    def fill_and_submit(name: str):
        page.fill("#id_name", name)
        page.fill("#id_vessel", "RV Nathaniel B. Palmer")
        page.fill("#id_reference_instrument", "Seapath 330")
        page.fill("#id_trial_date", "2014-08-01")
        page.set_input_files("#id_reference_log", str(seapath_log))
        page.set_input_files("#id_device_log", str(gyro_log))
        page.click("[data-confirm]")

    fill_and_submit("NBP1406 gyro 1")
    page.wait_for_url(re.compile(r"/sea-trials/\d+/$"))
    [trial] = SeaTrialReference.objects.all()
    assert trial.axis == "yaw" and trial.profile_id == profile.pk and trial.device_id == gyro.pk

    page.goto(trial_form_url)
    fill_and_submit("NBP1406 gyro 1, again")
    existing = page.locator("[data-form-error] a[data-existing-trial]")
    existing.wait_for()
    message = page.inner_text("[data-form-error]")
    assert "NBP1406 gyro 1" in message
    assert ("same record" in message) if lang == "en" else ("та же запись" in message)
    assert SeaTrialReference.objects.count() == 1
    existing.click()
    page.wait_for_url(f"{live_server.url}/sea-trials/{trial.pk}/")
    ctx.close()
