"""Environmental conditions of a run: recorded with the upload (form and API) or by QA
afterwards, checked against the device model's limits (inclusive), a run outside them flagged
and not certifiable, and the conditions printed on the certificate."""

from __future__ import annotations

import pytest
from django.core.exceptions import PermissionDenied, ValidationError
from django.urls import reverse
from rest_framework.test import APIClient

from dynerr_web.certification import selectors as cert_selectors
from dynerr_web.certification import services as cert_services
from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from dynerr_web.testing.benchruns import services
from dynerr_web.testing.benchruns.environment import environment_check
from dynerr_web.testing.benchruns.models import BenchRun
from tests.web import factories as F
from tests.web.certification.factories import make_done_run, make_tolerance

pytestmark = pytest.mark.django_db


def _limited_model(**limits):
    model = F.make_device_model()
    for k, v in {
        "env_temperature_min_c": 15.0,
        "env_temperature_max_c": 25.0,
        "env_humidity_max_pct": 80.0,
        **limits,
    }.items():
        setattr(model, k, v)
    model.save()
    return model


def _run(model=None, *, t=None, h=None, v=None, **kw):
    device = F.make_device(device_model=model) if model is not None else None
    run = make_done_run(device=device, **kw)
    BenchRun.objects.filter(pk=run.pk).update(
        ambient_temperature_c=t, relative_humidity_pct=h, supply_voltage_v=v
    )
    return BenchRun.objects.select_related("device__device_model", "result").get(pk=run.pk)


@pytest.mark.parametrize(
    ("t", "h", "expected"),
    [
        (15.0, 80.0, {"temperature": "ok", "humidity": "ok"}),  # both on their limits
        (14.9, 50.0, {"temperature": "out", "humidity": "ok"}),
        (25.1, 50.0, {"temperature": "out", "humidity": "ok"}),
        (20.0, 80.5, {"temperature": "ok", "humidity": "out"}),
        (None, 50.0, {"temperature": "missing", "humidity": "ok"}),
    ],
)
def test_each_value_is_judged_against_inclusive_limits(t, h, expected):
    run = _run(_limited_model(), t=t, h=h)
    check = environment_check(run)
    got = {i.name: i.status for i in check.items}
    # truth: low <= value <= high by hand for each case; voltage has no limit and no value
    assert {k: got[k] for k in expected} == expected
    assert got["supply_voltage"] == "not_recorded"
    assert check.ok is all(s == "ok" for s in expected.values())


def test_without_limits_any_recorded_value_is_fine():
    run = _run(t=40.0, h=99.0, v=3.0)
    check = environment_check(run)
    assert check.ok and not check.limited
    assert {i.status for i in check.items} == {"recorded"}


def test_a_run_outside_its_conditions_cannot_be_certified(operator_user):
    model = _limited_model()
    profile = F.make_profile()
    tol = make_tolerance(device_model=model, profile=profile)
    run = _run(model, t=31.0, h=50.0, profile=profile)
    conds = {c.code: c for c in cert_selectors.certification_conditions(run=run, tolerance=tol)}
    assert not conds["environment"].ok
    assert "31 °C" in conds["environment"].message and "15 … 25 °C" in conds["environment"].message
    assert {c for c, v in conds.items() if not v.ok} == {"environment"}
    with pytest.raises(cert_services.CertificationError) as exc:
        cert_services.certificate_prepare(run=run, tolerance=tol, prepared_by=operator_user)
    assert [c.code for c in exc.value.conditions] == ["environment"]


def test_an_unrecorded_limited_condition_blocks_certification_too():
    model = _limited_model()
    run = _run(model, t=None, h=40.0)
    cond = next(
        c for c in cert_selectors.certification_conditions(run=run) if c.code == "environment"
    )
    assert not cond.ok and "not recorded" in cond.message


@pytest.fixture
def operator_user():
    return F.make_user(role=roles.QA_OPERATOR)


def test_the_api_upload_records_the_conditions(operator_user):
    program = F.make_program(duration_s=300)
    device = F.make_device()
    api = APIClient()
    api.force_authenticate(operator_user)
    resp = api.post(
        "/api/v1/bench-runs/",
        {
            "device": device.serial,
            "bench": program.bench.code,
            "program": program.code,
            "method": "spectral",
            "log": F.simulated_csv(F.simulated_run(program=program)),
            "ambient_temperature_c": "21.5",
            "relative_humidity_pct": "40",
            "supply_voltage_v": "24",
        },
        format="multipart",
    )
    assert resp.status_code == 201, resp.content
    run = BenchRun.objects.get(pk=resp.json()["id"])
    assert (run.ambient_temperature_c, run.relative_humidity_pct, run.supply_voltage_v) == (
        21.5,
        40.0,
        24.0,
    )
    body = api.get(f"/api/v1/bench-runs/{run.pk}/").json()
    assert body["ambient_temperature_c"] == 21.5
    assert [i["status"] for i in body["environment"]["items"]] == ["recorded"] * 3


def test_the_api_refuses_a_humidity_above_100_percent(operator_user):
    program = F.make_program(duration_s=300)
    api = APIClient()
    api.force_authenticate(operator_user)
    resp = api.post(
        "/api/v1/bench-runs/",
        {
            "device": F.make_device().serial,
            "bench": program.bench.code,
            "program": program.code,
            "method": "spectral",
            "log": F.simulated_csv(F.simulated_run(program=program)),
            "relative_humidity_pct": "101",
        },
        format="multipart",
    )
    assert resp.status_code == 400 and "relative_humidity_pct" in resp.json()
    assert not BenchRun.objects.exists()


def test_an_operator_records_conditions_later_and_a_change_needs_a_reason(operator_user):
    run = _run(_limited_model())
    assert not environment_check(run).ok
    run = services.bench_run_record_environment(
        run=run, operator=operator_user, temperature=20.0, humidity=50.0
    )
    assert environment_check(run).ok
    with pytest.raises(ValidationError) as exc:
        services.bench_run_record_environment(
            run=run, operator=operator_user, temperature=21.0, humidity=50.0
        )
    assert exc.value.code == "reason_required"
    services.bench_run_record_environment(
        run=run,
        operator=operator_user,
        temperature=21.0,
        humidity=50.0,
        reason="thermometer read again",
    )
    entry = AuditEntry.objects.filter(
        model="benchruns.benchrun", object_pk=str(run.pk), reason="thermometer read again"
    ).get()
    assert entry.changes["ambient_temperature_c"] == [20.0, 21.0]


@pytest.mark.parametrize("role", [roles.MANAGER, roles.AUDITOR])
def test_managers_and_auditors_read_but_do_not_record(client, role):
    run = _run(_limited_model(), t=30.0, h=50.0)
    user = F.make_user(role=role)
    with pytest.raises(PermissionDenied):
        services.bench_run_record_environment(run=run, operator=user, temperature=20.0)
    client.force_login(user)
    page = client.get(reverse("benchruns:run_detail", args=[run.pk])).content.decode()
    assert 'data-environment="out"' in page and "data-environment-flag" in page
    assert "data-environment-form" not in page
    resp = client.post(
        reverse("benchruns:run_record_environment", args=[run.pk]),
        {"temperature": "20", "humidity": "50"},
    )
    assert resp.status_code == 403
    run.refresh_from_db()
    assert run.ambient_temperature_c == 30.0


def test_the_run_page_form_records_for_an_operator(client, operator_user):
    run = _run(_limited_model())
    client.force_login(operator_user)
    page = client.get(reverse("benchruns:run_detail", args=[run.pk])).content.decode()
    assert "data-environment-form" in page
    resp = client.post(
        reverse("benchruns:run_record_environment", args=[run.pk]),
        {"temperature": "19,5", "humidity": "60", "supply_voltage": ""},
    )
    assert resp.status_code == 302
    run.refresh_from_db()
    assert (run.ambient_temperature_c, run.relative_humidity_pct, run.supply_voltage_v) == (
        19.5,
        60.0,
        None,
    )


def _csv_with_temperature(program, temps):
    """The simulated CSV with a temperature_c column appended (one value per data row)."""
    raw = F.simulated_csv(F.simulated_run(program=program)).read().decode()
    lines = raw.splitlines()
    head = next(i for i, ln in enumerate(lines) if ln and not ln.startswith("#"))
    data = lines[head + 1 :]
    col = [temps(k, len(data)) for k in range(len(data))]
    out = (
        lines[:head]
        + [lines[head] + ",temperature_c"]
        + [f"{ln},{t:.3f}" for ln, t in zip(data, col, strict=True)]
    )
    return F.uploaded("run_t.csv", ("\n".join(out) + "\n").encode()), col


def test_a_temperature_column_of_the_log_is_recorded_and_its_extremes_checked(operator_user):
    program = F.make_program(duration_s=300)
    model = _limited_model(env_humidity_max_pct=None)
    device = F.make_device(device_model=model)
    # 20 °C rising to 26 °C: the mean (23 °C) is within 15 … 25 °C, the maximum is not
    log, col = _csv_with_temperature(program, lambda k, n: 20.0 + 6.0 * k / (n - 1))
    run = services.bench_run_create(
        device=device, bench=program.bench, operator=operator_user, log=log, program=program
    )
    # truth: numpy over the values written into the column
    import numpy as np

    assert abs(run.ambient_temperature_c - float(np.mean(col))) < 1e-9
    assert run.environment_log["temperature"]["column"] == "temperature_c"
    assert run.environment_log["temperature"]["max"] == pytest.approx(26.0, abs=1e-3)
    check = environment_check(run)
    item = next(i for i in check.items if i.name == "temperature")
    assert item.status == "out" and not check.ok


def test_an_entered_value_wins_over_the_log_column(operator_user):
    program = F.make_program(duration_s=300)
    log, _col = _csv_with_temperature(program, lambda k, n: 30.0)
    run = services.bench_run_create(
        device=F.make_device(),
        bench=program.bench,
        operator=operator_user,
        log=log,
        program=program,
        environment={"temperature": 21.0},
    )
    assert run.ambient_temperature_c == 21.0 and "temperature" not in run.environment_log


def test_the_run_page_names_the_log_column_and_its_range(client, operator_user):
    run = _run(_limited_model(), t=20.25, h=45.0)
    BenchRun.objects.filter(pk=run.pk).update(
        environment_log={
            "temperature": {
                "column": "temperature_c",
                "n": 10,
                "n_missing": 0,
                "mean": 20.25,
                "min": 19.5,
                "max": 21.0,
            }
        }
    )
    client.force_login(operator_user)
    html = client.get(reverse("benchruns:run_detail", args=[run.pk])).content.decode()
    assert 'data-env-column="temperature_c"' in html and "19.5 … 21.0 °C" in html
