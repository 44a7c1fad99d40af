"""The run page: live state, the result with its figures, the comparisons, the raw files."""

from __future__ import annotations

import hashlib
import json
import re

import pytest
from django.urls import reverse

from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from dynerr_web.testing.benchruns.curves import MAX_SERIES_POINTS
from dynerr_web.testing.benchruns.models import BenchRun, Status
from tests.web import factories as F

pytestmark = pytest.mark.django_db


def _curves(html: str) -> dict:
    m = re.search(r'<script id="curves" type="application/json">(.*?)</script>', html, re.S)
    assert m, "the curves are embedded with json_script"
    return json.loads(m.group(1))


def test_a_finished_run_shows_sigma_its_interval_and_the_figures(world, client):
    client.force_login(world.qa)
    html = client.get(reverse("benchruns:run_detail", args=[world.run.pk])).content.decode()
    result = world.run.result
    # Truth: the simulator's analytic σ lies inside the interval the page shows.
    assert result.sigma_ci_low_deg <= world.sim.sigma_analytic <= result.sigma_ci_high_deg
    assert f'data-sigma="{result.sigma_deg}"' in html
    assert f'data-ci-low="{result.sigma_ci_low_deg}"' in html
    for kind in ("psd", "series", "corr", "response", "motion"):
        assert f'data-plot="{kind}"' in html
    assert 'data-table="bands"' in html and "motion band" in html
    assert "data-findings" in html
    assert result.analysis_version in html
    # plotly.js is not a <script> of the page: static/js/plotdraw.js loads it near a figure.
    assert 'data-plotly="/static/vendor/plotly/plotly-dynerr.min.js"' in html
    assert not re.search(r"<script[^>]*\bsrc=\"[^\"]*plotly", html)
    assert html.count('class="plot-loading"') == html.count("data-plot=") == 5
    assert "data-status-url" not in html  # nothing to poll any more


def _chi2_interval(sigma: float, nu: float) -> tuple[float, float]:
    # Reference: the chi-square interval of METHOD.md, ν·σ̂²/σ² ~ χ²_ν, computed by scipy.
    from scipy.stats import chi2

    return (sigma * (nu / chi2.ppf(0.975, nu)) ** 0.5, sigma * (nu / chi2.ppf(0.025, nu)) ** 0.5)


def test_the_run_page_names_the_degrees_of_freedom_its_interval_was_drawn_with(world, client):
    client.force_login(world.qa)
    html = client.get(reverse("benchruns:run_detail", args=[world.run.pk])).content.decode()
    result = world.run.result
    shown = float(re.search(r"χ², ν = ([0-9.]+)", html).group(1))
    # The ν printed under the interval must reproduce it: a PSD ordinate's ν (result.dof) does
    # not, the variance's ν (dof_sigma, 2·T·B_s) does. 3 significant figures shown → 1 %.
    lo, hi = _chi2_interval(result.sigma_deg, shown)
    assert lo == pytest.approx(result.sigma_ci_low_deg, rel=0.01)
    assert hi == pytest.approx(result.sigma_ci_high_deg, rel=0.01)
    assert shown == pytest.approx(result.summary["dof_sigma"], rel=0.01)
    dof_card = re.search(r"data-dof-sigma>([0-9.]+)<", html).group(1)
    assert float(dof_card) == pytest.approx(result.summary["dof_sigma"], rel=0.01)


def test_the_sea_trial_page_names_the_degrees_of_freedom_of_its_interval(world, client):
    client.force_login(world.qa)
    html = client.get(reverse("references:trial_detail", args=[world.trial.pk])).content.decode()
    s = world.trial.summary
    shown = float(re.search(r'<div class="note">ν = ([0-9.]+)</div>', html).group(1))
    lo, hi = _chi2_interval(s["sigma_deg"], shown)
    assert (lo, hi) == pytest.approx(tuple(s["sigma_ci95_deg"]), rel=0.01)


def test_the_motion_check_levels_are_printed_in_hundredths_of_a_db(world, client):
    client.force_login(world.qa)
    html = client.get(reverse("benchruns:run_detail", args=[world.run.pk])).content.decode()
    table = html.split("level, dB", 1)[1].split("</table>", 1)[0]
    rows = re.findall(r"<tr>(.*?)</tr>", table, re.S)
    bands = world.run.result.motion_check["bands"]
    assert len(rows) == len(bands) > 0
    for row, band in zip(rows, bands, strict=True):
        level = re.findall(r'<td class="num">(.*?)</td>', row)[3]
        # A level of 1e-9 dB printed to two significant figures (0.0000000015) overflowed the
        # table; dB are read to 0.01.
        assert re.fullmatch(r"-?\d+\.\d\d", level), level
        assert float(level) == pytest.approx(band["level_db"], abs=0.005)


def test_the_embedded_curves_are_display_sized(world, client):
    client.force_login(world.qa)
    html = client.get(reverse("benchruns:run_detail", args=[world.run.pk])).content.decode()
    curves = _curves(html)
    n = round(world.sim.duration_s * world.sim.fs)
    assert n > MAX_SERIES_POINTS  # the record is longer than what the chart gets
    assert len(curves["series"]["t"]) <= MAX_SERIES_POINTS
    assert set(curves) >= {"psd", "motion_band", "series", "corr", "response", "motion"}
    assert len(json.dumps(curves)) < 400_000


def test_the_run_page_names_the_raw_files_with_their_sha256(world, client):
    client.force_login(world.qa)
    html = client.get(reverse("benchruns:run_detail", args=[world.run.pk])).content.decode()
    raw = world.run.raw_files.get()
    assert raw.sha256 in html
    assert reverse("benchruns:raw_file_download", args=[raw.pk]) in html


def test_the_download_streams_the_stored_bytes_and_is_audited(world, client, user_factory):
    auditor = user_factory(role=roles.AUDITOR)
    client.force_login(auditor)
    raw = world.run.raw_files.get()
    resp = client.get(reverse("benchruns:raw_file_download", args=[raw.pk]))
    assert resp.status_code == 200
    body = b"".join(resp.streaming_content)
    # Truth: hashlib over the bytes received, against the hash recorded at upload.
    assert hashlib.sha256(body).hexdigest() == raw.sha256
    assert raw.original_name in resp["Content-Disposition"]
    entry = AuditEntry.objects.filter(model="benchruns.rawfile", object_pk=str(raw.pk)).last()
    assert entry.changes["event"] == "download"
    assert entry.actor_username == auditor.username


def test_beside_the_result_are_the_sea_trial_and_the_deterministic_table(world, client):
    client.force_login(world.qa)
    html = client.get(reverse("benchruns:run_detail", args=[world.run.pk])).content.decode()
    assert world.trial.status == Status.DONE
    assert reverse("references:trial_detail", args=[world.trial.pk]) in html
    assert 'data-table="sea-trials"' in html
    assert 'data-table="deterministic"' in html
    assert "T = 5.00 s" in html and "T = 7.00 s" in html


def test_a_run_outside_the_abort_band_is_marked_invalid(world, client):
    BenchRun.objects.filter(pk=world.run.pk).update(motion_valid=False)
    client.force_login(world.qa)
    html = client.get(reverse("benchruns:run_detail", args=[world.run.pk])).content.decode()
    assert 'class="banner-invalid"' in html and "INVALID" in html
    assert 'class="flagged"' in client.get(reverse("benchruns:run_list")).content.decode()


def test_a_run_on_a_bench_out_of_calibration_is_flagged(client, media_root):
    program = F.make_program(bench=F.make_bench(in_calibration=False))
    run, _ = F.make_run(program=program)
    assert run.bench_in_calibration is False
    client.force_login(run.operator)
    html = client.get(reverse("benchruns:run_detail", args=[run.pk])).content.decode()
    assert 'data-calibration="out"' in html


def test_a_queued_run_polls_its_status(client, media_root):
    run, _ = F.make_run()
    client.force_login(run.operator)
    html = client.get(reverse("benchruns:run_detail", args=[run.pk])).content.decode()
    assert f'data-status-url="{reverse("benchruns:run_status", args=[run.pk])}"' in html
    assert 'data-status="queued"' in html
    assert "js/runstatus.js" in html
    state = client.get(reverse("benchruns:run_status", args=[run.pk])).json()
    assert state["status"] == "queued" and state["done"] is False and state["error"] is None
    assert "sigma_deg" not in state


def test_a_failed_run_shows_its_error_and_no_figures(client, media_root):
    run, _ = F.make_run()
    BenchRun.objects.filter(pk=run.pk).update(
        status=Status.FAILED, error="run.csv: record too short for a 0.01 Hz resolution"
    )
    client.force_login(run.operator)
    html = client.get(reverse("benchruns:run_detail", args=[run.pk])).content.decode()
    assert "data-run-error" in html and "record too short" in html
    assert "data-plot" not in html
    state = client.get(reverse("benchruns:run_status", args=[run.pk])).json()
    assert state["done"] is True and "record too short" in state["error"]


def test_the_status_of_a_finished_run_carries_sigma(world, client):
    client.force_login(world.qa)
    state = client.get(reverse("benchruns:run_status", args=[world.run.pk])).json()
    assert state["status"] == "done" and state["done"] is True
    assert state["sigma_deg"] == pytest.approx(world.run.result.sigma_deg, rel=1e-12)


def test_the_sea_trial_page_compares_with_the_bench_runs(world, client):
    client.force_login(world.qa)
    html = client.get(reverse("references:trial_detail", args=[world.trial.pk])).content.decode()
    assert 'data-table="bench-runs"' in html
    assert reverse("benchruns:run_detail", args=[world.run.pk]) in html
    assert 'data-plot="psd"' in html
    # Both logs come from the same simulated device on the same program (no clock offset):
    # the trial's σ is the simulator's analytic σ within its interval.
    lo, hi = world.trial.summary["sigma_ci95_deg"]
    sim = F.simulated_run(program=world.program, seed=5)
    assert lo <= sim.sigma_analytic <= hi
