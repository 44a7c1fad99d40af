"""Motion benches: the reference the devices are compared with."""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass

from django.db import models
from django.utils.translation import gettext_lazy as _

from analysis.program import BenchLimits

# A bench whose calibration falls due within this many days is shown as "due soon".
CALIBRATION_WARNING_DAYS = 30


@dataclass(frozen=True)
class ReferenceCalibration:
    """The reference's expanded uncertainty (deg) with its coverage factor, and where it is
    stated (``"<standard>: <certificate>"``)."""

    uncertainty_deg: float
    uncertainty_k: float
    source: str


class Axis(models.TextChoices):
    ROLL = "roll", _("roll")
    PITCH = "pitch", _("pitch")
    YAW = "yaw", _("yaw")


class Bench(models.Model):
    audit_label = "benches.bench"  # the label the audit trail stores (kept)

    code = models.SlugField(max_length=50, unique=True)
    name = models.CharField(_("name"), max_length=120)
    axis = models.CharField(_("axis"), max_length=10, choices=Axis.choices)
    max_angle_deg = models.FloatField(_("max angle, °"))
    max_rate_dps = models.FloatField(_("max rate, °/s"))
    max_accel_dps2 = models.FloatField(_("max acceleration, °/s²"))
    f_min_hz = models.FloatField(_("lowest frequency, Hz"))
    f_max_hz = models.FloatField(_("highest frequency, Hz"))
    reference_sensor = models.CharField(_("reference sensor"), max_length=200)
    calibration_certificate = models.CharField(
        _("calibration certificate"), max_length=100, blank=True
    )
    calibrated_on = models.DateField(_("calibrated on"), null=True, blank=True)
    calibration_due = models.DateField(_("calibration due"))
    # The reference's figures from its calibration certificate, for the uncertainty budget
    # of σ (analysis.uncertainty.ReferenceData). None: not stated, no budget.
    ref_uncertainty_deg = models.FloatField(
        _("reference uncertainty, °"),
        null=True,
        blank=True,
        help_text=_(
            "Uncertainty of one reading of the reference sensor, as stated on its "
            "calibration certificate (expanded, with the coverage factor below)."
        ),
    )
    ref_uncertainty_k = models.FloatField(
        _("coverage factor of the reference uncertainty"),
        default=2.0,
        help_text=_("k of the stated uncertainty; 1 if it is a standard uncertainty."),
    )
    ref_scale_error = models.FloatField(
        _("reference scale error limit (relative)"),
        null=True,
        blank=True,
        help_text=_(
            "Half-width of the reference's scale error, e.g. 0.002 for ±0.2 % "
            "(rectangular distribution)."
        ),
    )
    timing_uncertainty_s = models.FloatField(
        _("synchronisation uncertainty limit, s"),
        null=True,
        blank=True,
        help_text=_(
            "Half-width of the time offset between the reference's and the device's "
            "time stamps after alignment (rectangular distribution)."
        ),
    )

    class Meta:
        db_table = "benches_bench"
        ordering = ["code"]
        verbose_name = _("bench")
        verbose_name_plural = _("benches")

    def __str__(self) -> str:
        return f"{self.code} ({self.get_axis_display()})"

    def in_calibration(self, on: dt.date) -> bool:
        """True when ``on`` lies within the bench's calibration interval."""
        if self.calibrated_on and on < self.calibrated_on:
            return False
        return on <= self.calibration_due

    def reference_data(
        self,
        *,
        resolution_deg: float | None = None,
        calibration: ReferenceCalibration | None = None,
    ):
        """The :class:`analysis.uncertainty.ReferenceData` of this bench, or None.

        With ``calibration``, the reference's expanded uncertainty and its k come from the
        calibration certificate of the bench's reference standard valid on the test day
        (``calibration``: :func:`dynerr_web.lab.standards.selectors.bench_reference_calibration`
        for the test date), when one states an uncertainty;
        otherwise from the bench's own fields. None when the figures the budget needs
        (reference uncertainty, scale error, synchronisation uncertainty) are not all stated.
        """
        u, k, source = self.ref_uncertainty_deg, self.ref_uncertainty_k, None
        if calibration is not None:
            u, k = calibration.uncertainty_deg, calibration.uncertainty_k
            source = calibration.source
        if u is None or self.ref_scale_error is None or self.timing_uncertainty_s is None:
            return None
        from analysis.uncertainty import ReferenceData

        return ReferenceData(
            ref_uncertainty_deg=float(u),
            ref_k=float(k),
            scale_error=float(self.ref_scale_error),
            timing_s=float(self.timing_uncertainty_s),
            resolution_deg=float(resolution_deg or 0.0),
            source=source or self.calibration_certificate or self.code,
        )

    def limits(self) -> BenchLimits:
        """The bench's limits as :class:`analysis.program.BenchLimits` (what program synthesis
        keeps inside). Raises :class:`~analysis.errors.AnalysisError` for limits that
        :func:`analysis.program.bench_limit_problems` refuses (the services never store
        such)."""
        return BenchLimits(**self.limits_dict())

    def limits_dict(self) -> dict:
        """The five limits as stored with a program (``BenchProgram.limits``)."""
        return {
            "max_angle_deg": self.max_angle_deg,
            "max_rate_dps": self.max_rate_dps,
            "max_accel_dps2": self.max_accel_dps2,
            "f_min_hz": self.f_min_hz,
            "f_max_hz": self.f_max_hz,
        }
