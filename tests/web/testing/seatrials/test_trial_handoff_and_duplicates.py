"""Issue 17 item 9: the bench upload's hand-off to the sea-trial form keeps the chosen profile
and compares a heading device on yaw; the same sea trial uploaded again is refused, naming and
linking the record that already holds its two logs."""

from __future__ import annotations

import datetime as dt
import tempfile
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

import pytest
from django.conf import settings
from django.urls import reverse

from analysis import simulate
from dynerr_web.core import roles
from dynerr_web.testing.benchruns.views import _sea_trial_url
from dynerr_web.testing.seatrials import services
from dynerr_web.testing.seatrials.models import SeaTrialReference
from dynerr_web.testing.seatrials.services import sea_trial_create
from tests.web import factories as F

pytestmark = pytest.mark.django_db

XHR = {"HTTP_X_REQUESTED_WITH": "XMLHttpRequest"}
GYRO = "openrvdas-nbp1406/NBP1406_gyr1-2014-08-01.log"
SEAPATH = "openrvdas-nbp1406/NBP1406_s330-2014-08-01.log"


@pytest.fixture
def qa_client(client):
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    return client


def _gyro():
    return F.make_device(device_model=F.make_device_model(kind="gyrocompass", name="G1"))


def _selected(html: str, name: str) -> str | None:
    """The value of the selected option of the select `name`."""
    import re

    select = re.search(rf'<select name="{name}".*?</select>', html, re.S)
    assert select, name
    m = re.search(r'<option value="([^"]*)"[^>]*\bselected\b', select.group(0))
    return m.group(1) if m else None


# ---- the hand-off from the bench upload ------------------------------------------------------


def test_the_hand_off_keeps_the_profile_and_compares_a_heading_device_on_yaw(qa_client):
    gyro = _gyro()
    profile = F.make_profile(axis="yaw")
    url = _sea_trial_url(gyro, profile)
    query = parse_qs(urlsplit(url).query)
    assert query["axis"] == ["yaw"] and query["profile"] == [str(profile.pk)]
    html = qa_client.get(url).content.decode()
    assert _selected(html, "axis") == "yaw"
    assert _selected(html, "profile") == str(profile.pk)
    assert _selected(html, "device") == str(gyro.pk)


def test_a_roll_device_is_handed_off_on_roll(qa_client):
    inclinometer = F.make_device()
    html = qa_client.get(_sea_trial_url(inclinometer)).content.decode()
    assert _selected(html, "axis") == "roll"


def test_the_trial_form_takes_the_axis_of_the_chosen_model_without_an_axis(qa_client):
    gyro = _gyro()
    url = reverse("references:trial_new") + f"?device_model={gyro.device_model_id}"
    assert _selected(qa_client.get(url).content.decode(), "axis") == "yaw"


def test_the_pair_check_links_the_trial_form_with_the_profile_and_yaw(qa_client, real_data):
    gyro = _gyro()
    bench = F.make_bench(axis="yaw")
    profile = F.make_profile(axis="yaw", band=(0.05, 0.6))  # a 1 Hz pair cannot show 0.6 Hz
    resp = qa_client.post(
        reverse("benchruns:run_check"),
        {
            "device": gyro.pk,
            "bench": bench.pk,
            "profile": profile.pk,
            "estimator": "blackman-tukey",
            "heading": "auto",
            "log": F.uploaded("gyr1.log", (real_data / GYRO).read_bytes()),
            "bench_log": F.uploaded("s330.log", (real_data / SEAPATH).read_bytes()),
        },
        **XHR,
    )
    [refusal] = resp.json()["refusals"]
    query = parse_qs(urlsplit(refusal["sea_trial_url"]).query)
    assert query["profile"] == [str(profile.pk)] and query["axis"] == ["yaw"]


# ---- the same sea trial uploaded again -------------------------------------------------------


def _logs(program, seed=5):
    sim = F.simulated_run(program=program, seed=seed)
    with tempfile.TemporaryDirectory() as tmp:
        info = simulate.write_pair(
            sim, Path(tmp) / "seapath.csv", Path(tmp) / "device.nmea", clock_offset_s=0.0
        )
        return Path(info["bench_path"]).read_bytes(), Path(info["device_path"]).read_bytes()


def _trial_form(device, profile, ref: bytes, dev: bytes, **extra):
    data = {
        "name": "Trial again",
        "device_model": device.device_model_id,
        "device": device.pk,
        "vessel": "RV Test",
        "axis": "roll",
        "heading": "auto",
        "reference_instrument": "FOG INS",
        "trial_date": "2026-05-01",
        "profile": profile.pk,
        "estimator": "blackman-tukey",
        "reference_log": F.uploaded("seapath.csv", ref),
        "device_log": F.uploaded("device.nmea", dev),
    }
    data.update(extra)
    return data


@pytest.fixture
def first_trial():
    program = F.make_program()
    device = F.make_device()
    ref, dev = _logs(program)
    user = F.make_user(role=roles.QA_OPERATOR)
    trial = sea_trial_create(
        name="Trial 1",
        device_model=device.device_model,
        device=device,
        vessel="RV Test",
        axis="roll",
        reference_instrument="FOG INS",
        trial_date=dt.date(2026, 4, 30),
        reference_log=F.uploaded("seapath.csv", ref),
        device_log=F.uploaded("device.nmea", dev),
        profile=program.profile,
        user=user,
    )
    return trial, device, program, ref, dev


@pytest.mark.parametrize("lang", ["en", "ru"])
def test_the_same_two_logs_again_are_refused_naming_and_linking_the_trial(
    qa_client, first_trial, lang
):
    qa_client.cookies[settings.LANGUAGE_COOKIE_NAME] = lang
    trial, device, program, ref, dev = first_trial
    detail = reverse("references:trial_detail", args=[trial.pk])
    # with the page's script (a fresh form token: not a replay of the first request)
    resp = qa_client.post(
        reverse("references:trial_new"), _trial_form(device, program.profile, ref, dev), **XHR
    )
    assert resp.status_code == 400
    body = resp.json()
    assert body["existing"]["url"] == detail and body["existing"]["id"] == trial.pk
    [msg] = body["errors"]["__all__"]
    assert "Trial 1" in msg and detail in msg
    assert ("same record" in msg) if lang == "en" else ("та же запись" in msg)
    # without it: the form again with a link to the trial
    resp = qa_client.post(
        reverse("references:trial_new"), _trial_form(device, program.profile, ref, dev)
    )
    html = resp.content.decode()
    assert resp.status_code == 200
    assert f'href="{detail}" data-existing-trial' in html
    assert SeaTrialReference.objects.count() == 1


def test_the_service_refuses_the_duplicate_with_its_code(first_trial):
    trial, device, _program, ref, dev = first_trial
    with pytest.raises(services.DuplicateSeaTrial) as info:
        sea_trial_create(
            name="Other name",
            device_model=device.device_model,
            device=None,
            vessel="Another vessel",
            axis="roll",
            reference_instrument="INS",
            trial_date=dt.date(2026, 4, 30),
            reference_log=F.uploaded("ref-renamed.csv", ref),
            device_log=F.uploaded("dev-renamed.nmea", dev),
            user=F.make_user(role=roles.QA_OPERATOR),
        )
    assert info.value.existing == trial
    assert info.value.error_dict["__all__"][0].code == "duplicate_sea_trial"
    assert SeaTrialReference.objects.count() == 1


def test_other_logs_or_another_axis_are_a_new_trial(qa_client, first_trial):
    trial, device, program, _ref, _dev = first_trial
    other_ref, other_dev = _logs(program, seed=9)
    resp = qa_client.post(
        reverse("references:trial_new"),
        _trial_form(device, program.profile, other_ref, other_dev),
        **XHR,
    )
    assert resp.status_code == 201, resp.content
    assert SeaTrialReference.objects.count() == 2
    # the same logs compared on another axis (or for another model) are another record
    keys = {"ref_sha256": trial.raw_files.get(role="reference_log").sha256}
    keys["dev_sha256"] = trial.raw_files.get(role="device_log").sha256
    assert services._same_trial(device_model=device.device_model, axis="roll", **keys) == trial
    assert services._same_trial(device_model=device.device_model, axis="pitch", **keys) is None
    other_model = F.make_device_model()
    assert services._same_trial(device_model=other_model, axis="roll", **keys) is None
