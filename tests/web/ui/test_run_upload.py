"""The QA upload page: preview of each file, bad files refused with the reader's message and
nothing stored, the confirmed upload queued and analysed to the simulator's σ."""

from __future__ import annotations

import io
import zipfile

import pytest
from django.urls import reverse

from dynerr_web.core import roles
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.testing.benchruns.models import BenchRun, DeterministicSeries, Status
from tests.web import factories as F
from tests.web.conftest import media_files

pytestmark = pytest.mark.django_db

XHR = {"HTTP_X_REQUESTED_WITH": "XMLHttpRequest"}

# Header is line 1, two good rows are lines 2-3: the reader must name line 4.
BAD_ROWS = F.csv_bytes([[0.0, 1.0, 1.1], [0.05, 1.2, 1.3]]) + b"0.10,abc,1.4\n"


@pytest.fixture
def qa_client(client):
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    return client


@pytest.fixture
def program():
    return F.make_program()


def _form(program, device, log, **extra):
    data = {
        "device": device.pk,
        "bench": program.bench.pk,
        "program": program.pk,
        "estimator": "blackman-tukey",
        "heading": "auto",
        "log": log,
    }
    data.update(extra)
    return data


def test_the_preview_shows_the_first_rows_columns_and_units(qa_client, program, media_root):
    sim = F.simulated_run(program=program)
    resp = qa_client.post(
        reverse("benchruns:run_preview"), {"file": F.simulated_csv(sim), "role": "log"}, **XHR
    )
    assert resp.status_code == 200
    body = resp.json()
    assert body["ok"] is True
    p = body["preview"]
    assert p["format"] == "csv"
    # Columns as analysis.simulate.write_csv writes them: time_s, reference_deg, device_deg.
    assert [c["name"] for c in p["columns"]] == ["time_s", "reference_deg", "device_deg"]
    assert [c["unit"] for c in p["columns"]][1:] == ["deg", "deg"]
    assert len(p["rows"]) == 10
    # The simulated rate is 20 Hz (F.simulated_run's default).
    assert p["fs_hz"] == pytest.approx(20.0, rel=1e-6)
    # A preview stores nothing.
    assert RawFile.objects.count() == 0 and media_files(media_root) == []


def test_the_preview_refuses_a_bad_file_with_the_line_and_stores_nothing(qa_client, media_root):
    resp = qa_client.post(
        reverse("benchruns:run_preview"),
        {"file": F.uploaded("broken.csv", BAD_ROWS), "role": "log"},
        **XHR,
    )
    assert resp.status_code == 400
    body = resp.json()
    assert body["ok"] is False
    assert "broken.csv" in body["error"] and "line 4" in body["error"]
    assert "expected" in body["error"]
    assert RawFile.objects.count() == 0 and media_files(media_root) == []


def test_the_preview_needs_post(qa_client):
    assert qa_client.get(reverse("benchruns:run_preview")).status_code == 405


def test_a_bad_log_on_confirm_shows_the_readers_message_and_stores_nothing(
    qa_client, program, media_root
):
    device = F.make_device()
    resp = qa_client.post(
        reverse("benchruns:run_new"), _form(program, device, F.uploaded("broken.csv", BAD_ROWS))
    )
    assert resp.status_code == 200  # the form again, with the message
    html = resp.content.decode()
    assert "broken.csv, line 4" in html
    assert BenchRun.objects.count() == 0 and RawFile.objects.count() == 0
    assert media_files(media_root) == []


def test_a_bad_log_through_the_script_gets_field_errors_as_json(qa_client, program, media_root):
    device = F.make_device()
    resp = qa_client.post(
        reverse("benchruns:run_new"),
        _form(program, device, F.uploaded("broken.csv", BAD_ROWS)),
        **XHR,
    )
    assert resp.status_code == 400
    errors = resp.json()["errors"]
    assert any("line 4" in m for m in errors["log"])
    assert BenchRun.objects.count() == 0 and media_files(media_root) == []


def test_a_run_needs_a_program_or_a_profile(qa_client, program):
    device = F.make_device()
    data = _form(program, device, F.uploaded("x.csv", BAD_ROWS))
    data["program"] = ""
    resp = qa_client.post(reverse("benchruns:run_new"), data, **XHR)
    assert resp.status_code == 400
    assert "program" in resp.json()["errors"]
    assert BenchRun.objects.count() == 0


def test_a_confirmed_upload_is_queued_then_analysed_to_the_analytic_sigma(
    qa_client, program, django_capture_on_commit_callbacks
):
    device = F.make_device()
    sim = F.simulated_run(program=program)
    with django_capture_on_commit_callbacks(execute=True):
        resp = qa_client.post(
            reverse("benchruns:run_new"), _form(program, device, F.simulated_csv(sim)), **XHR
        )
    assert resp.status_code == 201
    body = resp.json()
    run = BenchRun.objects.get(pk=body["id"])
    assert body["redirect"] == reverse("benchruns:run_detail", args=[run.pk])
    assert run.operator.groups.filter(name=roles.QA_OPERATOR).exists()
    assert run.status == Status.DONE
    result = run.result
    # Truth: the simulator's analytic σ of ε = y − x, inside the 95 % interval of the estimate.
    assert result.sigma_ci_low_deg <= sim.sigma_analytic <= result.sigma_ci_high_deg
    page = qa_client.get(body["redirect"]).content.decode()
    assert f'data-sigma="{result.sigma_deg}"' in page


def test_without_javascript_the_upload_redirects_to_the_run(qa_client, program):
    device = F.make_device()
    sim = F.simulated_run(program=program)
    resp = qa_client.post(
        reverse("benchruns:run_new"), _form(program, device, F.simulated_csv(sim))
    )
    run = BenchRun.objects.get()
    assert resp.status_code == 302
    assert resp["Location"] == reverse("benchruns:run_detail", args=[run.pk])
    assert run.status == Status.QUEUED  # the worker has not run: on_commit not executed


def test_the_form_preselects_the_device_from_the_query(qa_client, program):
    device = F.make_device()
    html = qa_client.get(reverse("benchruns:run_new") + f"?device={device.pk}").content.decode()
    assert f'<option value="{device.pk}" selected>' in html


def _harmonic(amp: float, per: float) -> tuple[str, bytes]:
    from analysis import simulate

    run = simulate.simulate_harmonic(
        simulate.make_device("inclinometer"),
        amplitude_deg=amp,
        period_s=per,
        fs=20.0,
        duration_s=6 * per,
        seed=1,
    )
    buf = io.StringIO()
    buf.write("time_s,reference_deg,device_deg\n")
    for t, x, y in zip(run.t, run.x, run.y, strict=True):
        buf.write(f"{t:.6f},{x:.6f},{y:.6f}\n")
    return f"A{amp:g}_T{per:g}.csv", buf.getvalue().encode()


def test_a_deterministic_series_takes_one_zip_of_harmonic_logs(
    qa_client, django_capture_on_commit_callbacks
):
    device = F.make_device()
    bench = F.make_bench()
    archive = io.BytesIO()
    with zipfile.ZipFile(archive, "w") as zf:
        for amp, per in ((2.0, 5.0), (2.0, 7.0), (5.0, 5.0)):
            name, content = _harmonic(amp, per)
            zf.writestr(name, content)
    upload = F.uploaded("series.zip", archive.getvalue())
    with django_capture_on_commit_callbacks(execute=True):
        resp = qa_client.post(
            reverse("benchruns:series_new"),
            {"device": device.pk, "bench": bench.pk, "heading": "auto", "files": [upload]},
            **XHR,
        )
    assert resp.status_code == 201, resp.content
    series = DeterministicSeries.objects.get(pk=resp.json()["id"])
    assert series.status == Status.DONE
    assert series.runs.count() == 3
    html = qa_client.get(resp.json()["redirect"]).content.decode()
    assert 'data-table="deterministic"' in html
    assert "T = 7.00 s" in html and "±5.00°" in html


def test_a_deterministic_series_takes_several_files(qa_client):
    device = F.make_device()
    bench = F.make_bench()
    files = [F.uploaded(*_harmonic(5.0, per)) for per in (5.0, 7.0)]
    resp = qa_client.post(
        reverse("benchruns:series_new"),
        {"device": device.pk, "bench": bench.pk, "heading": "auto", "files": files},
        **XHR,
    )
    assert resp.status_code == 201, resp.content
    assert DeterministicSeries.objects.get().runs.count() == 2


def test_a_series_with_a_bad_file_stores_nothing(qa_client, media_root):
    device = F.make_device()
    bench = F.make_bench()
    files = [F.uploaded(*_harmonic(5.0, 5.0)), F.uploaded("A5_T7.csv", BAD_ROWS)]
    resp = qa_client.post(
        reverse("benchruns:series_new"),
        {"device": device.pk, "bench": bench.pk, "heading": "auto", "files": files},
        **XHR,
    )
    assert resp.status_code == 400
    assert any("A5_T7.csv" in m and "line 4" in m for m in resp.json()["errors"]["files"])
    assert DeterministicSeries.objects.count() == 0 and RawFile.objects.count() == 0
    assert media_files(media_root) == []
