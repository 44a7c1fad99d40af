"""The certificate page shows what its PDF carries (issue 17 item 3): the customer with the
order, the run's environmental conditions with their limits and the bench's reference, in
English and in Russian, to a manager."""

from __future__ import annotations

import pytest

from dynerr_web.certification import services as cert_services
from dynerr_web.registry import services as dev_services
from dynerr_web.registry.models import Device
from tests.web import factories as F
from tests.web.certification.factories import make_tolerance
from tests.web.testing.benchruns.test_environment import _limited_model, _run

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


@pytest.mark.parametrize(
    ("lang", "words"),
    [
        ("en", ("Customer", "Order reference", "Ambient temperature", "Reference standard")),
        ("ru", ("Заказчик", "Номер заказа", "Температура", "Эталон")),
    ],
)
def test_the_certificate_page_names_customer_conditions_and_reference(
    live_server, browser, lab_key, lang, words
):
    lead = F.make_user(role="qa_lead", username="lead-p")
    operator = F.make_user(role="qa_operator", username="op-p")
    model = _limited_model()
    customer = dev_services.customer_create(user=lead, name="Nordic Navigation AS")
    batch = dev_services.batch_create(device_model=model, code=f"B-{model.pk}")
    dev_services.customer_assign(
        customer=customer, user=lead, batches=[batch], order_reference="PO-2026-4711"
    )
    profile = F.make_profile()
    tol = make_tolerance(device_model=model, profile=profile)
    bench = F.make_bench()
    bench.reference_sensor = "optical encoder RA26-0042"
    bench.calibration_certificate = "CAL-77"
    bench.save()
    run = _run(model, t=20.5, h=45.0, v=24.1, profile=profile, bench=bench)
    Device.objects.filter(pk=run.device_id).update(batch=batch)
    run.refresh_from_db()
    draft = cert_services.certificate_prepare(run=run, tolerance=tol, prepared_by=operator)
    cert = cert_services.certificate_sign(certificate=draft, signer=lead, password=F.PASSWORD)
    manager = F.make_user(role="manager", username="m-p")
    ctx = browser.new_context()
    ctx.add_cookies([{"name": "django_language", "value": lang, "url": live_server.url}])
    page = ctx.new_page()
    page.goto(f"{live_server.url}/login/")
    page.fill("#id_username", manager.username)
    page.fill("#id_password", F.PASSWORD)
    page.click("button[type=submit]")
    page.wait_for_url(f"{live_server.url}/")
    page.goto(f"{live_server.url}/certificates/{cert.pk}/")
    main = page.inner_text("main")
    for w in words:
        assert w in main, w
    assert page.inner_text("[data-customer]").count("Nordic Navigation AS") == 1
    assert page.inner_text("[data-order]") == "PO-2026-4711"
    # truth: the values recorded on the run and the model's limits
    cell = page.inner_text("[data-env=temperature] td")
    assert cell.startswith("20.5 °C") and "15.0 … 25.0 °C" in cell, cell
    assert "CAL-77" in page.inner_text("[data-reference]")
    ctx.close()
