"""The certificate prints the run's environmental conditions and their limits
(ISO/IEC 17025 §7.8.3.1 a), read back with pypdf."""

import io

import pytest
from pypdf import PdfReader

from dynerr_web.certification import services as cert_services
from dynerr_web.core import roles
from tests.web import factories as F
from tests.web.testing.benchruns.test_environment import _limited_model, _run

from .factories import make_tolerance

pytestmark = pytest.mark.django_db


def test_the_certificate_prints_the_conditions_and_their_limits(operator):
    model = _limited_model(env_supply_min_v=22.0, env_supply_max_v=26.0)
    profile = F.make_profile()
    tol = make_tolerance(device_model=model, profile=profile)
    run = _run(model, t=20.5, h=45.0, v=24.1, profile=profile)
    draft = cert_services.certificate_prepare(run=run, tolerance=tol, prepared_by=operator)
    lead = F.make_user(role=roles.QA_LEAD)
    cert = cert_services.certificate_sign(certificate=draft, signer=lead, password=F.PASSWORD)
    with cert.pdf.open("rb") as fh:
        text = " ".join(
            " ".join(p.extract_text() or "" for p in PdfReader(io.BytesIO(fh.read())).pages).split()
        )
    # truth: the values entered and the model's limits, as recorded
    assert "Ambient temperature 20.5 °C (допуск / limits 15 … 25 °C)" in text
    assert "Relative humidity 45 % (допуск / limits — … 80 %)" in text
    assert "Supply voltage 24.1 V (допуск / limits 22 … 26 V)" in text
    env = cert.figures["environment"]
    assert env["ok"] and [i["value"] for i in env["items"]] == [20.5, 45.0, 24.1]


def test_a_condition_from_a_log_column_prints_its_column_and_range(operator):
    from dynerr_web.testing.benchruns.models import BenchRun

    model = _limited_model()
    profile = F.make_profile()
    tol = make_tolerance(device_model=model, profile=profile)
    run = _run(model, t=20.25, h=45.0, profile=profile)
    BenchRun.objects.filter(pk=run.pk).update(
        environment_log={
            "temperature": {
                "column": "temperature_c",
                "n": 9000,
                "n_missing": 0,
                "mean": 20.25,
                "min": 19.5,
                "max": 21.0,
            }
        }
    )
    run = BenchRun.objects.get(pk=run.pk)
    draft = cert_services.certificate_prepare(run=run, tolerance=tol, prepared_by=operator)
    cert = cert_services.certificate_sign(
        certificate=draft, signer=F.make_user(role=roles.QA_LEAD), password=F.PASSWORD
    )
    with cert.pdf.open("rb") as fh:
        text = " ".join(
            " ".join(p.extract_text() or "" for p in PdfReader(io.BytesIO(fh.read())).pages).split()
        )
    # truth: the summary stored with the run
    assert "20.25 °C (столбец журнала / log column temperature_c: 19.5 … 21 °C)" in text
