"""Every upload parameter is checked at upload (issue 19, item 6): what was accepted (201)
and then failed in the worker — a constant log, 4 000-digit numbers, ``max_lag_s`` 1e308 or
−5, ``tested_at`` 9999-12-31 or 0001-01-01 — is a 400 naming the field and a code, and
nothing is stored. The limits come from the method, not from the code: the maximum lag at
most a fifth of the record (the Blackman–Tukey rule of ``analysis._engine``), the band below
the Nyquist frequency fs/2, a test date after 1980 and not ahead of the clock."""

from __future__ import annotations

import math

import pytest
from django.urls import reverse

from dynerr_web.core import roles
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.testing.benchruns.models import BenchRun
from tests.web import factories as F
from tests.web.conftest import media_files

pytestmark = pytest.mark.django_db

FS = 20.0  # the world's simulated run (tests.web.factories.simulated_run)


def _rows(n=2400, ref=None, dev=None):
    ref = ref or (lambda t: 2.0 * math.sin(2 * math.pi * t / 7.3))
    dev = dev or (lambda t: ref(t) + 0.02 * math.sin(9.0 * t))
    return [[k / FS, ref(k / FS), dev(k / FS)] for k in range(n)]


def _post(client, world, **extra):
    data = {
        "device": world["device"].serial,
        "bench": world["bench"].code,
        "program": world["program"].code,
        "method": "spectral",
        "log": F.uploaded("fresh.csv", F.csv_bytes(_rows())),
        **extra,
    }
    return client.post("/api/v1/bench-runs/", data, format="multipart")


@pytest.fixture
def unchanged(world, media_root):
    before = (BenchRun.objects.count(), RawFile.objects.count(), media_files(media_root))
    yield
    assert (BenchRun.objects.count(), RawFile.objects.count(), media_files(media_root)) == before


def _codes(body, field):
    return [e["code"] for e in body["errors"][field]]


def test_a_valid_upload_with_good_parameters_is_accepted(world, clients):
    # The control: the same log and in-range options are a 201 (so the 400s below are theirs).
    resp = _post(
        clients["qa_operator"],
        world,
        max_lag_s=12.0,
        band_lo_hz=0.05,
        band_hi_hz=2.0,
        tested_at="2026-01-15T10:00:00Z",
    )
    assert resp.status_code == 201, resp.content


@pytest.mark.parametrize(
    ("name", "rows", "code"),
    [
        ("constant log", _rows(ref=lambda t: 1.5, dev=lambda t: 1.5), "constant_signal"),
        ("constant reference", _rows(ref=lambda t: 0.0), "constant_signal"),
        ("frozen device", _rows(dev=lambda t: 3.25), "constant_signal"),
    ],
)
def test_a_record_that_does_not_vary_is_refused_with_the_reason(
    world, clients, unchanged, name, rows, code
):
    resp = _post(clients["qa_operator"], world, log=F.uploaded("c.csv", F.csv_bytes(rows)))
    assert resp.status_code == 400, resp.content
    body = resp.json()
    assert _codes(body, "log") == [code]
    assert "does not vary" in body["log"][0]


def test_4000_digit_numbers_in_the_log_are_refused_at_upload(world, clients, unchanged):
    big = "9" * 4000
    text = "time_s,reference_deg,device_deg\n" + "".join(
        f"{t},{big if k == 3 else r},{d}\n" for k, (t, r, d) in enumerate(_rows())
    )
    resp = _post(clients["qa_operator"], world, log=F.uploaded("big.csv", text))
    assert resp.status_code == 400
    assert _codes(resp.json(), "log") == ["not_a_number"]


@pytest.mark.parametrize(
    ("value", "code"),
    [
        ("1e308", "not_finite"),  # × fs overflows: round(inf) was the worker's OverflowError
        ("9" * 4000, None),  # DRF refuses the 4 000-digit string itself
        ("-5", "not_positive"),
        ("0", "not_positive"),
        ("60.5", "max_lag_too_long"),  # > 120 s / 5
    ],
)
def test_a_max_lag_the_record_cannot_take_is_refused_on_its_field(
    world, clients, unchanged, value, code
):
    resp = _post(clients["qa_operator"], world, max_lag_s=value)
    assert resp.status_code == 400, resp.content
    codes = _codes(resp.json(), "max_lag_s")
    assert codes and (code is None or codes == [code])


def test_the_longest_allowed_max_lag_is_a_fifth_of_the_record(world, clients):
    # Truth: 2400 samples at 20 Hz are 120 s; a fifth is 24 s (the engine's own limit).
    assert _post(clients["qa_operator"], world, max_lag_s="23.9").status_code == 201


@pytest.mark.parametrize(
    ("lo", "hi", "code"),
    [
        ("0.1", "10.5", "band_above_nyquist"),  # fs/2 = 10 Hz
        ("0.1", "1e308", "band_above_nyquist"),
        ("2.0", "1.0", "band_order"),
    ],
)
def test_band_edges_are_checked_against_each_other_and_nyquist(
    world, clients, unchanged, lo, hi, code
):
    resp = _post(clients["qa_operator"], world, band_lo_hz=lo, band_hi_hz=hi)
    assert resp.status_code == 400, resp.content
    assert _codes(resp.json(), "params") == [code]


@pytest.mark.parametrize(
    ("lo", "hi", "field"),
    [
        ("nan", "1", "band_lo_hz"),
        ("0.1", "NaN", "band_hi_hz"),
        ("0.1", "inf", "band_hi_hz"),
        ("-inf", "1", "band_lo_hz"),
    ],
)
def test_nan_and_infinite_band_edges_are_refused_on_their_field(
    world, clients, unchanged, lo, hi, field
):
    resp = _post(clients["qa_operator"], world, band_lo_hz=lo, band_hi_hz=hi)
    assert resp.status_code == 400, resp.content
    assert _codes(resp.json(), field) == ["invalid"]


@pytest.mark.parametrize(
    ("value", "code"),
    [("0001-01-01T00:00:00+14:00", "overflow"), ("1979-12-31T23:59:59Z", "tested_at_too_early")],
)
def test_a_test_date_at_the_edges_of_the_calendar_is_refused(
    world, clients, unchanged, value, code
):
    # +14:00 on 0001-01-01 is before datetime.min in UTC: refused, not an OverflowError.
    resp = _post(clients["qa_operator"], world, tested_at=value)
    assert resp.status_code == 400, resp.content
    assert _codes(resp.json(), "tested_at") == [code]


@pytest.mark.parametrize(
    ("value", "code"),
    [("9999-12-31T00:00:00Z", "tested_at_future"), ("0001-01-01T00:00:00Z", "tested_at_too_early")],
)
def test_an_impossible_test_date_is_refused(world, clients, unchanged, value, code):
    resp = _post(clients["qa_operator"], world, tested_at=value)
    assert resp.status_code == 400, resp.content
    assert _codes(resp.json(), "tested_at") == [code]


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        ({"tested_at": "9999-12-31T00:00"}, "tested_at"),
        ({"tested_at": "0001-01-01T00:00"}, "tested_at"),
        ({"max_lag_s": "1e308"}, "max_lag_s"),
        ({"max_lag_s": "-5"}, "max_lag_s"),
        ({"band_lo_hz": "nan", "band_hi_hz": "1"}, "band_lo_hz"),
        ({"band_lo_hz": "0.1", "band_hi_hz": "inf"}, "band_hi_hz"),
        ({"band_lo_hz": "9" * 4000, "band_hi_hz": "1"}, "band_lo_hz"),
    ],
)
def test_the_upload_form_names_the_field(world, client, media_root, extra, field):
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    before = (BenchRun.objects.count(), RawFile.objects.count(), media_files(media_root))
    resp = client.post(
        reverse("benchruns:run_new"),
        {
            "device": world["device"].pk,
            "bench": world["bench"].pk,
            "program": world["program"].pk,
            "estimator": "blackman-tukey",
            "heading": "auto",
            "log": F.uploaded("fresh.csv", F.csv_bytes(_rows())),
            **extra,
        },
    )
    assert resp.status_code == 200
    assert resp.context["form"].errors.get(field), resp.context["form"].errors
    assert (BenchRun.objects.count(), RawFile.objects.count(), media_files(media_root)) == before


def test_the_constant_log_is_refused_by_the_readers_in_russian_too(world, clients, unchanged):
    rows = _rows(ref=lambda t: 1.5, dev=lambda t: 1.5)
    resp = clients["qa_operator"].post(
        "/api/v1/bench-runs/",
        {
            "device": world["device"].serial,
            "bench": world["bench"].code,
            "program": world["program"].code,
            "method": "spectral",
            "log": F.uploaded("c.csv", F.csv_bytes(rows)),
        },
        format="multipart",
        HTTP_ACCEPT_LANGUAGE="ru",
    )
    assert resp.status_code == 400
    assert "не меняется" in resp.json()["log"][0]
