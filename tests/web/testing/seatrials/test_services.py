"""Sea-trial references: the real NBP1406 gyrocompass against the ship's Seapath 330."""

from __future__ import annotations

import datetime as dt
import re
from pathlib import Path

import numpy as np
import pytest
from django.core.exceptions import ValidationError
from scipy import signal

from dynerr_web.rawfiles.models import RawFile
from dynerr_web.testing.benchruns.models import Status
from dynerr_web.testing.seatrials import services
from dynerr_web.testing.seatrials.models import SeaTrialReference
from dynerr_web.testing.seatrials.selectors import sea_trial_for
from tests.web import factories as F
from tests.web.conftest import media_files

pytestmark = pytest.mark.django_db

GYRO = "openrvdas-nbp1406/NBP1406_gyr1-2014-08-01.log"
SEAPATH = "openrvdas-nbp1406/NBP1406_s330-2014-08-01.log"
_HDT = re.compile(r"^(\S+)\s+\$..HDT,([\d.]+),T")


def _hdt(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Logger time (s) and heading (deg) of every HDT line, parsed here with a regex only."""
    t, h = [], []
    for line in path.read_text().splitlines():
        m = _HDT.match(line)
        if m:
            t.append(dt.datetime.fromisoformat(m.group(1).replace("Z", "+00:00")).timestamp())
            h.append(float(m.group(2)))
    return np.array(t), np.array(h)


def _independent_error(real: Path) -> tuple[float, float]:
    """Gyro minus Seapath heading on the Seapath's clock (linear interpolation), mean and std."""
    tg, hg = _hdt(real / GYRO)
    ts, hs = _hdt(real / SEAPATH)
    keep = (ts >= tg[0]) & (ts <= tg[-1])
    ts, hs = ts[keep], hs[keep]
    gyro_on_s = np.interp(ts, tg, np.unwrap(hg, period=360.0))
    e = (gyro_on_s - np.unwrap(hs, period=360.0) + 180.0) % 360.0 - 180.0
    return float(e.mean()), float(e.std())


def _upload(real: Path, rel: str):
    path = real / rel
    return F.uploaded(path.name, path.read_bytes())


@pytest.fixture
def gyro_model():
    return F.make_device_model(kind="gyrocompass", name="Gyro G1")


def test_the_real_gyrocompass_trial_matches_an_independent_computation(
    real_data, gyro_model, django_capture_on_commit_callbacks
):
    with django_capture_on_commit_callbacks(execute=True):
        ref = services.sea_trial_create(
            name="NBP1406 gyro vs Seapath",
            device_model=gyro_model,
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
    mean, std = _independent_error(real_data)
    # Reference: our own regex parse and interpolation above; SOURCE.md publishes
    # mean +0.006°, std 0.30° over 624 s for the same pair.
    assert std == pytest.approx(0.30, abs=0.02) and mean == pytest.approx(0.006, abs=0.01)
    assert ref.mean_deg == pytest.approx(mean, abs=0.01)
    assert ref.summary["sigma_time_deg"] == pytest.approx(std, rel=0.05)
    assert ref.sigma_deg == pytest.approx(std, rel=0.10)
    assert set(ref.curves) >= {"psd", "series", "corr"}
    assert ref.raw_files.count() == 2


def test_a_profile_derived_from_the_trial_is_linked_to_it(
    real_data, gyro_model, django_capture_on_commit_callbacks
):
    with django_capture_on_commit_callbacks(execute=True):
        ref = services.sea_trial_create(
            name="NBP1406",
            device_model=gyro_model,
            vessel="RVIB N.B. Palmer",
            axis="yaw",
            reference_instrument="Seapath 330",
            trial_date=dt.date(2014, 8, 1),
            reference_log=_upload(real_data, SEAPATH),
            device_log=_upload(real_data, GYRO),
            user=None,
        )
    profile = services.sea_trial_derive_profile(
        reference=ref, name="Palmer yaw", family="palmer-yaw", user=None
    )
    ref.refresh_from_db()
    assert ref.derived_profile_id == profile.pk and profile.axis == "yaw"
    assert profile.params["sea_trial_id"] == ref.pk
    # Reference: the variance of the Seapath heading (our own parse, course line removed) in the
    # profile's band, from a plain periodogram (Parseval); Welch's smoothing and leakage at the
    # low band edge, where the course wander is strong, allow 25 %.
    ts, hs = _hdt(real_data / SEAPATH)
    f, p = signal.periodogram(
        np.unwrap(hs, period=360.0), fs=1.0 / np.median(np.diff(ts)), detrend="linear"
    )
    band = (f >= profile.band_lo_hz) & (f <= profile.band_hi_hz)
    assert profile.sigma_deg**2 == pytest.approx(np.sum(p[band]) * (f[1] - f[0]), rel=0.25)
    assert sea_trial_for(device_model=gyro_model, profile=profile).pk == ref.pk


def test_a_bad_nmea_log_is_refused_and_nothing_is_stored(real_data, gyro_model, media_root):
    lines = (real_data / GYRO).read_text().splitlines()[:200]
    # Break every checksum: far above the 1 % bad-checksum limit of the reader.
    broken = "\n".join(ln[:-2] + "00" for ln in lines) + "\n"
    with pytest.raises(ValidationError) as exc:
        services.sea_trial_create(
            name="bad",
            device_model=gyro_model,
            vessel="v",
            axis="yaw",
            reference_instrument="r",
            trial_date=dt.date(2014, 8, 1),
            reference_log=_upload(real_data, SEAPATH),
            device_log=F.uploaded("gyro_broken.log", broken),
            user=None,
        )
    assert "gyro_broken.log" in str(exc.value)
    assert "device_log" in exc.value.message_dict
    assert SeaTrialReference.objects.count() == 0 and RawFile.objects.count() == 0
    assert media_files(media_root) == []


def test_a_device_of_another_model_is_refused(gyro_model):
    other = F.make_device()
    with pytest.raises(ValidationError, match="is not a"):
        services.sea_trial_create(
            name="x",
            device_model=gyro_model,
            device=other,
            vessel="v",
            axis="yaw",
            reference_instrument="r",
            trial_date=dt.date(2014, 8, 1),
            reference_log=F.uploaded("a.log", "x"),
            device_log=F.uploaded("b.log", "y"),
            user=None,
        )
