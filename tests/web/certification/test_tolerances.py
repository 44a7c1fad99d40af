"""Tolerance presets carry the standards' limits and say how σ is compared with them."""

import math

import pytest
from django.core.exceptions import PermissionDenied, ValidationError

from dynerr_web.certification import services
from dynerr_web.certification.models import DecisionRule
from dynerr_web.certification.presets import TOLERANCE_PRESETS, preset_values
from dynerr_web.core import roles
from tests.web import factories as F

from .factories import make_issued, make_tolerance


def test_every_preset_names_its_source_clause():
    for key, p in TOLERANCE_PRESETS.items():
        assert p.source_clause and ("§" in p.source_clause or "annex" in p.source_clause), key
        assert p.amplitude_deg > 0


def test_the_thd_preset_holds_msc116_limits_with_k_two_for_a_gaussian_error():
    # MSC.116(73) §4.3.2.3: amplitude < ±1.5°; ±0.5° above 0.033 Hz. Gaussian 95 %: k = 2.
    v = preset_values("imo-msc116-thd")
    assert (v["sigma_limit_deg"], v["sigma_factor"]) == (1.5, 2.0)
    assert (v["band_lo_hz"], v["band_hi_hz"], v["band_sigma_limit_deg"]) == (0.033, None, 0.5)
    assert "2·σ" in v["comparison_note"]


def test_a_sinusoidal_error_model_compares_root_two_sigma():
    v = preset_values("imo-msc116-thd", error_model="sinusoidal")
    assert v["sigma_factor"] == pytest.approx(math.sqrt(2.0), rel=1e-15)
    assert "√2·σ" in v["comparison_note"]


def test_the_gyrocompass_limit_grows_with_the_secant_of_latitude():
    # ISO 22090-1 §5.3.2: 1.5°·sec φ; at φ = 60°, sec φ = 2 exactly → 3.0°.
    v = preset_values("iso-22090-1-gyro", latitude_deg=60.0)
    assert v["sigma_limit_deg"] == pytest.approx(3.0, rel=1e-12)
    with pytest.raises(ValueError, match="latitude"):
        preset_values("iso-22090-1-gyro")
    with pytest.raises(ValueError, match="70"):
        preset_values("iso-22090-1-gyro", latitude_deg=75.0)


def test_the_inclinometer_limit_is_one_degree_or_five_percent_of_the_reading():
    # MSC.363(92): max(1°, 5 % of reading), reading = k·σ_motion (k = 2).
    assert (
        preset_values("imo-msc363-inclinometer", motion_sigma_deg=4.0)["sigma_limit_deg"] == 1.0
    )  # 5 % of 8° = 0.4°
    assert preset_values("imo-msc363-inclinometer", motion_sigma_deg=15.0)[
        "sigma_limit_deg"
    ] == pytest.approx(1.5)  # of 30°
    with pytest.raises(ValueError, match="σ of the profile"):
        preset_values("imo-msc363-inclinometer")


def test_it_rejects_an_unknown_preset_or_error_model():
    with pytest.raises(ValueError, match="unknown tolerance preset"):
        preset_values("nope")
    with pytest.raises(ValueError, match="error model"):
        preset_values("imo-a382-magnetic", error_model="uniform")


@pytest.mark.django_db
def test_a_lead_makes_a_tolerance_from_a_preset_and_an_operator_may_not():
    lead = F.make_user(role=roles.QA_LEAD)
    device = F.make_device(kind="magnetic_compass")
    profile = F.make_profile(axis="yaw")
    tol = services.tolerance_create_from_preset(
        actor=lead,
        preset="imo-a382-magnetic",
        device_model=device.device_model,
        profile=profile,
        decision_rule=DecisionRule.GUARDED,
    )
    assert tol.preset == "imo-a382-magnetic" and tol.sigma_factor == 2.0
    assert tol.sigma_limit_deg == 1.5 and "A.382(X)" in tol.source_clause
    with pytest.raises(PermissionDenied):
        services.tolerance_create_from_preset(
            actor=F.make_user(role=roles.QA_OPERATOR),
            preset="imo-a382-magnetic",
            device_model=device.device_model,
            profile=profile,
            decision_rule=DecisionRule.SIMPLE,
        )


@pytest.mark.django_db
def test_a_preset_is_refused_for_a_device_kind_it_is_not_meant_for():
    lead = F.make_user(role=roles.QA_LEAD)
    inclinometer = F.make_device_model()  # kind "inclinometer"
    with pytest.raises(ValidationError, match="is for gyrocompass"):
        services.tolerance_create_from_preset(
            actor=lead,
            preset="iso-22090-1-gyro",
            latitude_deg=60.0,
            device_model=inclinometer,
            profile=F.make_profile(),
            decision_rule=DecisionRule.SIMPLE,
        )


@pytest.mark.django_db
def test_it_rejects_a_band_without_its_limit():
    lead = F.make_user(role=roles.QA_LEAD)
    with pytest.raises(ValidationError) as e:
        make_tolerance(
            device_model=F.make_device_model(), profile=F.make_profile(), actor=lead, band_lo_hz=0.1
        )
    assert "band_sigma_limit_deg" in e.value.message_dict


@pytest.mark.django_db
def test_a_tolerance_named_on_a_certificate_is_frozen_but_can_be_retired():
    cert = make_issued()
    tol = cert.tolerance
    lead = F.make_user(role=roles.QA_LEAD)
    with pytest.raises(ValidationError, match="cannot be changed"):
        services.tolerance_update(tolerance=tol, actor=lead, sigma_limit_deg=5.0)
    services.tolerance_update(tolerance=tol, actor=lead, active=False)
    tol.refresh_from_db()
    assert tol.active is False and tol.sigma_limit_deg == 1.0
