"""A device model's resolution (quantisation step) for the uncertainty budget."""

from __future__ import annotations

import pytest
from django.core.exceptions import ValidationError

from dynerr_web.registry.services import device_model_create
from tests.web import factories as F

pytestmark = pytest.mark.django_db


def test_a_model_keeps_its_resolution_and_a_negative_one_is_refused():
    dtype = F.make_device_type()
    model = device_model_create(
        device_type=dtype, manufacturer="Acme", name="R-1", resolution_deg=0.01
    )
    model.refresh_from_db()
    assert model.resolution_deg == 0.01
    with pytest.raises(ValidationError) as exc:
        device_model_create(device_type=dtype, manufacturer="Acme", name="R-2", resolution_deg=-0.1)
    assert exc.value.error_dict["resolution_deg"][0].code == "negative_resolution"
