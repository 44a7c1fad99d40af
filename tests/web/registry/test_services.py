"""Device services: serials unique per model, batches of one model, resolving a serial."""

from __future__ import annotations

import pytest
from django.core.exceptions import ValidationError

from dynerr_web.core.models import AuditEntry
from dynerr_web.registry import selectors, services
from tests.web import factories as F

pytestmark = pytest.mark.django_db


def test_a_serial_is_unique_within_its_model_only():
    a, b = F.make_device_model(), F.make_device_model()
    F.make_device(device_model=a, serial="0042")
    with pytest.raises(ValidationError):
        F.make_device(device_model=a, serial="0042")
    F.make_device(device_model=b, serial="0042")


def test_an_ambiguous_serial_needs_its_model():
    a, b = F.make_device_model(name="INC-1"), F.make_device_model(name="INC-2")
    da = F.make_device(device_model=a, serial="7")
    F.make_device(device_model=b, serial="7")
    with pytest.raises(ValidationError, match="ambiguous"):
        services.device_resolve(serial="7")
    assert services.device_resolve(serial="7", device_model=a) == da
    assert services.device_resolve(serial="7", device_model=str(a.pk)) == da
    assert services.device_resolve(serial="7", device_model="INC-1") == da
    with pytest.raises(ValidationError, match="No device"):
        services.device_resolve(serial="nope")


def test_a_device_cannot_join_a_batch_of_another_model():
    batch = F.make_batch()
    with pytest.raises(ValidationError, match="holds"):
        F.make_device(device_model=F.make_device_model(), batch=batch)


def test_device_changes_are_audited_and_the_serial_is_fixed():
    device = F.make_device()
    services.device_update(device=device, firmware="2.1.0", user=F.make_user())
    entry = AuditEntry.objects.filter(
        model="devices.device", object_pk=str(device.pk), action="update"
    ).last()
    assert entry.changes["firmware"] == ["", "2.1.0"]
    with pytest.raises(ValidationError, match="cannot be changed"):
        services.device_update(device=device, serial="other")


def test_the_device_list_takes_a_constant_number_of_queries(django_assert_max_num_queries):
    batch = F.make_batch()
    for _ in range(5):
        F.make_device(batch=batch)
    with django_assert_max_num_queries(1):
        rows = [
            (d.serial, d.device_model.device_type.kind, d.batch.code)
            for d in selectors.device_list()
        ]
    assert len(rows) == 5
