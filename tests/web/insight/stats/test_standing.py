"""One definition of "passed" (issue 17 item 5): a run whose certificate would fail never
counts as passed — in the statistics (tallies, batch table, device page), on the run page,
on the prepare page and for the certificate alike.

The runs below pass σ against the limit (σ = 0.30° ≤ 0.5°) but fail another condition of
certification: a 60 s record does not resolve the band (``record_length``), a run outside its
model's environmental limits (``environment``), or a guarded-acceptance tolerance whose guard
band σ's upper end exceeds. Each is checked against what the certification conditions say
on their own (``certification_conditions``), not against what the statistics printed before.
"""

from __future__ import annotations

import re

import pytest
from django.urls import reverse

from dynerr_web.certification.models import Certificate, Tolerance
from dynerr_web.certification.selectors import certification_conditions
from dynerr_web.certification.services import CertificationError, certificate_prepare
from dynerr_web.insight.stats import maintenance
from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.insight.stats.models import CountingRun, RunTally
from dynerr_web.insight.stats.selectors import batch_detail, batch_rows, device_history, summary

from .world import make_user


@pytest.fixture
def mixed(world):
    """Four devices of one batch against a guarded-acceptance tolerance fixed before the
    runs: one passes outright, three pass σ (0.30° ≤ 0.5°) but a certificate would fail."""
    w = world
    Tolerance.objects.filter(pk=w.tolerance.pk).update(active=False)
    w.tolerance = Tolerance.objects.create(
        device_model=w.model,
        profile=w.profile,
        name="IN-1 roll, guarded",
        sigma_limit_deg=0.5,
        decision_rule="guarded",
    )
    w.model.env_temperature_max_c = 30.0
    w.model.save()
    batch = w.batch("A")
    dev = {name: w.device(batch) for name in ("ok", "short", "hot", "wide")}
    runs = {
        "ok": w.run(dev["ok"], 0.30),  # σ_hi = 0.33° ≤ 0.5°: pass
        "short": w.run(dev["short"], 0.30, duration_s=60.0),  # 60 s: band not resolved
        "hot": w.run(dev["hot"], 0.30),  # 35 °C > 30 °C below
        "wide": w.run(dev["wide"], 0.30, ci_high_factor=1.8),  # σ_hi = 0.54° > 0.5°: guarded fail
    }
    for name, run in runs.items():
        run.ambient_temperature_c = 35.0 if name == "hot" else 20.0
        run.save()
    return {**runs, "batch": batch, "world": w, "devices": dev}


def _failing(run, tolerance) -> set[str]:
    return {c.code for c in certification_conditions(run=run, tolerance=tolerance) if not c.ok}


def test_the_conditions_themselves_fail_for_the_runs_that_pass_sigma(mixed):
    tol = mixed["world"].tolerance
    assert {"record_length"} <= _failing(mixed["short"], tol)
    assert {"environment"} <= _failing(mixed["hot"], tol)
    # The guarded run meets every condition: its decision fails (k·σ_hi = 0.54 > 0.5).
    assert "record_length" not in _failing(mixed["wide"], tol)
    assert "environment" not in _failing(mixed["wide"], tol)
    assert "record_length" not in _failing(mixed["ok"], tol)


def test_the_statistics_count_only_the_run_a_certificate_would_pass(mixed):
    s = summary(StatsFilter())
    assert (s.tested, s.passed, s.failed) == (4, 1, 3)
    (row,) = batch_rows(StatsFilter())
    assert (row.passed, row.failed) == (1, 3)
    verdicts = {d.serial: d.verdict for d in batch_detail(mixed["batch"].pk).devices}
    dev = mixed["devices"]
    assert verdicts == {
        dev["ok"].serial: "pass",
        dev["short"].serial: "fail",
        dev["hot"].serial: "fail",
        dev["wide"].serial: "fail",
    }
    for name, expected in (("ok", "pass"), ("short", "fail"), ("hot", "fail"), ("wide", "fail")):
        assert device_history(dev[name].pk).verdict == expected


def test_the_tallies_and_rows_equal_a_computation_from_scratch(mixed):
    cols = maintenance.COLUMNS
    assert list(CountingRun.objects.order_by("run_id").values_list(*cols)) == (
        maintenance.computed_rows()
    )
    tallies = list(RunTally.objects.values_list(*maintenance.TALLY_COLUMNS))
    assert sorted(tallies, key=maintenance._tally_key) == maintenance.computed_tallies()
    # Every counting run of the batch (the bench-by-bench tally): one passed, three failed.
    t = RunTally.objects.get(batch=mixed["batch"])
    assert (t.counting, t.passed, t.failed) == (4, 1, 3)


def test_a_change_of_the_condition_changes_the_count(mixed):
    # The model's temperature limit raised to 40 °C: the hot run meets it and now passes.
    w = mixed["world"]
    w.model.env_temperature_max_c = 40.0
    w.model.save()
    assert (summary(StatsFilter()).passed, summary(StatsFilter()).failed) == (2, 2)
    assert device_history(mixed["devices"]["hot"].pk).verdict == "pass"


def test_a_certificate_cannot_pass_the_runs_the_statistics_fail(mixed):
    w = mixed["world"]
    lead = make_user("lead", "qa_lead")
    for name in ("short", "hot"):
        with pytest.raises(CertificationError) as err:
            certificate_prepare(run=mixed[name], tolerance=w.tolerance, prepared_by=lead)
        assert {c.code for c in err.value.conditions} & {"record_length", "environment"}
    assert not Certificate.objects.exists()


def _verdicts_in(html: str, attr: str) -> list[str]:
    return re.findall(rf'{attr}="([a-z_]*)"', html)


@pytest.mark.parametrize("lang", ["en", "ru"])
def test_the_pages_agree_with_the_statistics(mixed, client, lang):
    w = mixed["world"]
    client.cookies["django_language"] = lang
    lead = make_user("lead", "qa_lead")
    client.force_login(lead)
    for name in ("short", "hot", "wide", "ok"):
        run = mixed[name]
        expected = "pass" if name == "ok" else "fail"
        page = client.get(reverse("benchruns:run_detail", args=[run.pk]))
        assert page.status_code == 200
        html = page.content.decode()
        assert _verdicts_in(html, "data-predicted-verdict") == [expected], name
        prep = client.get(reverse("certificates:prepare", args=[run.pk])).content.decode()
        assert _verdicts_in(prep, "data-predicted-verdict") == [expected], name
        if name in ("short", "hot"):
            code = "record_length" if name == "short" else "environment"
            assert f'data-run-failures="{code}"' in html
            assert f'data-run-failures="{code}"' in prep
    manager = make_user("boss", "manager")
    client.force_login(manager)
    for name, dev in mixed["devices"].items():
        expected = "pass" if name == "ok" else "fail"
        html = client.get(reverse("stats:device", args=[dev.pk])).content.decode()
        sub = html.split('class="sub"', 1)[1].split("</p>", 1)[0]
        assert f'data-verdict="{expected}"' in sub, name
    batch = client.get(reverse("stats:batch", args=[mixed["batch"].pk])).content.decode()
    assert batch.count('data-verdict="fail"') == 3
    assert batch.count('data-verdict="pass"') == 1
    assert w.tolerance.decision_rule == "guarded"
