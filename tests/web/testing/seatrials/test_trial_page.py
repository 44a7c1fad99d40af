"""Issue 11 item 11: the sea-trial page of the real Palmer pair shows the latency, a method
card, no zero-width band and no empty "Profile" heading when no profile was chosen."""

from __future__ import annotations

import datetime as dt
import re

import pytest
from django.urls import reverse

from dynerr_web.core import roles
from dynerr_web.testing.benchruns.models import Status
from dynerr_web.testing.seatrials import services
from tests.web import factories as F

from .test_services import GYRO, SEAPATH, _upload

pytestmark = pytest.mark.django_db


@pytest.fixture
def palmer_trial(real_data, django_capture_on_commit_callbacks):
    model = F.make_device_model(kind="gyrocompass", name="Gyro G1")
    with django_capture_on_commit_callbacks(execute=True):
        ref = services.sea_trial_create(
            name="NBP1406 gyro vs Seapath",
            device_model=model,
            vessel="RVIB N.B. Palmer",
            axis="yaw",
            reference_instrument="Kongsberg Seapath 330",
            trial_date=dt.date(2014, 8, 1),
            reference_log=_upload(real_data, SEAPATH),
            device_log=_upload(real_data, GYRO),
            user=F.make_user(),
        )
    ref.refresh_from_db()
    assert ref.status == Status.DONE, ref.error
    return ref


def test_the_page_shows_the_latency_the_cli_reports(client, palmer_trial):
    client.force_login(F.make_user(role=roles.AUDITOR))
    page = client.get(reverse("references:trial_detail", args=[palmer_trial.pk])).content.decode()
    m = re.search(r'data-latency="([\d.eE+-]+)"', page)
    assert m is not None
    # truth: the CLI run of the same pair reports a latency of 1.06 s; SOURCE.md's
    # heading-rate cross-correlation gives about +1.1 s
    assert float(m.group(1)) == pytest.approx(1.06, abs=0.05)
    assert "not compensated (part of σ)" in page


def test_the_method_card_names_estimator_resolution_and_nu(client, palmer_trial):
    client.force_login(F.make_user(role=roles.AUDITOR))
    page = client.get(reverse("references:trial_detail", args=[palmer_trial.pk])).content.decode()
    s = palmer_trial.summary
    assert "data-method-card" in page
    assert f'data-estimator="{s["method"]}"' in page
    # truth: the stored analysis summary; its resolution is the Parzen lag window's
    # bandwidth 1.86/M = 1.86/62 s ≈ 0.030 Hz (Jenkins & Watts, Parzen window)
    assert f'data-resolution="{s["resolution_hz"]}"' in page
    assert s["resolution_hz"] == pytest.approx(1.86 / s["max_lag_s"], rel=0.05)
    assert f'data-dof="{s["dof_sigma"]}"' in page and "from the error's correlation" in page


def test_no_band_of_zero_width_and_the_drift_band_reads_below(client, palmer_trial):
    summary = dict(palmer_trial.summary)
    bands = dict(summary["bands"])
    bands["drift"] = {**bands["drift"], "f1_hz": 0.0, "f2_hz": 0.0}
    summary["bands"] = bands
    palmer_trial.summary = summary
    palmer_trial.save(update_fields=["summary"])
    client.force_login(F.make_user(role=roles.AUDITOR))
    page = client.get(reverse("references:trial_detail", args=[palmer_trial.pk])).content.decode()
    assert 'data-band="drift"' not in page and 'data-band="motion"' in page
    assert "0.00 – 0.00" not in page and "0 – 0<" not in page


def test_no_empty_profile_heading_when_no_profile_was_chosen(client, palmer_trial):
    client.force_login(F.make_user(role=roles.AUDITOR))
    page = client.get(reverse("references:trial_detail", args=[palmer_trial.pk])).content.decode()
    assert "data-profile-heading" not in page
    assert "data-no-profile" in page
    assert "estimated from the reference (no profile was chosen)" in page
