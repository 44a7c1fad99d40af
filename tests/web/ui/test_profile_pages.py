"""Sea-state profile and bench program pages: create three ways, version instead of edit when
in use, generate a program within a bench's limits, download its time table."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
from django.urls import reverse

from dynerr_web.core import roles
from dynerr_web.lab.seastates.models import BenchProgram, SeaStateProfile
from tests.web import factories as F

pytestmark = pytest.mark.django_db


@pytest.fixture
def lead(client):
    client.force_login(F.make_user(role=roles.QA_LEAD))
    return client


def _area_sigma(profile: SeaStateProfile) -> float:
    """σ = √∫G df over the band, by numpy's trapezoid on the stored grid (formula 1)."""
    f = np.asarray(profile.spectrum["f"])
    g = np.asarray(profile.spectrum["G"])
    inside = (f >= profile.band_lo_hz) & (f <= profile.band_hi_hz)
    return math.sqrt(np.trapezoid(g[inside], f[inside]))


def test_a_parametric_profile_is_created_from_the_form(lead):
    resp = lead.post(
        reverse("seastates:profile_new_parametric"),
        {
            "name": "JONSWAP 1.25 m",
            "family": "jonswap-test",
            "axis": "roll",
            "vessel": "100 t vessel",
            "displacement_t": "100",
            "model": "jonswap",
            "hs_m": "1.25",
            "tp_s": "5.5",
            "gamma": "3.3",
            "roll_period_s": "5.0",
            "damping": "0.12",
            "slope_coefficient": "0.5",
            "band_lo_hz": "0.05",
            "band_hi_hz": "0.6",
        },
    )
    profile = SeaStateProfile.objects.get(family="jonswap-test")
    assert resp.status_code == 302
    assert resp["Location"] == reverse("seastates:profile_detail", args=[profile.pk])
    assert profile.source == SeaStateProfile.Source.PARAMETRIC
    # Truth: the area under the stored curve (the paper's vessel: σ about 4.1°, profiles.py).
    assert profile.sigma_deg == pytest.approx(_area_sigma(profile), rel=1e-3)
    html = lead.get(resp["Location"]).content.decode()
    assert 'data-plot="profile"' in html and '<script id="spectrum"' in html


def test_a_table_profile_of_a_flat_spectrum_has_the_analytic_sigma(lead):
    # G = 2 deg²/Hz on [0.1, 0.5] Hz: σ² = 2 · 0.4 = 0.8 deg².
    table = "f_hz,G_deg2_per_hz\n" + "".join(f"{f:.3f},2.0\n" for f in np.linspace(0.1, 0.5, 41))
    resp = lead.post(
        reverse("seastates:profile_new_table"),
        {"name": "flat", "axis": "pitch", "uploaded": F.uploaded("flat.csv", table)},
    )
    assert resp.status_code == 302, resp.content
    profile = SeaStateProfile.objects.get(name="flat")
    assert profile.sigma_deg == pytest.approx(math.sqrt(0.8), rel=1e-9)


def test_a_bad_table_is_refused_with_its_line_and_nothing_is_created(lead):
    table = "f_hz,G_deg2_per_hz\n0.1,1.0\n0.2,oops\n"
    resp = lead.post(
        reverse("seastates:profile_new_table"),
        {"name": "bad", "axis": "roll", "uploaded": F.uploaded("bad.csv", table)},
    )
    assert resp.status_code == 200
    assert "bad.csv, line 3" in resp.content.decode()
    assert not SeaStateProfile.objects.filter(name="bad").exists()


def test_a_record_profile_from_a_sea_trial_shows_raw_and_smoothed_curves(world, lead):
    resp = lead.post(
        reverse("seastates:profile_new_record"),
        {"name": "from the trial", "axis": "roll", "sea_trial": world.trial.pk, "smoothing": "log"},
    )
    assert resp.status_code == 302, resp.content
    profile = SeaStateProfile.objects.get(name="from the trial")
    assert profile.source == SeaStateProfile.Source.SEA_TRIAL
    meta = profile.spectrum["meta"]
    # The smoothing keeps the raw estimate's variance (renormalised area).
    raw_area = np.trapezoid(meta["raw_G"], profile.spectrum["f"])
    assert profile.sigma_deg**2 == pytest.approx(raw_area, rel=1e-6)
    html = lead.get(resp["Location"]).content.decode()
    assert "raw_G" in html  # both curves are embedded for the chart


def test_an_unused_profile_can_be_edited_but_one_in_use_gets_a_new_version(world, lead):
    unused = F.make_profile()
    html = lead.get(reverse("seastates:profile_detail", args=[unused.pk])).content.decode()
    assert reverse("seastates:profile_edit", args=[unused.pk]) in html
    html = lead.get(reverse("seastates:profile_detail", args=[world.profile.pk])).content.decode()
    assert reverse("seastates:profile_edit", args=[world.profile.pk]) not in html
    assert reverse("seastates:profile_new_version", args=[world.profile.pk]) in html
    resp = lead.post(
        reverse("seastates:profile_new_version", args=[world.profile.pk]),
        {
            "name": world.profile.name,
            "vessel": world.profile.vessel,
            "displacement_t": world.profile.displacement_t,
            "band_lo_hz": "0.06",
            "band_hi_hz": "0.55",
            "hs_m": "1.5",
            "tp_s": "5.5",
            "gamma": "3.3",
            "roll_period_s": "5.0",
            "damping": "0.12",
            "slope_coefficient": "0.5",
        },
    )
    assert resp.status_code == 302, resp.content
    v2 = SeaStateProfile.objects.get(family=world.profile.family, version=2)
    assert v2.supersedes_id == world.profile.pk
    assert (v2.band_lo_hz, v2.band_hi_hz) == (0.06, 0.55)
    world.profile.refresh_from_db()
    assert (world.profile.band_lo_hz, world.profile.band_hi_hz) == (0.05, 0.6)  # untouched


def test_editing_the_spectrum_of_a_profile_in_use_is_refused(world, lead):
    resp = lead.post(
        reverse("seastates:profile_edit", args=[world.profile.pk]),
        {
            "name": world.profile.name,
            "band_lo_hz": "0.07",
            "band_hi_hz": "0.5",
            "hs_m": "1.25",
            "tp_s": "5.5",
            "gamma": "3.3",
            "roll_period_s": "5.0",
            "damping": "0.12",
            "slope_coefficient": "0.5",
        },
    )
    assert resp.status_code == 200
    assert "new version" in resp.content.decode()
    world.profile.refresh_from_db()
    assert world.profile.band_lo_hz == 0.05


def test_a_program_beyond_the_bench_limits_is_refused_with_the_limit(lead):
    profile = F.make_profile()
    # The paper vessel's roll peaks near 15° (program page of the demo): a ±2° bench is too small.
    small = F.make_bench(code="tiny", max_angle_deg=2.0)
    resp = lead.post(
        reverse("seastates:program_new", args=[profile.pk]),
        {
            "bench": small.pk,
            "seed": 3,
            "duration_s": 300,
            "on_exceed": "error",
            "alarm_db": 3,
            "abort_db": 6,
        },
    )
    assert resp.status_code == 200
    html = resp.content.decode()
    assert "data-limits-error" in html and "angle" in html
    assert BenchProgram.objects.count() == 0


def test_a_program_scaled_to_the_bench_shows_its_limits_check_and_csv(lead):
    profile = F.make_profile()
    small = F.make_bench(code="tiny", max_angle_deg=2.0)
    resp = lead.post(
        reverse("seastates:program_new", args=[profile.pk]),
        {
            "bench": small.pk,
            "seed": 3,
            "duration_s": 300,
            "on_exceed": "scale",
            "alarm_db": 3,
            "abort_db": 6,
        },
    )
    assert resp.status_code == 302, resp.content
    program = BenchProgram.objects.get()
    assert program.scale < 1
    assert program.program["peaks"]["angle_deg"] <= 2.0 * (1 + 1e-9)
    html = lead.get(resp["Location"]).content.decode()
    assert 'data-table="limits"' in html and "exceeded" not in html
    csv = lead.get(reverse("seastates:program_csv", args=[program.pk]))
    assert csv["Content-Type"].startswith("text/csv")
    lines = [ln for ln in io.StringIO(csv.content.decode()) if not ln.startswith("#")]
    assert lines[0].strip() == "t_s,angle_deg,rate_dps"
    angles = np.loadtxt(lines[1:], delimiter=",")[:, 1]
    # Truth: the stored peak bound covers every sample of the table.
    assert np.max(np.abs(angles)) <= program.program["peaks"]["angle_deg"] + 1e-6


def test_a_profile_is_derived_from_a_sea_trials_reference_channel(world, lead):
    resp = lead.post(
        reverse("references:trial_derive", args=[world.trial.pk]),
        {"name": "derived", "family": "derived-test", "smoothing": "log"},
    )
    assert resp.status_code == 302, resp.content
    profile = SeaStateProfile.objects.get(family="derived-test")
    world.trial.refresh_from_db()
    assert world.trial.derived_profile_id == profile.pk
    assert profile.params["sea_trial_id"] == world.trial.pk
