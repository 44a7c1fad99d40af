"""A retried upload POST (same Idempotency-Key, or the same form token) returns the object
the first request made instead of a duplicate; the same key with other content is refused."""

from __future__ import annotations

import datetime as dt
import re

import pytest
from django.core.exceptions import ValidationError
from django.urls import reverse
from rest_framework.test import APIClient

from dynerr_web.core import idempotency, roles
from dynerr_web.core.models import IdempotencyKey
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.testing.benchruns import services
from dynerr_web.testing.benchruns.models import BenchRun, DeterministicSeries
from dynerr_web.testing.seatrials import services as ref_services
from dynerr_web.testing.seatrials.models import SeaTrialReference
from tests.web import factories as F
from tests.web.conftest import media_files
from tests.web.testing.benchruns.test_deterministic_series import _harmonic

pytestmark = pytest.mark.django_db


@pytest.fixture
def program():
    return F.make_program(duration_s=300)


def _api(user=None) -> APIClient:
    api = APIClient()
    api.force_authenticate(user or F.make_user(role=roles.QA_OPERATOR))
    return api


def _post(api, program, device, sim, key=None):
    headers = {"HTTP_IDEMPOTENCY_KEY": key} if key else {}
    return api.post(
        "/api/v1/bench-runs/",
        {
            "device": device.serial,
            "bench": program.bench.code,
            "program": program.code,
            "method": "spectral",
            "log": F.simulated_csv(sim),
        },
        format="multipart",
        **headers,
    )


def test_a_retried_api_post_returns_the_same_run(program, media_root):
    api, device, sim = _api(), F.make_device(), F.simulated_run(program=program)
    first = _post(api, program, device, sim, key="3f0c6a4e-retry-1")
    again = _post(api, program, device, sim, key="3f0c6a4e-retry-1")
    assert first.status_code == 201, first.content
    assert again.status_code == 200, again.content
    assert again["Idempotent-Replayed"] == "true"
    assert again.json()["id"] == first.json()["id"]
    assert BenchRun.objects.count() == 1 and RawFile.objects.count() == 1
    assert len(media_files(media_root)) == 1


def test_without_a_key_a_retry_is_a_second_run(program):
    api, device, sim = _api(), F.make_device(), F.simulated_run(program=program)
    assert _post(api, program, device, sim).status_code == 201
    assert _post(api, program, device, sim).status_code == 201
    assert BenchRun.objects.count() == 2


def test_the_same_key_with_another_log_is_refused(program, media_root):
    user = F.make_user(role=roles.QA_OPERATOR)
    api, device = _api(user), F.make_device()
    assert (
        _post(api, program, device, F.simulated_run(program=program, seed=1), key="k-1").status_code
        == 201
    )
    resp = _post(api, program, device, F.simulated_run(program=program, seed=2), key="k-1")
    assert resp.status_code == 400
    assert "another upload" in " ".join(resp.json()["idempotency_key"])
    with pytest.raises(ValidationError) as e:
        F.make_run(
            program=program,
            device=device,
            operator=user,
            sim=F.simulated_run(program=program, seed=3),
            idempotency_key="k-1",
        )
    assert e.value.error_dict["idempotency_key"][0].code == "idempotency_key_reused"
    assert BenchRun.objects.count() == 1 and len(media_files(media_root)) == 1


def test_a_key_belongs_to_its_user(program):
    device, sim = F.make_device(), F.simulated_run(program=program)
    a = _post(_api(), program, device, sim, key="shared-key")
    b = _post(_api(), program, device, sim, key="shared-key")
    assert a.status_code == b.status_code == 201
    assert a.json()["id"] != b.json()["id"]


def test_a_malformed_key_is_a_400(program):
    resp = _post(
        _api(), program, F.make_device(), F.simulated_run(program=program), key="two words"
    )
    assert resp.status_code == 400 and "idempotency_key" in resp.json()
    assert BenchRun.objects.count() == 0


def test_a_concurrent_duplicate_that_loses_the_race_returns_the_winner(program, monkeypatch):
    device, sim, user = F.make_device(), F.simulated_run(program=program), F.make_user()
    winner, _ = F.make_run(
        program=program, device=device, sim=sim, operator=user, idempotency_key="race"
    )
    # As if the second request had checked before the winner committed: it finds no key,
    # stores, and meets the winner's key at its INSERT.
    monkeypatch.setattr(idempotency, "replay", _first_none(idempotency.replay))
    loser, _ = F.make_run(
        program=program, device=device, sim=sim, operator=user, idempotency_key="race"
    )
    assert loser.pk == winner.pk and loser.replayed
    assert BenchRun.objects.count() == 1 and IdempotencyKey.objects.count() == 1


def _first_none(replay):
    calls = {"n": 0}

    def wrapped(**kw):
        calls["n"] += 1
        return None if calls["n"] == 1 else replay(**kw)

    return wrapped


def test_the_schema_documents_the_header():
    resp = _api().get("/api/schema/", {"format": "json"})
    schema = resp.json()
    for path in ("/api/v1/bench-runs/", "/api/v1/deterministic-series/", "/api/v1/sea-trials/"):
        params = schema["paths"][path]["post"].get("parameters", [])
        assert any(p["name"] == "Idempotency-Key" and p["in"] == "header" for p in params), path


def test_the_upload_form_sent_twice_makes_one_run(client, program):
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    page = client.get(reverse("benchruns:run_new")).content.decode()
    token = re.search(r'name="idempotency_key" value="([0-9a-f]{32})"', page).group(1)
    device, sim = F.make_device(), F.simulated_run(program=program)
    data = {
        "device": device.pk,
        "bench": program.bench.pk,
        "program": program.pk,
        "estimator": "blackman-tukey",
        "heading": "auto",
        "idempotency_key": token,
    }
    first = client.post(reverse("benchruns:run_new"), {**data, "log": F.simulated_csv(sim)})
    again = client.post(
        reverse("benchruns:run_new"), {**data, "log": F.simulated_csv(sim)}, follow=True
    )
    run = BenchRun.objects.get()
    assert (
        first["Location"]
        == again.redirect_chain[0][0]
        == reverse("benchruns:run_detail", args=[run.pk])
    )
    assert "already sent" in again.content.decode()


def test_each_form_page_has_its_own_token(client):
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    tokens = {
        re.search(
            r'name="idempotency_key" value="([0-9a-f]{32})"',
            client.get(reverse(name)).content.decode(),
        ).group(1)
        for name in (
            "benchruns:run_new",
            "benchruns:run_new",
            "benchruns:series_new",
            "references:trial_new",
        )
    }
    assert len(tokens) == 4


def test_a_retried_series_returns_the_first(media_root):
    device, bench, user = F.make_device(), F.make_bench(), F.make_user()
    name = "A5_T7.csv"
    data = _harmonic(5.0, 7.0, name)[1]
    first = services.deterministic_series_create(
        device=device,
        bench=bench,
        operator=user,
        files=[F.uploaded(name, data)],
        idempotency_key="series-1",
    )
    again = services.deterministic_series_create(
        device=device,
        bench=bench,
        operator=user,
        files=[F.uploaded(name, data)],
        idempotency_key="series-1",
    )
    assert again.pk == first.pk and again.replayed
    assert DeterministicSeries.objects.count() == 1 and len(media_files(media_root)) == 1


def test_a_retried_sea_trial_returns_the_first(real_data):
    gyro, seapath = (
        real_data / "openrvdas-nbp1406" / n
        for n in ("NBP1406_gyr1-2014-08-01.log", "NBP1406_s330-2014-08-01.log")
    )
    model, user = F.make_device_model(kind="gyrocompass"), F.make_user()

    def upload():
        return ref_services.sea_trial_create(
            name="NBP1406",
            device_model=model,
            vessel="RVIB N.B. Palmer",
            axis="yaw",
            reference_instrument="Seapath 330",
            trial_date=dt.date(2014, 8, 1),
            reference_log=F.uploaded(seapath.name, seapath.read_bytes()),
            device_log=F.uploaded(gyro.name, gyro.read_bytes()),
            user=user,
            idempotency_key="trial-1",
        )

    first, again = upload(), upload()
    assert again.pk == first.pk and again.replayed
    assert SeaTrialReference.objects.count() == 1
