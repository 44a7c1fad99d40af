"""Writes for device types, models, production batches and devices.

Every service is keyword-only, runs in one transaction and validates with ``full_clean()``
before saving; the audit trail records each change through the model signals.
"""

from __future__ import annotations

import datetime as dt

from django.core.exceptions import PermissionDenied, ValidationError
from django.db import transaction
from django.utils.translation import gettext as _

from dynerr_web.core import roles
from dynerr_web.core.audit import audit_context

from .models import ControlRules, Customer, Device, DeviceModel, DeviceType, ProductionBatch

__all__ = [
    "batch_create",
    "batch_import_serials",
    "batch_update",
    "customer_assign",
    "customer_create",
    "customer_update",
    "device_create",
    "device_model_create",
    "device_model_update",
    "device_resolve",
    "device_type_create",
    "device_update",
]


@transaction.atomic
def device_type_create(
    *, code: str, name: str, kind: str, quantity: str, unit: str = "deg", user=None
) -> DeviceType:
    """Create a device type (what is measured, in which unit)."""
    with audit_context(actor=user):
        obj = DeviceType(code=code, name=name, kind=kind, quantity=quantity, unit=unit)
        obj.full_clean()
        obj.save()
    return obj


@transaction.atomic
def device_model_create(
    *,
    device_type: DeviceType,
    manufacturer: str,
    name: str,
    description: str = "",
    resolution_deg: float | None = None,
    control_rules: str = ControlRules.WESTERN_ELECTRIC,
    user=None,
) -> DeviceModel:
    """Create a device model of a type; (manufacturer, name) is unique.

    ``resolution_deg`` is the quantisation step of its output (uncertainty budget), ≥ 0;
    ``control_rules`` the run rules its control chart is checked against.
    """
    if resolution_deg is not None and resolution_deg < 0:
        raise ValidationError(
            {
                "resolution_deg": ValidationError(
                    _("Must not be negative."), code="negative_resolution"
                )
            }
        )
    with audit_context(actor=user):
        obj = DeviceModel(
            device_type=device_type,
            manufacturer=manufacturer,
            name=name,
            description=description,
            resolution_deg=resolution_deg,
            control_rules=control_rules,
        )
        obj.full_clean()
        obj.save()
    return obj


@transaction.atomic
def batch_create(
    *,
    device_model: DeviceModel,
    code: str,
    produced_on: dt.date | None = None,
    notes: str = "",
    user=None,
) -> ProductionBatch:
    """Create a production batch of one model."""
    with audit_context(actor=user):
        obj = ProductionBatch(
            device_model=device_model, code=code, produced_on=produced_on, notes=notes
        )
        obj.full_clean()
        obj.save()
    return obj


@transaction.atomic
def device_create(
    *,
    device_model: DeviceModel,
    serial: str,
    batch: ProductionBatch | None = None,
    firmware: str = "",
    received_on: dt.date | None = None,
    user=None,
) -> Device:
    """Register a device; its serial is unique within its model.

    Raises
    ------
    ValidationError
        When the batch belongs to another model or the serial is taken for this model.
    """
    serial = (serial or "").strip()
    if batch is not None and batch.device_model_id != device_model.pk:
        raise ValidationError(
            {
                "batch": ValidationError(
                    _("Batch %(batch)s holds %(model)s devices, not %(this)s.")
                    % {"batch": batch.code, "model": batch.device_model, "this": device_model},
                    code="batch_of_other_model",
                )
            }
        )
    with audit_context(actor=user):
        obj = Device(
            device_model=device_model,
            serial=serial,
            batch=batch,
            firmware=firmware,
            received_on=received_on,
        )
        obj.full_clean()
        obj.save()
    return obj


@transaction.atomic
def device_update(*, device: Device, user=None, reason: str = "", **changes) -> Device:
    """Change a device's batch, firmware or reception date (the serial and model are fixed).

    This is how wrong device data on a revoked certificate (e.g. its firmware) is corrected
    before a replacement is prepared; ``reason`` goes into the audit trail.
    """
    allowed = {"batch", "firmware", "received_on"}
    unknown = set(changes) - allowed
    if unknown:
        raise ValidationError(
            _("These device fields cannot be changed: %(f)s.") % {"f": ", ".join(sorted(unknown))},
            code="not_editable",
        )
    batch = changes.get("batch", device.batch)
    if batch is not None and batch.device_model_id != device.device_model_id:
        raise ValidationError(
            {
                "batch": ValidationError(
                    _("Batch %(batch)s holds devices of another model.") % {"batch": batch.code},
                    code="batch_of_other_model",
                )
            }
        )
    device = Device.objects.select_for_update().get(pk=device.pk)
    with audit_context(actor=user, reason=reason):
        for key, value in changes.items():
            setattr(device, key, value)
        device.full_clean()
        device.save()
    return device


_MODEL_FIELDS = ("manufacturer", "name", "description", "resolution_deg", "control_rules")
_BATCH_FIELDS = ("code", "produced_on", "notes")


@transaction.atomic
def device_model_update(
    *, device_model: DeviceModel, user=None, reason: str = "", **changes
) -> DeviceModel:
    """Change a model's manufacturer, name, description, resolution or control-chart run
    rules (its type is fixed:
    runs and tolerances rely on what it measures)."""
    unknown = set(changes) - set(_MODEL_FIELDS)
    if unknown:
        raise ValidationError(
            _("These device model fields cannot be changed: %(f)s.")
            % {"f": ", ".join(sorted(unknown))},
            code="not_editable",
        )
    res = changes.get("resolution_deg")
    if res is not None and res < 0:
        raise ValidationError(
            {
                "resolution_deg": ValidationError(
                    _("Must not be negative."), code="negative_resolution"
                )
            }
        )
    obj = DeviceModel.objects.select_for_update().get(pk=device_model.pk)
    with audit_context(actor=user, reason=reason):
        for key, value in changes.items():
            setattr(obj, key, value)
        obj.full_clean()
        obj.save()
    return obj


@transaction.atomic
def batch_update(
    *, batch: ProductionBatch, user=None, reason: str = "", **changes
) -> ProductionBatch:
    """Change a batch's code, production date or notes (its model is fixed: its devices are
    of that model)."""
    unknown = set(changes) - set(_BATCH_FIELDS)
    if unknown:
        raise ValidationError(
            _("These batch fields cannot be changed: %(f)s.") % {"f": ", ".join(sorted(unknown))},
            code="not_editable",
        )
    obj = ProductionBatch.objects.select_for_update().get(pk=batch.pk)
    with audit_context(actor=user, reason=reason):
        for key, value in changes.items():
            setattr(obj, key, value)
        obj.full_clean()
        obj.save()
    return obj


@transaction.atomic
def batch_import_serials(*, batch: ProductionBatch, rows, user=None) -> list[Device]:
    """Register the devices of an imported serial list in ``batch`` (all or none).

    Parameters
    ----------
    batch : ProductionBatch
        Every device is of the batch's model and belongs to it.
    rows : iterable of :class:`dynerr_web.registry.imports.ImportRow`
        Rows already checked by :func:`~dynerr_web.registry.imports.check_rows`; each is
        created with :func:`device_create` (one audited insert each, never in bulk), so a
        serial taken since the preview refuses the whole import.

    Raises
    ------
    ValidationError
        ``code="import_row"`` naming the row (1-based line of the file) that was refused.
    """
    created = []
    for row in rows:
        try:
            created.append(
                device_create(
                    device_model=batch.device_model,
                    serial=row.serial,
                    batch=batch,
                    firmware=row.firmware,
                    received_on=row.received_on,
                    user=user,
                )
            )
        except ValidationError as err:
            raise ValidationError(
                _("Line %(line)d (%(serial)s): %(errors)s")
                % {"line": row.line, "serial": row.serial, "errors": " ".join(err.messages)},
                code="import_row",
            ) from err
    return created


def device_resolve(*, serial: str, device_model: DeviceModel | int | str | None = None) -> Device:
    """Find the device a bench controller names by its serial number.

    Parameters
    ----------
    serial : str
        The serial number as printed on the device.
    device_model : DeviceModel, int or str, optional
        The model (instance, id, or ``"Manufacturer Name"`` / model name) to disambiguate a
        serial that several models share.

    Raises
    ------
    ValidationError
        When no device has that serial, or several do and no model was given.
    """
    serial = (serial or "").strip()
    qs = Device.objects.select_related("device_model", "device_model__device_type", "batch")
    qs = qs.filter(serial=serial)
    if device_model is not None and device_model != "":
        if isinstance(device_model, DeviceModel):
            qs = qs.filter(device_model=device_model)
        elif isinstance(device_model, int) or str(device_model).isdigit():
            qs = qs.filter(device_model_id=int(device_model))
        else:
            text = str(device_model).strip()
            matches = [
                m.pk
                for m in DeviceModel.objects.all()
                if text in (m.name, f"{m.manufacturer} {m.name}")
            ]
            qs = qs.filter(device_model_id__in=matches)
    found = list(qs[:2])
    if not found:
        raise ValidationError(
            {
                "device": ValidationError(
                    _("No device with serial %(serial)s.") % {"serial": serial},
                    code="does_not_exist",
                )
            }
        )
    if len(found) > 1:
        models = ", ".join(str(d.device_model) for d in qs)
        raise ValidationError(
            {
                "device": ValidationError(
                    _("Serial %(serial)s is ambiguous (models: %(models)s); name the device model.")
                    % {"serial": serial, "models": models},
                    code="ambiguous",
                )
            }
        )
    return found[0]


# ---- customers -----------------------------------------------------------------------------

CUSTOMER_FIELDS = (
    "name",
    "address",
    "contact_name",
    "contact_email",
    "contact_phone",
    "notes",
    "active",
)


def _require_lead(user) -> None:
    if not roles.has_role(user, roles.LEADS):
        raise PermissionDenied(_("Your role does not allow you to manage customers."))


def _customer_clean(obj: Customer) -> None:
    obj.name = " ".join((obj.name or "").split())
    if obj.name and Customer.objects.filter(name__iexact=obj.name).exclude(pk=obj.pk).exists():
        raise ValidationError(
            {
                "name": ValidationError(
                    _("A customer named %(n)s exists already.") % {"n": obj.name},
                    code="customer_exists",
                )
            }
        )
    obj.full_clean()


@transaction.atomic
def customer_create(
    *,
    user,
    name: str,
    address: str = "",
    contact_name: str = "",
    contact_email: str = "",
    contact_phone: str = "",
    notes: str = "",
    active: bool = True,
) -> Customer:
    """Register a customer (the manufacturer or owner who orders tests); QA leads only.

    Raises
    ------
    PermissionDenied
        The user is not a QA lead or administrator.
    ValidationError
        A field is invalid, or the name is taken (code ``customer_exists``).
    """
    _require_lead(user)
    obj = Customer(
        name=name,
        address=address,
        contact_name=contact_name,
        contact_email=contact_email,
        contact_phone=contact_phone,
        notes=notes,
        active=active,
    )
    _customer_clean(obj)
    with audit_context(actor=user, reason=_("customer registered")):
        obj.save()
    return obj


@transaction.atomic
def customer_update(*, customer: Customer, user, reason: str = "", **changes) -> Customer:
    """Change a customer's fields (QA leads; audited with ``reason``)."""
    _require_lead(user)
    unknown = set(changes) - set(CUSTOMER_FIELDS)
    if unknown:
        raise ValidationError(
            _("These customer fields cannot be changed: %(f)s.")
            % {"f": ", ".join(sorted(unknown))},
            code="not_editable",
        )
    obj = Customer.objects.select_for_update().get(pk=customer.pk)
    for key, value in changes.items():
        setattr(obj, key, value)
    _customer_clean(obj)
    with audit_context(actor=user, reason=reason or _("customer changed")):
        obj.save()
    return obj


@transaction.atomic
def customer_assign(
    *, customer: Customer | None, user, devices=(), batches=(), order_reference: str = ""
) -> int:
    """Make ``customer`` (None: nobody) the customer of ``devices`` and ``batches``, with
    the order / reference number of the order; QA leads, audited per object.

    Returns
    -------
    int
        How many devices and batches were changed.
    """
    _require_lead(user)
    order_reference = (order_reference or "").strip()
    if len(order_reference) > 80:
        raise ValidationError(
            {"order_reference": ValidationError(_("At most 80 characters."), code="max_length")}
        )
    n = 0
    with audit_context(actor=user, reason=_("customer assigned")):
        for obj in [*devices, *batches]:
            obj.customer = customer
            obj.order_reference = order_reference
            obj.save(update_fields=["customer", "order_reference"])
            n += 1
    return n
