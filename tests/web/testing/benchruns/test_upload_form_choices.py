"""Refusals in the browser name what the upload form offers (issue 17 item 6).

A log whose columns are not recognised is refused with the columns it has and a pointer to the
form's column pickers ("Columns of the log"), which the operator fills to go through; a log
with a hole in time is refused pointing to the "Split at the gap" choice, which evaluates the
longest part between holes. The API keeps the parameter names (``time_col=``,
``on_gap='split'``) in its messages; the browser's never name them.
"""

from __future__ import annotations

import re

import pytest
from django.conf import settings
from django.urls import reverse

from dynerr_web.core import roles
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.testing.benchruns import services
from dynerr_web.testing.benchruns.models import BenchRun, Status
from dynerr_web.testing.benchruns.services.options import _clean_params
from tests.web import factories as F

pytestmark = pytest.mark.django_db

XHR = {"HTTP_X_REQUESTED_WITH": "XMLHttpRequest"}
#: What the reader's English text names and the browser has no control for.
API_OPTIONS = re.compile(r"time_col|reference_col|device_col|on_gap|--on-gap|fs=")
UNKNOWN_HEADER = "Zeit,Referenz,Geraet"  # a header the reader does not recognise


@pytest.fixture
def program():
    return F.make_program()


@pytest.fixture
def qa_client(client):
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    return client


def _csv_text(sim) -> str:
    return F.simulated_csv(sim).read().decode()


def _renamed(sim, name="renamed.csv"):
    """The simulated run's CSV with a header the reader does not recognise."""
    lines = _csv_text(sim).splitlines()
    assert lines[0] == "time_s,reference_deg,device_deg"
    return F.uploaded(name, "\n".join([UNKNOWN_HEADER, *lines[1:]]) + "\n")


def _with_hole(sim, name="hole.csv", start_s=150.0, length_s=2.0):
    """The simulated run's CSV without the rows of [start_s, start_s + length_s)."""
    lines = _csv_text(sim).splitlines()
    keep = [lines[0]] + [
        ln for ln in lines[1:] if not start_s <= float(ln.split(",")[0]) < start_s + length_s
    ]
    assert len(keep) < len(lines) - 30  # 2 s at 20 Hz gone
    return F.uploaded(name, "\n".join(keep) + "\n")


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


PICKS = {"time_col": "Zeit", "reference_col": "Referenz", "device_col": "Geraet"}


# ---- column pickers --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("lang", "control"), [("en", "Columns of the log"), ("ru", "Столбцы журнала")]
)
def test_the_preview_refuses_unknown_columns_naming_the_pickers_and_listing_them(
    qa_client, program, media_root, lang, control
):
    qa_client.cookies[settings.LANGUAGE_COOKIE_NAME] = lang
    sim = F.simulated_run(program=program)
    resp = qa_client.post(
        reverse("benchruns:run_preview"), {"file": _renamed(sim), "role": "log"}, **XHR
    )
    assert resp.status_code == 400
    body = resp.json()
    assert body["code"] == "no_time_column"
    assert body["columns"] == ["Zeit", "Referenz", "Geraet"]  # what the pickers are filled with
    assert control in body["error"] and "«Zeit»" in body["error"]
    assert not API_OPTIONS.search(body["error"]), body["error"]
    if lang == "ru":
        assert "no time column" not in body["error"]


def test_the_preview_reads_the_log_with_the_columns_picked(qa_client, program, media_root):
    sim = F.simulated_run(program=program)
    resp = qa_client.post(
        reverse("benchruns:run_preview"), {"file": _renamed(sim), "role": "log", **PICKS}, **XHR
    )
    assert resp.status_code == 200, resp.content
    cols = resp.json()["preview"]["columns"]
    assert [(c["name"], c["role"]) for c in cols] == [
        ("Zeit", "time"),
        ("Referenz", "reference"),
        ("Geraet", "device"),
    ]
    assert RawFile.objects.count() == 0


def test_the_upload_page_shows_the_pickers_and_the_split_choice(qa_client):
    html = qa_client.get(reverse("benchruns:run_new")).content.decode()
    for name in ("time_col", "reference_col", "device_col"):
        assert re.search(rf'<select name="{name}"[^>]*data-column-picker', html), name
    assert 'name="split_at_gap"' in html and "Split at the gap" in html
    assert "Columns of the log" in html
    qa_client.cookies[settings.LANGUAGE_COOKIE_NAME] = "ru"
    ru = qa_client.get(reverse("benchruns:run_new")).content.decode()
    assert "Столбцы журнала" in ru and "Разделить по разрыву" in ru


def test_without_script_a_refusal_fills_the_pickers_and_the_picked_columns_go_through(
    qa_client, program, media_root, django_capture_on_commit_callbacks
):
    device = F.make_device()
    sim = F.simulated_run(program=program)
    resp = qa_client.post(reverse("benchruns:run_new"), _form(program, device, _renamed(sim)))
    assert resp.status_code == 200  # the form again
    html = resp.content.decode()
    assert "Columns of the log" in html and not API_OPTIONS.search(
        re.sub(r'name="\w+_col"|id="(field-)?\w+_col"|for="id_\w+_col"', "", html)
    )
    for name in ("time_col", "reference_col", "device_col"):
        select = re.search(rf'<select name="{name}".*?</select>', html, re.S).group(0)
        assert '<option value="Zeit">' in select and '<option value="Geraet">' in select
    assert BenchRun.objects.count() == 0 and RawFile.objects.count() == 0

    with django_capture_on_commit_callbacks(execute=True):
        resp = qa_client.post(
            reverse("benchruns:run_new"), _form(program, device, _renamed(sim), **PICKS)
        )
    assert resp.status_code == 302
    run = BenchRun.objects.get()
    assert {k: run.params[k] for k in PICKS} == PICKS
    run.refresh_from_db()
    assert run.status == Status.DONE, run.error
    # truth: the simulator's analytic σ of ε = y − x lies in the estimate's 95 % interval
    r = run.result
    assert r.sigma_ci_low_deg <= sim.sigma_analytic <= r.sigma_ci_high_deg


def test_the_pair_check_reads_with_the_picks(qa_client, program):
    device = F.make_device()
    sim = F.simulated_run(program=program)
    resp = qa_client.post(
        reverse("benchruns:run_check"), _form(program, device, _renamed(sim)), **XHR
    )
    body = resp.json()
    assert body["ok"] is False
    (refusal,) = body["refusals"]
    assert refusal["refusal"] == "no_time_column"
    assert refusal["columns"] == ["Zeit", "Referenz", "Geraet"]
    assert "Columns of the log" in refusal["text"] and not API_OPTIONS.search(refusal["text"])
    resp = qa_client.post(
        reverse("benchruns:run_check"), _form(program, device, _renamed(sim), **PICKS), **XHR
    )
    assert resp.json()["ok"] is True, resp.json()


def test_a_log_without_a_recognised_reference_points_to_the_pickers(qa_client, program):
    device = F.make_device()
    sim = F.simulated_run(program=program)
    lines = _csv_text(sim).splitlines()
    log = F.uploaded("r.csv", "\n".join(["t,Stellung,y", *lines[1:]]) + "\n")
    resp = qa_client.post(reverse("benchruns:run_check"), _form(program, device, log), **XHR)
    (refusal,) = resp.json()["refusals"]
    assert refusal["refusal"] == "missing_channels"
    assert refusal["columns"] == ["t", "Stellung", "y"]
    assert "Columns of the log" in refusal["text"] and not API_OPTIONS.search(refusal["text"])
    log = F.uploaded("r.csv", "\n".join(["t,Stellung,y", *lines[1:]]) + "\n")
    resp = qa_client.post(
        reverse("benchruns:run_check"),
        _form(program, device, log, reference_col="Stellung"),
        **XHR,
    )
    assert resp.json()["ok"] is True, resp.json()


def test_a_picked_column_the_file_lacks_is_refused_with_the_columns_it_has(qa_client, program):
    device = F.make_device()
    sim = F.simulated_run(program=program)
    resp = qa_client.post(
        reverse("benchruns:run_new"),
        _form(program, device, _renamed(sim), **{**PICKS, "device_col": "Gerät"}),
        **XHR,
    )
    assert resp.status_code == 400
    (msg,) = resp.json()["errors"]["log"]
    assert "«Gerät»" in msg and "«Geraet»" in msg and "Columns of the log" in msg
    assert BenchRun.objects.count() == 0


def test_the_picks_name_the_first_log_only_the_bench_log_is_read_by_its_names(qa_client, program):
    device = F.make_device()
    sim = F.simulated_run(program=program)
    lines = _csv_text(sim).splitlines()
    rows = [ln.split(",") for ln in lines[1:]]
    dev = F.uploaded("dev.csv", "Zeit,Geraet\n" + "".join(f"{r[0]},{r[2]}\n" for r in rows))
    bench = F.uploaded(
        "bench.csv", "time_s,reference_deg\n" + "".join(f"{r[0]},{r[1]}\n" for r in rows)
    )
    resp = qa_client.post(
        reverse("benchruns:run_check"),
        _form(program, device, dev, bench_log=bench, time_col="Zeit", device_col="Geraet"),
        **XHR,
    )
    assert resp.json()["ok"] is True, resp.json()


# ---- split at the gap ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("lang", "control"), [("en", "Split at the gap"), ("ru", "Разделить по разрыву")]
)
def test_a_hole_is_refused_naming_the_split_choice(qa_client, program, lang, control):
    qa_client.cookies[settings.LANGUAGE_COOKIE_NAME] = lang
    device = F.make_device()
    sim = F.simulated_run(program=program)
    resp = qa_client.post(
        reverse("benchruns:run_check"), _form(program, device, _with_hole(sim)), **XHR
    )
    (refusal,) = resp.json()["refusals"]
    assert refusal["refusal"] == "hole"
    assert control in refusal["text"], refusal["text"]
    assert not API_OPTIONS.search(refusal["text"]), refusal["text"]
    resp = qa_client.post(
        reverse("benchruns:run_new"), _form(program, device, _with_hole(sim)), **XHR
    )
    (msg,) = resp.json()["errors"]["log"]
    assert control in msg and not API_OPTIONS.search(msg)


def test_split_at_the_gap_evaluates_the_longest_part(
    qa_client, program, django_capture_on_commit_callbacks
):
    device = F.make_device()
    sim = F.simulated_run(program=program)
    resp = qa_client.post(
        reverse("benchruns:run_check"),
        _form(program, device, _with_hole(sim), split_at_gap="on"),
        **XHR,
    )
    body = resp.json()
    assert body["ok"] is True, body
    # the longest part: from the hole's end (152 s) to the end (≈300 s)
    assert 140 < body["duration_s"] < 150
    with django_capture_on_commit_callbacks(execute=True):
        resp = qa_client.post(
            reverse("benchruns:run_new"),
            _form(program, device, _with_hole(sim), split_at_gap="on"),
            **XHR,
        )
    assert resp.status_code == 201, resp.content
    run = BenchRun.objects.get()
    assert run.params["on_gap"] == "split" and run.status == Status.DONE, run.error
    codes = [f["code"] for f in run.result.summary.get("finding_details", [])]
    assert "gap_split" in codes
    r = run.result
    assert r.sigma_ci_low_deg <= sim.sigma_analytic <= r.sigma_ci_high_deg


# ---- the API keeps its parameter names -------------------------------------------------------


def test_the_service_for_the_api_names_the_parameters(program):
    device = F.make_device()
    sim = F.simulated_run(program=program)
    out = services.bench_run_check(
        device=device, bench=program.bench, log=_renamed(sim), program=program
    )
    assert "time_col=" in out["refusals"][0]["text"]
    out = services.bench_run_check(
        device=device, bench=program.bench, log=_with_hole(sim), program=program
    )
    assert "on_gap='split'" in out["refusals"][0]["text"]
    out = services.bench_run_check(
        device=device,
        bench=program.bench,
        log=_with_hole(sim),
        program=program,
        params={"on_gap": "split"},
    )
    assert out["ok"] is True


def test_the_service_refuses_an_unknown_on_gap():
    from django.core.exceptions import ValidationError

    with pytest.raises(ValidationError) as info:
        _clean_params({"on_gap": "ignore"})
    assert info.value.error_dict["params"][0].code == "unknown_on_gap"
