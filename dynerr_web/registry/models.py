"""Device types, models, production batches and the serial-numbered devices under test."""

from __future__ import annotations

from typing import cast

from django.db import models
from django.db.models import TextChoices
from django.utils.translation import gettext_lazy as _


class Quantity(models.TextChoices):
    ROLL = "roll", _("roll")
    PITCH = "pitch", _("pitch")
    HEADING = "heading", _("heading")


class DeviceType(models.Model):
    audit_label = "devices.devicetype"  # the label the audit trail stores (kept)

    # TextChoices by its own name: in this class body the type checker takes ``models`` for
    # the reverse relation of that name (DeviceModel.device_type)
    class Kind(TextChoices):
        INCLINOMETER = "inclinometer", _("electronic inclinometer")
        MAGNETIC_COMPASS = "magnetic_compass", _("magnetic compass")
        GYROCOMPASS = "gyrocompass", _("gyrocompass")
        ATTITUDE_SENSOR = "attitude_sensor", _("attitude and heading sensor")
        OTHER = "other", _("other")

    code = models.SlugField(max_length=50, unique=True)
    name = models.CharField(_("name"), max_length=120)
    kind = models.CharField(_("kind"), max_length=30, choices=Kind.choices)
    quantity = models.CharField(_("measured quantity"), max_length=10, choices=Quantity.choices)
    unit = models.CharField(_("unit"), max_length=10, default="deg")

    class Meta:
        db_table = "devices_devicetype"
        ordering = ["name"]
        verbose_name = _("device type")
        verbose_name_plural = _("device types")

    def __str__(self) -> str:
        return self.name

    @property
    def is_heading(self) -> bool:
        return self.quantity == Quantity.HEADING


class ControlRules(models.TextChoices):
    """Run-rule sets of :func:`analysis.control.run_rules`."""

    WESTERN_ELECTRIC = "western_electric", _("Western Electric rules 1–4")
    NELSON = "nelson", _("Nelson rules 1–8")
    NONE = "none", _("limits only, no run rules")


class DeviceModel(models.Model):
    audit_label = "devices.devicemodel"  # the label the audit trail stores (kept)

    device_type = models.ForeignKey(
        DeviceType, on_delete=models.PROTECT, related_name="models", verbose_name=_("device type")
    )
    manufacturer = models.CharField(_("manufacturer"), max_length=120)
    name = models.CharField(_("model"), max_length=120)
    description = models.TextField(_("description"), blank=True)
    resolution_deg = models.FloatField(
        _("resolution, °"),
        null=True,
        blank=True,
        help_text=_(
            "Quantisation step of the device's output (for the uncertainty budget); "
            "empty when finer than its log's digits."
        ),
    )
    # Environmental conditions a run of this model must be made in (ISO/IEC 17025 §6.3.3,
    # §7.8.3.1 a); empty: no limit. A run outside them, or without a limited value, is flagged
    # and cannot be certified (benchruns.environment).
    env_temperature_min_c = models.FloatField(
        _("lowest ambient temperature, °C"), null=True, blank=True
    )
    env_temperature_max_c = models.FloatField(
        _("highest ambient temperature, °C"), null=True, blank=True
    )
    env_humidity_max_pct = models.FloatField(
        _("highest relative humidity, %"), null=True, blank=True
    )
    env_supply_min_v = models.FloatField(_("lowest supply voltage, V"), null=True, blank=True)
    env_supply_max_v = models.FloatField(_("highest supply voltage, V"), null=True, blank=True)
    # A device of this model is due for its next test this many months after its latest
    # certificate (shown on the customer's page); empty: no periodic test.
    retest_interval_months = models.PositiveSmallIntegerField(
        _("retest interval, months"), null=True, blank=True
    )
    # Run rules the control chart of this model is checked against (analysis.control).
    control_rules = models.CharField(
        _("control-chart run rules"),
        max_length=20,
        choices=ControlRules.choices,
        default=ControlRules.WESTERN_ELECTRIC,
    )

    class Meta:
        db_table = "devices_devicemodel"
        ordering = ["manufacturer", "name"]
        constraints = [
            models.UniqueConstraint(fields=["manufacturer", "name"], name="uniq_device_model"),
        ]
        verbose_name = _("device model")
        verbose_name_plural = _("device models")

    def __str__(self) -> str:
        return f"{self.manufacturer} {self.name}"


class Customer(models.Model):
    """The manufacturer or owner who ordered the test (ISO/IEC 17025 §7.8.2.1 e)."""

    audit_label = "devices.customer"  # the label the audit trail stores (kept)

    name = models.CharField(_("name"), max_length=200, unique=True)
    address = models.TextField(_("address"), blank=True)
    contact_name = models.CharField(_("contact person"), max_length=120, blank=True)
    contact_email = models.EmailField(_("contact e-mail"), blank=True)
    contact_phone = models.CharField(_("contact telephone"), max_length=40, blank=True)
    notes = models.TextField(_("notes"), blank=True)
    active = models.BooleanField(_("active"), default=True)
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        db_table = "devices_customer"
        ordering = ["name"]
        verbose_name = _("customer")
        verbose_name_plural = _("customers")

    def __str__(self) -> str:
        return self.name


class ProductionBatch(models.Model):
    audit_label = "devices.productionbatch"  # the label the audit trail stores (kept)

    device_model = models.ForeignKey(
        DeviceModel,
        on_delete=models.PROTECT,
        related_name="batches",
        verbose_name=_("device model"),
    )
    code = models.CharField(_("batch"), max_length=60, unique=True)
    produced_on = models.DateField(_("produced on"), null=True, blank=True)
    notes = models.TextField(_("notes"), blank=True)
    customer = models.ForeignKey(
        Customer,
        on_delete=models.PROTECT,
        null=True,
        blank=True,
        related_name="batches",
        verbose_name=_("customer"),
    )
    order_reference = models.CharField(_("order / reference number"), max_length=80, blank=True)

    class Meta:
        db_table = "devices_productionbatch"
        ordering = ["-produced_on", "code"]
        verbose_name = _("production batch")
        verbose_name_plural = _("production batches")

    def __str__(self) -> str:
        return self.code


class Device(models.Model):
    audit_label = "devices.device"  # the label the audit trail stores (kept)

    device_model = models.ForeignKey(
        DeviceModel,
        on_delete=models.PROTECT,
        related_name="devices",
        verbose_name=_("device model"),
    )
    serial = models.CharField(_("serial number"), max_length=60)
    batch = models.ForeignKey(
        ProductionBatch,
        on_delete=models.PROTECT,
        null=True,
        blank=True,
        related_name="devices",
        verbose_name=_("batch"),
    )
    firmware = models.CharField(_("firmware"), max_length=60, blank=True)
    received_on = models.DateField(_("received on"), null=True, blank=True)
    # The device's own customer and order; empty: those of its batch (customer_of).
    customer = models.ForeignKey(
        Customer,
        on_delete=models.PROTECT,
        null=True,
        blank=True,
        related_name="devices",
        verbose_name=_("customer"),
    )
    order_reference = models.CharField(_("order / reference number"), max_length=80, blank=True)

    class Meta:
        db_table = "devices_device"
        ordering = ["device_model", "serial"]
        constraints = [
            models.UniqueConstraint(
                fields=["device_model", "serial"], name="uniq_serial_per_model"
            ),
        ]
        indexes = [models.Index(fields=["serial"])]
        verbose_name = _("device")
        verbose_name_plural = _("devices")

    def __str__(self) -> str:
        return f"{self.device_model.name} #{self.serial}"


def customer_of(device: Device) -> tuple[Customer | None, str]:
    """(customer, order reference) of ``device``: its own, else its batch's."""
    # ``device.batch`` is read only where ``batch_id`` is set: there it is a batch
    if device.customer_id is not None:
        return device.customer, device.order_reference or (
            cast(ProductionBatch, device.batch).order_reference
            if device.batch_id
            and cast(ProductionBatch, device.batch).customer_id == device.customer_id
            else ""
        )
    if device.batch_id is not None and cast(ProductionBatch, device.batch).customer_id is not None:
        batch = cast(ProductionBatch, device.batch)
        return batch.customer, device.order_reference or batch.order_reference
    return None, device.order_reference
