"""Issue 17 item 6 in a real browser: a log whose columns the reader does not recognise is
refused in the preview naming the form's column pickers (not ``time_col=``), the pickers list
the columns found, choosing them reads the log again and the upload goes through with them."""

from __future__ import annotations

import re

import pytest

from analysis import simulate
from dynerr_web.core import roles
from dynerr_web.testing.benchruns import tasks
from dynerr_web.testing.benchruns.models import BenchRun
from tests.web import factories as F

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True, reset_sequences=True)]

CONTROL = {"en": "Columns of the log", "ru": "Столбцы журнала"}


@pytest.mark.parametrize("lang", ["en", "ru"])
def test_unrecognised_columns_are_picked_in_the_form_and_the_upload_goes_through(
    live_server, browser, monkeypatch, tmp_path, media_root, lang
):
    queued: list[int] = []
    monkeypatch.setattr(tasks.analyse_run, "delay", lambda run_id: queued.append(run_id))
    qa = F.make_user(role=roles.QA_OPERATOR, username="qa-picker")
    device = F.make_device()
    program = F.make_program(duration_s=120.0)
    sim = F.simulated_run(program=program, seed=3)
    written = simulate.write_csv(sim, tmp_path / "sim.csv").read_text().splitlines()
    assert written[0] == "time_s,reference_deg,device_deg"
    log = tmp_path / "renamed.csv"
    log.write_text("\n".join(["Zeit,Referenz,Geraet", *written[1:]]) + "\n")

    context = browser.new_context(viewport={"width": 1280, "height": 900})
    context.add_cookies([{"name": "django_language", "value": lang, "url": live_server.url}])
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{live_server.url}/login/")
    page.fill("#id_username", qa.username)
    page.fill("#id_password", F.PASSWORD)
    page.click("button[type=submit]")
    page.wait_for_url(f"{live_server.url}/")

    page.goto(f"{live_server.url}/runs/new/")
    page.select_option("#id_device", str(device.pk))
    page.select_option("#id_bench", str(program.bench.pk))
    page.select_option("#id_program", str(program.pk))
    page.set_input_files("#id_log", str(log))

    refusal = page.locator("[data-preview-error]")
    refusal.wait_for()
    text = refusal.inner_text()
    assert CONTROL[lang] in text and "«Zeit»" in text
    assert not re.search(r"time_col|reference_col|device_col", text), text
    assert page.locator("[data-confirm]").is_disabled()
    # the pickers list the columns found
    page.wait_for_function("() => document.querySelectorAll('#id_time_col option').length === 4")
    options = page.locator("#id_time_col option").all_inner_texts()[1:]
    assert options == ["Zeit", "Referenz", "Geraet"]

    page.select_option("#id_time_col", "Zeit")
    page.select_option("#id_reference_col", "Referenz")
    page.select_option("#id_device_col", "Geraet")  # each choice reads the log again
    page.locator('[data-preview-file="renamed.csv"] table.kv').first.wait_for()
    page.wait_for_function(
        "() => !document.querySelector('[data-preview-error]') && "
        "document.querySelector('[data-check-result=\"ok\"]')"
    )
    assert page.locator("[data-confirm]").is_enabled()
    page.click("[data-confirm]")
    page.wait_for_url(re.compile(r"/runs/\d+/$"))
    run = BenchRun.objects.get()
    assert queued == [run.pk]
    assert (run.params["time_col"], run.params["reference_col"], run.params["device_col"]) == (
        "Zeit",
        "Referenz",
        "Geraet",
    )
    assert errors == []
    context.close()
