"""Type-test plans, records and uploads: the service writes, its refusals, its audit.

Truths: the simulated gyro is the turntable delayed by τ = 0.03 s (its follow-up error on a
plateau of rate ω is ω·τ); its static error is δ(ψ) = A + B sin ψ + C cos ψ with the
simulator's A, B, C; the magnetic compass's card settles within its limit of 60 s.
"""

from __future__ import annotations

import math

import pytest
from django.core.exceptions import ValidationError

from analysis.simulate_typetests import COMPASS, GYRO
from dynerr_web.core.models import AuditEntry
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.testing.typetests import selectors, services
from dynerr_web.testing.typetests.models import (
    RESULT_SCHEMA,
    TypeTestPlanItem,
    TypeTestResult,
)
from tests.web import factories as F
from tests.web.conftest import media_files

from .helpers import planned_device, record_files, uploads

pytestmark = pytest.mark.django_db


@pytest.fixture
def lead():
    return F.make_user(role="qa_lead")


def _item(plan, test) -> TypeTestPlanItem:
    return plan.items.get(test=test)


def test_the_gyro_type_test_is_complete_and_each_result_is_physical(lead, tmp_path):
    _device, plan, record = planned_device("gyro", lead)
    files = record_files("gyro", tmp_path / "gyro")
    for test, paths in files.items():
        services.type_test_result_upload(
            record=record, item=_item(plan, test), files=uploads(paths), user=lead
        )
    rows = selectors.record_rows(record)
    assert [r.status for r in rows] == ["passed"] * 6
    assert selectors.record_verdict(rows) == "pass"
    follow = next(r for r in rows if r.item.test == "follow_up").result
    assert follow.schema == RESULT_SCHEMA == follow.result["schema"]
    for part in follow.result["parts"]:
        # ω·τ of a device delayed by τ, within its noise and reading step
        assert part["mean_error_deg"] == pytest.approx(
            part["rate_dps"] * GYRO["latency_s"], abs=0.01
        )
    # each check names the rate band it was judged in, with that band's limit
    # (ISO 22090-1:2002 5.3.4: 0.5° up to 10°/s, 1.5° from 10 to 20°/s)
    bands = {c["band"]: c["limit"] for c in follow.checks}
    assert bands == {"≤ 10°/s": pytest.approx(0.5), "10–20°/s": pytest.approx(1.5)}
    static = next(r for r in rows if r.item.test == "static").result.result["parts"][0]
    a, b, c, _d, _e = GYRO["static_coefficients"]
    got = static["fit"]["coefficients_deg"]
    assert got["A"] == pytest.approx(a, abs=0.005)
    assert got["B"] == pytest.approx(b, abs=0.005)
    assert got["C"] == pytest.approx(c, abs=0.005)
    # every check holds a U where the analysis gives one, and the clause it was judged by
    for row in rows:
        assert row.checks and all(ch["source"] for ch in row.checks)
    # kept under their SHA-256, linked with the names they were uploaded under
    names = sorted(link.name for r in record.results.all() for link in r.file_links.all())
    assert names == sorted(p.name for ps in files.values() for p in ps)
    assert all(len(f.sha256) == 64 for f in RawFile.objects.all())


def test_the_compass_type_test_takes_two_card_records(lead, tmp_path):
    _device, plan, record = planned_device("compass", lead)
    files = record_files("compass", tmp_path / "compass")
    res = services.type_test_result_upload(
        record=record,
        item=_item(plan, "card_settling"),
        files=uploads(files["card_settling"]),
        user=lead,
    )
    assert res.verdict == "pass"
    [part] = res.result["parts"]
    assert len(part["times_s"]) == 2
    assert 0 < part["settling_time_s"] < 60.0
    swirl = services.type_test_result_upload(
        record=record, item=_item(plan, "swirl"), files=uploads(files["swirl"]), user=lead
    )
    [check] = swirl.checks
    assert check["limit"] == pytest.approx(108.0 / COMPASS["field_ut"])


def test_the_speed_correction_leaves_the_simulated_share_of_the_formula(lead, tmp_path):
    # Truth: the simulated gyro leaves 5 % of δ = V cos C/(15.7 cos φ) (ISO 22090-1 6.9)
    _device, plan, record = planned_device("gyro", lead)
    files = record_files("gyro", tmp_path / "g")
    res = services.type_test_result_upload(
        record=record,
        item=_item(plan, "speed_error"),
        files=uploads(files["speed_error"]),
        user=lead,
    )
    [part] = res.result["parts"]
    delta = GYRO["speed_kn"] / (15.7 * math.cos(math.radians(GYRO["latitude_deg"])))
    assert part["formula_deg"] == pytest.approx(delta, rel=1e-12)
    assert part["residual_deg"] == pytest.approx(GYRO["speed_remaining_share"] * delta, abs=0.005)
    [check] = res.checks
    # the limit ±0.35°·sec φ (ISO 22090-1 5.3.3, 20 kn)
    assert check["limit"] == pytest.approx(0.35 / math.cos(math.radians(55.0)))
    assert res.verdict == "pass" and len(res.raw_files.all()) == 1


def test_the_friction_error_is_the_simulated_friction_from_both_sides(lead, tmp_path):
    # Truth: the simulated card rests f = 0.1° short of its original position on the side
    # it was deflected to (ISO 25862 4.5.3), the limit (3/H)° at H = 18 µT
    _device, plan, record = planned_device("compass", lead)
    files = record_files("compass", tmp_path / "c")
    res = services.type_test_result_upload(
        record=record, item=_item(plan, "friction"), files=uploads(files["friction"]), user=lead
    )
    [part] = res.result["parts"]
    f = COMPASS["friction_deg"]
    assert part["returns_deg"] == [pytest.approx(f, abs=0.01), pytest.approx(-f, abs=0.01)]
    [check] = res.checks
    assert check["limit"] == pytest.approx(3.0 / COMPASS["field_ut"])
    assert check["U"] is not None and 0 < check["U"] < 0.05
    assert res.verdict == "pass"
    shas = sorted(r.sha256 for r in res.raw_files.all())
    import hashlib

    assert shas == sorted(hashlib.sha256(p.read_bytes()).hexdigest() for p in files["friction"])


@pytest.mark.parametrize(
    ("names", "code"),
    [(["friction_left"], "too_few_releases"), (["card_left", "card_right"], "no_original")],
)
def test_a_friction_record_the_test_cannot_use_is_refused(lead, tmp_path, settings, names, code):
    _device, plan, record = planned_device("compass", lead)
    record_files("compass", tmp_path / "c")
    paths = [tmp_path / "c" / f"{n}.csv" for n in names]
    with pytest.raises(ValidationError) as exc:
        services.type_test_result_upload(
            record=record, item=_item(plan, "friction"), files=uploads(paths), user=lead
        )
    [err] = exc.value.error_dict["log"]
    assert err.code == code and code in err.messages[0]
    assert TypeTestResult.objects.count() == 0 and RawFile.objects.count() == 0
    assert media_files(settings.MEDIA_ROOT) == []


def test_an_unreadable_file_is_refused_with_its_code_and_changes_nothing(lead, settings):
    _device, plan, record = planned_device("gyro", lead)
    entries = AuditEntry.objects.count()
    bad = F.uploaded("ramps.csv", "time_s,reference_deg,device_deg\n0,1,x\n0.05,1,1\n")
    with pytest.raises(ValidationError) as exc:
        services.type_test_result_upload(
            record=record, item=_item(plan, "follow_up"), files=[bad], user=lead
        )
    [err] = exc.value.error_dict["log"]
    assert err.code == "not_a_number"
    assert "x" in err.messages[0]
    assert TypeTestResult.objects.count() == 0
    assert RawFile.objects.count() == 0
    assert media_files(settings.MEDIA_ROOT) == []
    assert AuditEntry.objects.count() == entries


def test_the_same_card_record_twice_is_refused_and_changes_nothing(lead, tmp_path, settings):
    _device, plan, record = planned_device("compass", lead)
    left = record_files("compass", tmp_path / "c")["card_settling"][0]
    with pytest.raises(ValidationError) as exc:
        services.type_test_result_upload(
            record=record, item=_item(plan, "card_settling"), files=uploads([left, left]), user=lead
        )
    assert exc.value.error_dict["log2"][0].code == "same_file_twice"
    assert TypeTestResult.objects.count() == 0 and RawFile.objects.count() == 0
    assert media_files(settings.MEDIA_ROOT) == []


def test_a_record_the_test_cannot_use_is_refused_at_upload_and_changes_nothing(
    lead, tmp_path, settings
):
    device, plan, _record = planned_device("gyro", lead)
    record_count = type(_record).objects.count()
    _record.delete()  # the upload opens the record itself: a refusal must not leave one
    files = record_files("gyro", tmp_path / "g")
    entries = AuditEntry.objects.count()
    # the 180° turn rests on two headings only: the static test refuses it
    with pytest.raises(ValidationError) as exc:
        services.type_test_device_upload(
            device=device,
            item=_item(plan, "static"),
            files=uploads(files["course_change"]),
            user=lead,
        )
    [err] = exc.value.error_dict["log"]
    assert err.code == "too_few_headings"
    assert "too_few_headings" in err.messages[0]  # the code is in the words too
    assert TypeTestResult.objects.count() == 0 and RawFile.objects.count() == 0
    assert type(_record).objects.count() == record_count - 1
    assert media_files(settings.MEDIA_ROOT) == []
    assert AuditEntry.objects.count() == entries
    assert selectors.record_of_device(device.pk) is None


def test_the_test_refusal_is_worded_in_russian_with_its_code(lead, tmp_path):
    from django.utils import translation

    _device, plan, record = planned_device("gyro", lead)
    files = record_files("gyro", tmp_path / "g")
    with translation.override("ru"), pytest.raises(ValidationError) as exc:
        services.type_test_result_upload(
            record=record,
            item=_item(plan, "static"),
            files=uploads(files["course_change"]),
            user=lead,
        )
    [err] = exc.value.error_dict["log"]
    msg = err.messages[0]
    assert err.code == "too_few_headings" and "too_few_headings" in msg
    assert any("а" <= ch <= "я" for ch in msg.lower())  # Cyrillic words, not only the English
    row = next(r for r in selectors.record_rows(record) if r.item.test == "static")
    assert row.status == "missing"


def test_the_lab_limit_decides_and_its_clause_is_named(lead, tmp_path):
    _device, plan, record = planned_device("gyro", lead)
    item = _item(plan, "follow_up")
    services.type_test_plan_item_update(
        item=item,
        user=lead,
        preset=item.preset,
        rule="simple",
        params=item.params,
        limit_overrides={"follow_up_error": 0.2},
        lab_clause="Lab method LM-7, 4.2",
        program=item.program,
    )
    files = record_files("gyro", tmp_path / "g")
    res = services.type_test_result_upload(
        record=record, item=item, files=uploads(files["follow_up"]), user=lead
    )
    # ω·τ at 10°/s is 0.3° > 0.2°: the lab's limit fails it
    assert res.verdict == "fail"
    assert {c["source"] for c in res.checks} == {"Lab method LM-7, 4.2"}
    assert {c["limit"] for c in res.checks} == {0.2}
    assert selectors.item_sources(item)[0] == "Lab method LM-7, 4.2"


def test_plan_refusals(lead):
    device = F.make_device()
    plan = services.type_test_plan_create(
        device_model=device.device_model, name="p", items=[], user=lead
    )
    with pytest.raises(ValidationError) as exc:
        services.type_test_plan_item_add(plan=plan, test="static", preset="nope", user=lead)
    assert exc.value.error_dict["preset"][0].code == "unknown_preset"
    with pytest.raises(ValidationError) as exc:
        services.type_test_plan_item_add(
            plan=plan, test="static", limit_overrides={"static_error": -1}, user=lead
        )
    assert exc.value.error_dict["limit_overrides"][0].code == "bad_limit"
    with pytest.raises(ValidationError) as exc:
        services.type_test_plan_item_add(
            plan=plan, test="static", limit_overrides={"sigma": 1}, user=lead
        )
    assert exc.value.error_dict["limit_overrides"][0].code == "unknown_quantity"
    with pytest.raises(ValidationError) as exc:
        services.type_test_plan_create(device_model=device.device_model, name="q", user=lead)
    assert exc.value.code == "plan_exists"
    other = F.make_device()
    with pytest.raises(ValidationError) as exc:
        services.type_test_record_open(device=other, user=lead)
    assert exc.value.code == "no_plan"
    assert plan.items.count() == 0


def test_writes_are_audited_under_the_user(lead, tmp_path):
    _device, plan, record = planned_device("compass", lead)
    files = record_files("compass", tmp_path / "c")
    res = services.type_test_result_upload(
        record=record, item=_item(plan, "static"), files=uploads(files["static"]), user=lead
    )
    for label, pk in (
        ("testing.typetestplan", plan.pk),
        ("testing.typetestrecord", record.pk),
        ("testing.typetestresult", res.pk),
    ):
        entry = AuditEntry.objects.get(model=label, object_pk=str(pk), action="create")
        assert entry.actor_id == lead.pk
    assert math.isfinite(res.checks[0]["value"])
