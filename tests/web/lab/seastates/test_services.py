"""Sea-state profiles and bench programs through the services."""

from __future__ import annotations

import io

import numpy as np
import pytest
from django.core.exceptions import ValidationError

from analysis import simulate
from dynerr_web.lab.seastates import services
from dynerr_web.lab.seastates.models import SeaStateProfile
from tests.web import factories as F

pytestmark = pytest.mark.django_db


def _trapz_variance(profile: SeaStateProfile) -> float:
    f = np.asarray(profile.spectrum["f"])
    G = np.asarray(profile.spectrum["G"])
    lo, hi = profile.band_lo_hz, profile.band_hi_hz
    keep = (f >= lo) & (f <= hi)
    return float(np.trapezoid(G[keep], f[keep]))


def test_a_parametric_profile_stores_its_spectrum_and_sigma():
    profile = F.make_profile(axis="roll")
    assert profile.source == SeaStateProfile.Source.PARAMETRIC and profile.version == 1
    # Reference: σ² is the area under G over the band (formula 1 in Hz), by the trapezoid rule
    # on the stored grid.
    assert profile.sigma_deg**2 == pytest.approx(_trapz_variance(profile), rel=1e-3)
    assert profile.peak_hz and profile.band_lo_hz < profile.peak_hz < profile.band_hi_hz


def test_a_steep_sea_state_is_refused_with_the_reason():
    with pytest.raises(ValidationError, match="steepness"):
        services.profile_create_parametric(
            name="too steep",
            family="steep",
            axis="roll",
            model="jonswap",
            hs_m=6.0,
            tp_s=4.0,
            roll_period_s=5.0,
            damping=0.1,
            user=None,
        )


def test_a_profile_in_use_refuses_edits_and_gets_a_new_version():
    program = F.make_program()
    profile = program.profile
    with pytest.raises(ValidationError, match="in use"):
        services.profile_update(profile=profile, user=None, hs_m=2.0)
    renamed = services.profile_update(profile=profile, user=None, name="renamed")
    assert renamed.name == "renamed"
    v2 = services.profile_new_version(profile=profile, user=None, hs_m=2.0)
    profile.refresh_from_db()
    assert v2.version == 2 and v2.supersedes_id == profile.pk and v2.family == profile.family
    assert v2.params["hs_m"] == 2.0 and profile.params["hs_m"] != 2.0
    # Roll of a linear hull scales with wave height: σ ∝ Hs (JONSWAP S ∝ Hs²).
    ratio = 2.0 / profile.params["hs_m"]
    assert v2.sigma_deg == pytest.approx(profile.sigma_deg * ratio, rel=1e-6)
    # The model refuses a direct edit of the frozen spectrum too.
    profile.spectrum = v2.spectrum
    with pytest.raises(ValidationError):
        profile.save()


def test_an_unused_profile_can_be_edited_in_place():
    profile = F.make_profile()
    edited = services.profile_update(profile=profile, user=None, band=(0.06, 0.7))
    assert (edited.band_lo_hz, edited.band_hi_hz) == (0.06, 0.7) and edited.version == 1


def test_a_family_is_created_once():
    F.make_profile(family="dup")
    with pytest.raises(ValidationError, match="exists"):
        F.make_profile(family="dup")


def test_a_table_profile_keeps_the_table_and_names_a_bad_line():
    table = "f_hz,G_deg2_per_hz\n0.05,0.1\n0.1,2.0\n0.2,1.0\n0.4,0.1\n"
    profile = services.profile_create_from_table(
        name="tab", family="tab", axis="roll", uploaded=F.uploaded("t.csv", table), user=None
    )
    # Reference: trapezoid area of the four points by hand: 0.05·2.1/2 + 0.1·3/2 + 0.2·1.1/2.
    assert profile.sigma_deg**2 == pytest.approx(0.0525 + 0.15 + 0.11, rel=1e-9)
    with pytest.raises(ValidationError, match=r"t2\.csv, line 3"):
        services.profile_create_from_table(
            name="tab2",
            family="tab2",
            axis="roll",
            uploaded=F.uploaded("t2.csv", "f,G\n0.1,1\n0.05,1\n"),
            user=None,
        )


def test_a_record_profile_keeps_the_records_variance():
    rng = np.random.default_rng(1)
    fs, n = 2.0, 4000
    t = np.arange(n) / fs
    roll = 3.0 * np.sin(2 * np.pi * 0.125 * t) + rng.normal(0, 0.3, n)
    text = io.StringIO()
    text.write("time_s,roll_deg\n")
    for a, b in zip(t, roll, strict=True):
        text.write(f"{a:.3f},{b:.5f}\n")
    profile = services.profile_create_from_record(
        name="rec",
        family="rec",
        axis="roll",
        uploaded=F.uploaded("roll.csv", text.getvalue()),
        user=None,
    )
    assert profile.source == SeaStateProfile.Source.SEA_TRIAL
    # Reference: the record's own variance, 3²/2 + 0.3² = 4.59 deg² (Parseval, within Welch's
    # band and statistical scatter).
    assert profile.sigma_deg**2 == pytest.approx(4.59, rel=0.05)


def test_a_program_beyond_the_bench_is_refused_or_scaled_into_it():
    profile = F.make_profile()
    small = F.make_bench(max_angle_deg=2.0)
    with pytest.raises(ValidationError, match=r"angle"):
        services.program_create(profile=profile, bench=small, seed=1, duration_s=300, user=None)
    program = services.program_create(
        profile=profile, bench=small, seed=1, duration_s=300, on_exceed="scale", user=None
    )
    assert program.scale < 1
    # Reference: sample the stored components ourselves (x = Σ A cos(2πft + φ)) and check the
    # peak against the bench's limit.
    c = program.program
    t = np.arange(0, 300, 0.01)
    x = np.sum(
        np.asarray(c["amplitude_deg"])[:, None]
        * np.cos(
            2 * np.pi * np.asarray(c["f_hz"])[:, None] * t + np.asarray(c["phase_rad"])[:, None]
        ),
        axis=0,
    )
    assert np.max(np.abs(x)) <= 2.0 + 1e-6


def test_the_program_file_is_the_same_every_time_and_holds_the_motion():
    program = F.make_program(duration_s=300)
    text = services.program_csv(program=program, fs_hz=10.0)
    assert text == services.program_csv(program=program, fs_hz=10.0)
    lines = [ln for ln in text.splitlines() if ln and not ln.startswith(("#", "t_s"))]
    rows = np.array([[float(v) for v in ln.split(",")] for ln in lines])
    angle = rows[:, 1]
    # Reference: Parseval over one whole period — the variance of the table equals Σ A_i²/2.
    amps = np.asarray(program.program["amplitude_deg"])
    assert np.var(angle) == pytest.approx(np.sum(amps**2) / 2, rel=1e-3)
    assert rows.shape[0] == 3000


def test_a_bench_for_another_axis_is_refused():
    with pytest.raises(ValidationError, match="turns about"):
        services.program_create(
            profile=F.make_profile(axis="roll"), bench=F.make_bench(axis="yaw"), seed=1, user=None
        )


def test_simulated_device_on_the_program_sees_the_programs_motion():
    program = F.make_program(duration_s=300)
    sim = simulate.simulate_run(
        services.analysis_program(program), simulate.make_device("inclinometer"), fs=10.0, seed=1
    )
    assert np.std(sim.x) == pytest.approx(program.sigma_deg, rel=1e-3)
