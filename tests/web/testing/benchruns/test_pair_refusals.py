"""A hole in time, a heading across north and a slow device log, refused at upload with the
file, the line and what was expected, on the form field of the file at fault."""

from __future__ import annotations

import math

import pytest
from django.core.exceptions import ValidationError

from dynerr_web.rawfiles.models import RawFile
from dynerr_web.testing.benchruns import services
from dynerr_web.testing.benchruns.models import BenchRun
from tests.web import factories as F
from tests.web.conftest import media_files

pytestmark = pytest.mark.django_db


def _motion(t):
    return 2.0 * math.sin(2 * math.pi * t / 7.3) + 1.0 * math.sin(2 * math.pi * t / 3.1)


def _log(times, header, offset=0.0):
    return F.csv_bytes([[t, _motion(t) + offset] for t in times], header=header)


@pytest.fixture
def program():
    return F.make_program()


def _create(program, device_log, bench_log, device=None):
    return services.bench_run_create(
        device=device or F.make_device(),
        bench=program.bench,
        operator=F.make_user(),
        program=program,
        log=F.uploaded("device.csv", device_log),
        bench_log=F.uploaded("bench.csv", bench_log),
    )


def _times(fs, duration, hole=None):
    out = [k / fs for k in range(int(duration * fs))]
    if hole:
        out = [t for t in out if not hole[0] <= t < hole[1]]
    return out


@pytest.mark.parametrize("holed", ["log", "bench_log"])
def test_a_60_s_hole_is_refused_on_the_field_of_its_file(program, media_root, holed):
    full, holey = _times(20.0, 300.0), _times(20.0, 300.0, hole=(100.0, 160.0))
    dev = _log(holey if holed == "log" else full, "time_s,device_deg", 0.1)
    bench = _log(holey if holed == "bench_log" else full, "time_s,reference_deg")
    with pytest.raises(ValidationError) as exc:
        _create(program, dev, bench)
    errors = exc.value.message_dict
    name = "device.csv" if holed == "log" else "bench.csv"
    # the step 99.95 s → 160 s; the first sample after it is the 2001st (named by its
    # line once the readers give Channel.lines)
    assert list(errors) == [holed]
    message = errors[holed][0]
    assert message.startswith(name) and "a hole in time: 60.05 s" in message
    assert "line " in message or "sample 2001 (1-based) at t = 160 s" in message
    assert "max_gap_s" in message
    assert BenchRun.objects.count() == 0 and RawFile.objects.count() == 0
    assert media_files(media_root) == []


def test_a_slow_device_log_is_named_as_the_clock(program, media_root):
    # device at 1 Hz against a 20 Hz bench: the pair lives at the device's instants, so the
    # device log is the one that cannot show the motion band
    dev = _log(_times(1.0, 300.0), "time_s,device_deg", 0.1)
    bench = _log(_times(20.0, 300.0), "time_s,reference_deg")
    with pytest.raises(ValidationError) as exc:
        _create(program, dev, bench)
    errors = exc.value.message_dict
    assert list(errors) == ["log"] and errors["log"][0].startswith("device.csv: sampled at 1 Hz")
    assert media_files(media_root) == []


def test_the_upload_page_answers_400_with_the_hole_on_the_log_field(client, program, media_root):
    from django.urls import reverse

    from dynerr_web.core import roles

    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    dev = _log(_times(20.0, 300.0, hole=(100.0, 160.0)), "time_s,device_deg", 0.1)
    bench = _log(_times(20.0, 300.0), "time_s,reference_deg")
    data = {
        "device": F.make_device().pk,
        "bench": program.bench.pk,
        "program": program.pk,
        "estimator": "blackman-tukey",
        "heading": "auto",
        "log": F.uploaded("device.csv", dev),
        "bench_log": F.uploaded("bench.csv", bench),
    }
    resp = client.post(reverse("benchruns:run_new"), data, HTTP_X_REQUESTED_WITH="XMLHttpRequest")
    assert resp.status_code == 400
    errors = resp.json()["errors"]
    assert any("a hole in time" in m and "device.csv" in m for m in errors["log"])
    assert BenchRun.objects.count() == 0 and media_files(media_root) == []
