"""Sea-trial references: the device against a reference instrument on a real ship."""

from __future__ import annotations

from django.conf import settings
from django.db import models
from django.utils.translation import gettext_lazy as _

from dynerr_web.core.jobs import AnalysisJob
from dynerr_web.lab.benches.models import Axis
from dynerr_web.lab.seastates.models import SeaStateProfile
from dynerr_web.rawfiles.models import RawFile, RawFileLink
from dynerr_web.registry.models import Device, DeviceModel


class SeaTrialReference(AnalysisJob):
    audit_label = "references.seatrialreference"  # the label the audit trail stores (kept)

    name = models.CharField(_("name"), max_length=160)
    device = models.ForeignKey(
        Device,
        null=True,
        blank=True,
        on_delete=models.PROTECT,
        related_name="sea_trials",
        verbose_name=_("device"),
    )
    device_model = models.ForeignKey(
        DeviceModel,
        on_delete=models.PROTECT,
        related_name="sea_trials",
        verbose_name=_("device model"),
    )
    vessel = models.CharField(_("vessel"), max_length=160)
    displacement_t = models.FloatField(_("displacement, t"), null=True, blank=True)
    axis = models.CharField(_("axis"), max_length=10, choices=Axis.choices)
    heading = models.BooleanField(default=False)
    reference_instrument = models.CharField(_("reference instrument"), max_length=200)
    trial_date = models.DateField(_("trial date"))
    # The profile this trial is compared under (bench σ for the same model and profile).
    profile = models.ForeignKey(
        SeaStateProfile,
        null=True,
        blank=True,
        on_delete=models.PROTECT,
        related_name="sea_trials",
        verbose_name=_("profile"),
    )
    derived_profile = models.ForeignKey(
        SeaStateProfile,
        null=True,
        blank=True,
        on_delete=models.PROTECT,
        related_name="derived_from_trials",
    )
    # Each file with the name and role it has for this trial (SeaTrialRawFile).
    raw_files: models.ManyToManyField[RawFile, SeaTrialRawFile] = models.ManyToManyField(
        RawFile, through="SeaTrialRawFile", related_name="sea_trials", blank=True
    )
    params = models.JSONField(default=dict, blank=True)
    # The job fields (status, error, attempts, started/heartbeat/finished) from AnalysisJob.
    analysis_version = models.CharField(max_length=40, blank=True)
    sigma_deg = models.FloatField(null=True, blank=True)
    mean_deg = models.FloatField(null=True, blank=True)
    summary = models.JSONField(null=True, blank=True)
    curves = models.JSONField(null=True, blank=True)
    created_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, null=True, on_delete=models.PROTECT, related_name="+"
    )
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        db_table = "references_seatrialreference"
        ordering = ["-trial_date"]
        verbose_name = _("sea-trial reference")
        verbose_name_plural = _("sea-trial references")

    def __str__(self) -> str:
        return f"{self.name} ({self.vessel}, {self.trial_date})"


class SeaTrialRawFile(RawFileLink):
    """A sea trial's raw file with its own name and role (the table of the former automatic
    many-to-many ``raw_files``, with the link's columns added)."""

    audit_label = "references.seatrialrawfile"  # the label the audit trail stores (kept)

    trial = models.ForeignKey(
        SeaTrialReference,
        on_delete=models.CASCADE,
        db_column="seatrialreference_id",
        related_name="file_links",
    )
    raw_file = models.ForeignKey(
        RawFile, on_delete=models.CASCADE, db_column="rawfile_id", related_name="sea_trial_links"
    )

    class Meta:
        db_table = "references_seatrialreference_raw_files"
        unique_together = [("trial", "raw_file")]
        ordering = ["pk"]
        verbose_name = _("raw file of a sea trial")
        verbose_name_plural = _("raw files of sea trials")
