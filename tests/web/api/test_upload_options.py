"""One check of the analysis options (``analysis.options.AnalysisOptions``) for the command line,
the API, the upload form, the preview check, the sea trials and the worker: the same bad
option is the same refusal everywhere (its code, and in the API its field and words), and what
a run stores is what its result's params start with."""

from __future__ import annotations

import datetime as dt
import math

import pytest
from django.core.exceptions import ValidationError
from django.urls import reverse

from analysis import cli
from analysis.errors import OptionError
from dynerr_web.core import roles
from dynerr_web.testing.benchruns import services
from dynerr_web.testing.benchruns.models import AnalysisResult, BenchRun, Status
from dynerr_web.testing.benchruns.services import option_text
from dynerr_web.testing.benchruns.services.options import option_field
from dynerr_web.testing.seatrials.services import sea_trial_create
from tests.web import factories as F

pytestmark = pytest.mark.django_db

FS = 20.0


def _rows(n=2400):  # 120 s at 20 Hz, as test_upload_parameters' log
    ref = [2.0 * math.sin(2 * math.pi * (k / FS) / 7.3) for k in range(n)]
    return [[k / FS, r, r + 0.02 * math.sin(9.0 * k / FS)] for k, r in enumerate(ref)]


LOG = F.csv_bytes(_rows())


def _post(client, world, **extra):
    data = {
        "device": world["device"].serial,
        "bench": world["bench"].code,
        "program": world["program"].code,
        "method": "spectral",
        "log": F.uploaded("fresh.csv", LOG),
        **extra,
    }
    return client.post("/api/v1/bench-runs/", data, format="multipart")


def _cli_refusal(tmp_path, flags) -> OptionError:
    """The command line's own refusal of `flags` on the same log (its dispatch, as main's)."""
    log = tmp_path / "fresh.csv"
    log.write_bytes(LOG)
    args = cli.build_parser().parse_args(["evaluate", str(log), *flags])
    with pytest.raises(OptionError) as info:
        args.func(args)
    return info.value


@pytest.mark.parametrize(
    ("flags", "fields"),
    [
        (["--max-lag", "-5"], {"max_lag_s": "-5"}),
        (["--max-lag", "0"], {"max_lag_s": "0"}),
        (["--band", "2", "1"], {"band_lo_hz": "2", "band_hi_hz": "1"}),
        (["--method", "welch", "--max-lag", "10"], {"estimator": "welch", "max_lag_s": "10"}),
        # with the record: 120 s, so at most 24 s of lag; fs/2 = 10 Hz
        (["--max-lag", "60.5"], {"max_lag_s": "60.5"}),
        (["--max-lag", "1e308"], {"max_lag_s": "1e308"}),
        (["--band", "0.1", "10.5"], {"band_lo_hz": "0.1", "band_hi_hz": "10.5"}),
    ],
)
def test_the_command_line_and_the_api_refuse_the_same_option_alike(
    world, clients, tmp_path, capsys, flags, fields
):
    err = _cli_refusal(tmp_path, flags)
    assert cli.main(["evaluate", str(tmp_path / "fresh.csv"), *flags]) == 2
    assert capsys.readouterr().err == f"error: {err}\n"
    before = BenchRun.objects.count()
    resp = _post(clients["qa_operator"], world, **fields)
    assert resp.status_code == 400, resp.content
    body = resp.json()
    field = option_field(err)
    assert body["errors"][field] == [{"message": option_text(err), "code": err.code}]
    assert BenchRun.objects.count() == before


def test_the_upload_form_refuses_the_estimators_other_option_on_its_field(world, client):
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    data = {
        "device": world["device"].pk,
        "bench": world["bench"].pk,
        "program": world["program"].pk,
        "estimator": "welch",
        "heading": "auto",
        "max_lag_s": "10",
        "log": F.uploaded("fresh.csv", LOG),
    }
    resp = client.post(reverse("benchruns:run_new"), data)
    assert resp.status_code == 200  # the form again, nothing stored
    form = resp.context["form"]
    assert [e.code for e in form.errors.as_data()["max_lag_s"]] == ["option_conflict"]
    assert form.errors["max_lag_s"] == [
        "The maximum lag applies to the blackman-tukey estimator only."
    ]
    data["band_lo_hz"], data["band_hi_hz"], data["estimator"] = "2", "1", "blackman-tukey"
    data["log"] = F.uploaded("fresh.csv", LOG)
    form = client.post(reverse("benchruns:run_new"), data).context["form"]
    assert form.errors["band_hi_hz"] == ["The band must end above where it starts."]  # as before
    assert "max_lag_s" not in form.errors


def test_the_preview_check_lists_a_refused_option_without_reading_the_log(world):
    out = services.bench_run_check(
        device=world["device"],
        bench=world["bench"],
        log=F.uploaded("not-a-log.csv", b"\x00\x01binary"),
        program=world["program"],
        params={"estimator": "welch", "nperseg": 4},
    )
    assert out["ok"] is False
    assert out["refusals"] == [
        {"code": "not_positive", "field": "params", "text": "The segment length must be positive."}
    ]


def test_the_preview_check_refuses_what_the_record_cannot_take(world):
    out = services.bench_run_check(
        device=world["device"],
        bench=world["bench"],
        log=F.uploaded("fresh.csv", LOG),
        program=world["program"],
        params={"max_lag_s": 60.5},
    )
    assert [(r["code"], r["field"]) for r in out["refusals"]] == [("max_lag_too_long", "max_lag_s")]


def test_a_sea_trial_states_its_options_and_refuses_an_estimator_as_before(world):
    kw = {
        "name": "t",
        "device_model": world["model"],
        "vessel": "v",
        "axis": "roll",
        "reference_instrument": "INS",
        "trial_date": dt.date(2025, 5, 1),
        "reference_log": F.uploaded("ref.csv", LOG),
        "device_log": F.uploaded("dev.csv", LOG),
        "user": F.make_user(role=roles.QA_OPERATOR),
    }
    with pytest.raises(ValidationError) as info:
        sea_trial_create(**kw, estimator="periodogram")
    assert info.value.message_dict == {"estimator": ["Choose one of blackman-tukey, welch."]}
    assert info.value.error_dict["estimator"][0].code == "unknown_estimator"


def test_the_worker_reads_the_stored_options_and_its_result_starts_with_them(
    world, clients, django_capture_on_commit_callbacks
):
    with django_capture_on_commit_callbacks(execute=True):
        resp = _post(
            clients["qa_operator"],
            world,
            estimator="welch",
            band_lo_hz="0.05",
            band_hi_hz="2",
            compensate_latency="true",
        )
    assert resp.status_code == 201, resp.content
    run = BenchRun.objects.get(pk=resp.json()["id"])
    assert run.params == {"estimator": "welch", "band": [0.05, 2.0], "compensate_latency": True}
    run.refresh_from_db()
    assert run.status == Status.DONE, run.error
    result = AnalysisResult.objects.get(run=run)
    assert {k: result.params[k] for k in run.params} == run.params
    assert result.params["method"] == "welch" and result.params["max_lag_s"] is None


def test_a_stored_option_the_method_refuses_fails_the_run_with_the_reason(world):
    run, _sim = F.make_run(program=world["program"], device=world["device"])  # queued
    BenchRun.objects.filter(pk=run.pk).update(params={"nperseg": 256})  # Welch's option on BT
    services.bench_run_analyse(run_id=run.pk)
    run.refresh_from_db()
    assert run.status == Status.FAILED
    assert "nperseg applies to the welch estimator, not to blackman-tukey" in run.error
    assert not AnalysisResult.objects.filter(run=run).exists()
