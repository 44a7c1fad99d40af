"""The type-test pages: every view checks the role, uploads refuse bad files on the form,
the result page embeds its figure's data, the device page links the record."""

from __future__ import annotations

import json
import re

import pytest
from django.urls import reverse

from dynerr_web.core import roles
from dynerr_web.testing.typetests import services
from dynerr_web.testing.typetests.models import TypeTestPlan, TypeTestResult
from tests.web import factories as F

from .helpers import planned_device, record_files, uploads

pytestmark = pytest.mark.django_db


@pytest.fixture
def gyro(tmp_path):
    lead = F.make_user(role=roles.QA_LEAD)
    device, plan, record = planned_device("gyro", lead)
    files = record_files("gyro", tmp_path / "g")
    results = {
        t: services.type_test_result_upload(
            record=record, item=plan.items.get(test=t), files=uploads(ps), user=lead
        )
        for t, ps in files.items()
    }
    return device, plan, record, results, files


def _urls(device, plan, results):
    item = plan.items.get(test="follow_up")
    return {
        "record": reverse("typetests:record", args=[device.pk]),
        "result": reverse("typetests:result_detail", args=[results["follow_up"].pk]),
        "plan": reverse("typetests:plan_detail", args=[plan.pk]),
        "upload": reverse("typetests:upload", args=[device.pk, item.pk]),
        "edit": reverse("typetests:item_edit", args=[item.pk]),
        "add": reverse("typetests:item_add", args=[plan.pk]),
        "plan_new": reverse("typetests:plan_new", args=[F.make_device_model().pk]),
    }


READERS = {"record", "result", "plan"}
ACCESS = {
    roles.QA_OPERATOR: READERS | {"upload"},
    roles.QA_LEAD: READERS | {"upload", "edit", "add", "plan_new"},
    roles.MANAGER: READERS,
    roles.AUDITOR: READERS,
    roles.ADMIN: READERS | {"upload", "edit", "add", "plan_new"},
}


def test_every_view_checks_the_role(client, gyro):
    device, plan, _record, results, _files = gyro
    urls = _urls(device, plan, results)
    for role, allowed in ACCESS.items():
        client.force_login(F.make_user(role=role))
        for name, url in urls.items():
            assert client.get(url).status_code == (200 if name in allowed else 403), (role, name)
        # a read-only role cannot post an upload or an edit
        if "upload" not in allowed:
            assert client.post(urls["upload"], {}).status_code == 403
        if "edit" not in allowed:
            assert client.post(urls["edit"], {}).status_code == 403
        client.logout()
    assert client.get(urls["record"]).status_code == 302  # anonymous: to the login page


def test_the_record_page_lists_each_test_with_clause_status_and_verdict(client, gyro):
    device, _plan, _record, _results, _files = gyro
    client.force_login(F.make_user(role=roles.MANAGER))
    html = client.get(reverse("typetests:record", args=[device.pk])).content.decode()
    assert html.count('data-status="passed"') >= 5
    assert "ISO 22090-1 (2002 (1st ed.)) 5.3.4" in html
    assert "IMO A.821(19) (adopted 1995-11-23) Annex 4.1.1" in html
    assert 'data-record-verdict="pass"' in html
    page = client.get(reverse("devices:device_detail", args=[device.pk])).content.decode()
    assert reverse("typetests:record", args=[device.pk]) in page


def _figure(html: str) -> dict:
    m = re.search(
        r'<script id="typetest-figure" type="application/json">(.*?)</script>', html, re.S
    )
    assert m, "no figure data"
    return json.loads(m.group(1))


def test_the_result_pages_embed_their_figures(client, gyro):
    _device, _plan, _record, results, _files = gyro
    client.force_login(F.make_user(role=roles.AUDITOR))
    fu = _figure(
        client.get(
            reverse("typetests:result_detail", args=[results["follow_up"].pk])
        ).content.decode()
    )
    # |ε − b| against |rate|: the plateaus' follow-up errors (the checked values) under
    # each rate band's limit, both turn directions together
    assert fu["x"] == "turn_rate" and fu["y"] == "error_magnitude"
    plateau = next(t for t in fu["traces"] if t["name"] == "plateau")
    assert sorted(round(v) for v in plateau["x"]) == [10, 20]
    checked = sorted(p["follow_up_error_deg"] for p in results["follow_up"].result["parts"])
    assert sorted(plateau["y"]) == pytest.approx(checked)
    assert {(b["x0"], b["x1"], b["y0"], b["y1"]) for b in fu["bands"]} == {
        (0.0, 10.0, 0.0, 0.5),
        (10.0, 20.0, 0.0, 1.5),
    }
    measured = next(t for t in fu["traces"] if t["name"] == "measured")
    assert min(measured["x"]) >= 0 and min(measured["y"]) >= 0
    st = _figure(
        client.get(
            reverse("typetests:result_detail", args=[results["settling"].pk])
        ).content.decode()
    )
    [band] = st["bands"]
    assert band["y1"] - band["y0"] == pytest.approx(0.7)
    readings = next(t for t in st["traces"] if t["name"] == "readings")
    assert max(readings["y"]) - min(readings["y"]) <= 0.7 + 1e-9  # the three readings lie in it
    dev = _figure(
        client.get(reverse("typetests:result_detail", args=[results["static"].pk])).content.decode()
    )
    fit = next(t for t in dev["traces"] if t["name"] == "fit")
    # the A–E curve at ψ = 90° is A + B (the simulated 0.2 + 0.05), to the fit's accuracy
    assert fit["y"][fit["x"].index(90.0)] == pytest.approx(0.25, abs=0.005)
    assert len(fit["x"]) == 181


def test_an_upload_through_the_form_refuses_a_bad_file_and_keeps_nothing(client, gyro):
    device, plan, _record, _results, _files = gyro
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    item = plan.items.get(test="static")
    before = TypeTestResult.objects.count()
    bad = F.uploaded("static.csv", "time_s,reference_deg,device_deg\n0,1,x\n")
    r = client.post(reverse("typetests:upload", args=[device.pk, item.pk]), {"log": bad})
    assert r.status_code == 200
    assert "is not a number" in r.content.decode()
    assert TypeTestResult.objects.count() == before


def test_an_upload_the_test_refuses_shows_the_coded_reason_in_russian_and_keeps_nothing(
    client, gyro
):
    device, plan, _record, _results, files = gyro
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    item = plan.items.get(test="static")
    before = TypeTestResult.objects.filter(item=item).count()
    [up] = uploads(files["course_change"])  # a 180° turn: two headings held, not four
    r = client.post(
        reverse("typetests:upload", args=[device.pk, item.pk]),
        {"log": up},
        HTTP_ACCEPT_LANGUAGE="ru",
    )
    html = r.content.decode()
    assert r.status_code == 200
    assert "too_few_headings" in html and "код" in html
    assert TypeTestResult.objects.filter(item=item).count() == before


def test_an_upload_through_the_form_tests_and_redirects(client, gyro):
    device, plan, _record, _results, files = gyro
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    item = plan.items.get(test="course_change")
    [up] = uploads(files["course_change"])
    r = client.post(reverse("typetests:upload", args=[device.pk, item.pk]), {"log": up})
    assert r.status_code == 302
    res = TypeTestResult.objects.filter(item=item).order_by("-pk").first()
    assert r["Location"] == reverse("typetests:result_detail", args=[res.pk])
    assert res.verdict == "pass"


def test_a_lead_makes_a_plan_and_edits_a_limit(client):
    lead = F.make_user(role=roles.QA_LEAD)
    client.force_login(lead)
    model = F.make_device_model(kind="gyrocompass")
    r = client.post(reverse("typetests:plan_new", args=[model.pk]), {"name": "Gyro plan"})
    plan = TypeTestPlan.objects.get(device_model=model)
    assert r.status_code == 302 and plan.items.count() == 6
    item = plan.items.get(test="static")
    r = client.post(
        reverse("typetests:item_edit", args=[item.pk]),
        {
            "preset": "msc116",
            "rule": "guarded",
            "lab_clause": "LM-3 2.1",
            "program": "8 holds",
            "limit_0": "0.8",
        },
    )
    assert r.status_code == 302
    item.refresh_from_db()
    assert item.limit_overrides == {"static_error": 0.8} and item.rule == "guarded"
    assert item.lab_clause == "LM-3 2.1"
    r = client.post(reverse("typetests:item_add", args=[plan.pk]), {"test": "dynamic"})
    added = plan.items.get(test="dynamic")
    assert r["Location"] == reverse("typetests:item_edit", args=[added.pk])
    assert added.position == 7 and added.preset == "msc116"


def test_russian_pages_render(client, gyro):
    device, plan, _record, results, _files = gyro
    client.force_login(F.make_user(role=roles.ADMIN))
    client.cookies["django_language"] = "ru"
    for name, url in _urls(device, plan, results).items():
        r = client.get(url, HTTP_ACCEPT_LANGUAGE="ru")
        assert r.status_code == 200, name
        assert 'lang="ru"' in r.content.decode()
    html = client.get(_urls(device, plan, results)["result"], HTTP_ACCEPT_LANGUAGE="ru")
    m = re.search(
        r'<script id="typetest-labels" type="application/json">(.*?)</script>',
        html.content.decode(),
        re.S,
    )
    assert m and json.loads(m.group(1))["turn_rate"] == "|скорость поворота|, °/с"
    client.cookies["django_language"] = "ru"
    html = client.get(
        reverse("typetests:record", args=[device.pk]), HTTP_ACCEPT_LANGUAGE="ru"
    ).content.decode()
    assert "Типовые испытания" in html or "Типовое испытание" in html
