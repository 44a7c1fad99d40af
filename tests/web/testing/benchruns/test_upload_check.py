"""Issue 11 items 3 and 4: the upload form's check of the whole pair against the chosen
program/profile, before anything is stored (``benchruns:run_check``), and the preview's
refusal of a binary file by what it is."""

from __future__ import annotations

import math

import pytest
from django.urls import reverse

from dynerr_web.core import roles
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.testing.benchruns.models import BenchRun
from tests.web import factories as F
from tests.web.conftest import media_files

pytestmark = pytest.mark.django_db

XHR = {"HTTP_X_REQUESTED_WITH": "XMLHttpRequest"}
GYRO = "openrvdas-nbp1406/NBP1406_gyr1-2014-08-01.log"
SEAPATH = "openrvdas-nbp1406/NBP1406_s330-2014-08-01.log"


@pytest.fixture
def qa_client(client):
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    return client


def _motion(t):
    return 2.0 * math.sin(2 * math.pi * t / 7.3) + 1.0 * math.sin(2 * math.pi * t / 3.1)


def _single_log(duration_s: float, fs: float = 20.0) -> bytes:
    times = [k / fs for k in range(int(duration_s * fs))]
    return F.csv_bytes([[t, _motion(t), _motion(t) + 0.01 * math.sin(9 * t)] for t in times])


def _post(client, data):
    return client.post(reverse("benchruns:run_check"), data, **XHR)


def test_the_palmer_pair_is_refused_before_confirm_with_a_link_to_the_sea_trial_form(
    qa_client, real_data, media_root
):
    gyro = F.make_device(device_model=F.make_device_model(kind="gyrocompass", name="G1"))
    bench = F.make_bench(axis="yaw")
    # A profile whose motion band reaches 0.6 Hz: a 1 Hz pair cannot show it (Nyquist 0.5 Hz).
    profile = F.make_profile(axis="yaw", band=(0.05, 0.6))
    resp = _post(
        qa_client,
        {
            "device": gyro.pk,
            "bench": bench.pk,
            "profile": profile.pk,
            "estimator": "blackman-tukey",
            "heading": "auto",
            "log": F.uploaded("gyr1.log", (real_data / GYRO).read_bytes()),
            "bench_log": F.uploaded("s330.log", (real_data / SEAPATH).read_bytes()),
        },
    )
    assert resp.status_code == 200
    body = resp.json()
    assert body["ok"] is False
    [refusal] = body["refusals"]
    assert refusal["code"] == "rate_below_band" and refusal["field"] == "bench_log"
    # truth: SOURCE.md, the Seapath 330 logs at 1 Hz
    assert refusal["fs_hz"] == pytest.approx(1.0, rel=1e-3)
    assert "s330.log" in refusal["text"] and "0.6 Hz" in refusal["text"]
    url = refusal["sea_trial_url"]
    assert url.startswith(reverse("references:trial_new") + "?")
    assert f"device={gyro.pk}" in url and f"device_model={gyro.device_model_id}" in url
    # Nothing stored by the check.
    assert RawFile.objects.count() == 0 and BenchRun.objects.count() == 0
    assert media_files(media_root) == []
    # The form it points to opens with the device chosen and says why the user is there.
    page = qa_client.get(url).content.decode()
    assert "data-from-bench" in page
    assert f'<option value="{gyro.pk}" selected' in page


def test_a_2_s_single_file_is_refused_for_its_length_not_an_overlap(qa_client, media_root):
    program = F.make_program()
    resp = _post(
        qa_client,
        {
            "device": F.make_device().pk,
            "bench": program.bench.pk,
            "program": program.pk,
            "estimator": "blackman-tukey",
            "heading": "auto",
            "log": F.uploaded("short.csv", _single_log(2.0)),
        },
    )
    body = resp.json()
    assert body["ok"] is False
    [refusal] = body["refusals"]
    assert refusal["code"] == "record_too_short"
    # truth: 40 samples at 20 Hz span 1.95 s
    assert refusal["duration_s"] == pytest.approx(1.95, abs=0.01)
    assert refusal["text"].startswith("short.csv: the record is 1.95 s long")
    assert "overlap" not in refusal["text"]


def test_a_record_shorter_than_its_program_is_warned_about_before_storing(qa_client):
    program = F.make_program(duration_s=900.0)
    resp = _post(
        qa_client,
        {
            "device": F.make_device().pk,
            "bench": program.bench.pk,
            "program": program.pk,
            "estimator": "blackman-tukey",
            "heading": "auto",
            "log": F.uploaded("sixty.csv", _single_log(60.0)),
        },
    )
    body = resp.json()
    assert body["ok"] is True
    [finding] = body["findings"]
    assert finding["code"] == "shorter_than_program"
    # truth: 1200 samples at 20 Hz span 59.95 s, 6.66 % of 900 s
    assert "59.95 s long" in finding["text"] and "900 s" in finding["text"]
    assert "7 %" in finding["text"]
    assert BenchRun.objects.count() == 0


def test_a_whole_program_length_record_passes_the_check_without_warnings(qa_client):
    program = F.make_program(duration_s=300.0)
    sim = F.simulated_run(program=program)
    resp = _post(
        qa_client,
        {
            "device": F.make_device().pk,
            "bench": program.bench.pk,
            "program": program.pk,
            "estimator": "blackman-tukey",
            "heading": "auto",
            "log": F.simulated_csv(sim),
        },
    )
    body = resp.json()
    assert body["ok"] is True and body["findings"] == [] and body["refusals"] == []
    # truth: F.simulated_run's default rate
    assert body["fs_hz"] == pytest.approx(20.0, rel=1e-6)


def test_a_jpeg_is_refused_as_an_image_not_as_rows_after_a_header(qa_client):
    jpeg = b"\xff\xd8\xff\xe0\x00\x10JFIF\x00" + bytes(range(256)) * 20
    resp = qa_client.post(
        reverse("benchruns:run_preview"),
        {"file": F.uploaded("photo.jpg", jpeg), "role": "log"},
        **XHR,
    )
    assert resp.status_code == 400
    error = resp.json()["error"]
    assert "photo.jpg" in error and "JPEG image" in error and "line 1" in error
    assert "header" not in error


def test_the_check_needs_post_and_a_qa_role(client):
    client.force_login(F.make_user(role=roles.AUDITOR))
    assert client.post(reverse("benchruns:run_check"), {}).status_code == 403
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    assert client.get(reverse("benchruns:run_check")).status_code == 405


def test_without_the_script_confirm_still_names_the_sea_trial_form(
    qa_client, real_data, media_root
):
    gyro = F.make_device(device_model=F.make_device_model(kind="gyrocompass", name="G2"))
    bench = F.make_bench(axis="yaw")
    profile = F.make_profile(axis="yaw", band=(0.05, 0.6))
    resp = qa_client.post(
        reverse("benchruns:run_new"),
        {
            "device": gyro.pk,
            "bench": bench.pk,
            "profile": profile.pk,
            "estimator": "blackman-tukey",
            "heading": "auto",
            "log": F.uploaded("gyr1.log", (real_data / GYRO).read_bytes()),
            "bench_log": F.uploaded("s330.log", (real_data / SEAPATH).read_bytes()),
        },
    )
    page = resp.content.decode()
    assert resp.status_code == 200 and "cannot show the motion band up to 0.6 Hz" in page
    assert reverse("references:trial_new") + "?device_model=" in page.replace("&amp;", "&")
    assert BenchRun.objects.count() == 0
