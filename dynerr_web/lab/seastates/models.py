"""Sea-state profiles (target motion spectra) and the bench programs synthesised from them.

A profile in use by a program, a run or a tolerance is frozen: a change makes a new version.
"""

from __future__ import annotations

from django.conf import settings
from django.core.exceptions import ValidationError
from django.db import models
from django.utils.translation import gettext_lazy as _

from analysis import profiles as aprofiles
from analysis import program as aprogram
from dynerr_web.lab.benches.models import Axis, Bench

# Fields that define what a profile *is*; they never change once the profile is used.
PROFILE_FROZEN_FIELDS = ("axis", "spectrum", "band_lo_hz", "band_hi_hz", "source", "params")


class SeaStateProfile(models.Model):
    audit_label = "seastates.seastateprofile"  # the label the audit trail stores (kept)

    class Source(models.TextChoices):
        SEA_TRIAL = "sea_trial", _("sea-trial record")
        PARAMETRIC = "parametric", _("parametric model")
        TABLE = "table", _("table")

    family = models.SlugField(
        _("profile family"), max_length=80, help_text=_("Versions of one profile share a family.")
    )
    version = models.PositiveIntegerField(_("version"), default=1)
    name = models.CharField(_("name"), max_length=160)
    axis = models.CharField(_("axis"), max_length=10, choices=Axis.choices)
    vessel = models.CharField(_("vessel"), max_length=160, blank=True)
    displacement_t = models.FloatField(_("displacement, t"), null=True, blank=True)
    source = models.CharField(_("source"), max_length=20, choices=Source.choices)
    params = models.JSONField(_("parameters"), default=dict, blank=True)
    # analysis.profiles.SeaStateProfile.to_dict(): f (Hz), G (deg²/Hz), and for a record
    # the raw curve beside the smoothed one.
    spectrum = models.JSONField(_("spectrum"))
    band_lo_hz = models.FloatField(_("band from, Hz"))
    band_hi_hz = models.FloatField(_("band to, Hz"))
    sigma_deg = models.FloatField(_("σ of the motion, °"))
    peak_hz = models.FloatField(_("peak frequency, Hz"), null=True, blank=True)
    supersedes = models.ForeignKey(
        "self", null=True, blank=True, on_delete=models.PROTECT, related_name="superseded_by"
    )
    created_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT, related_name="+"
    )
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        db_table = "seastates_seastateprofile"
        ordering = ["family", "-version"]
        constraints = [
            models.UniqueConstraint(fields=["family", "version"], name="uniq_profile_version"),
        ]
        verbose_name = _("sea-state profile")
        verbose_name_plural = _("sea-state profiles")

    def __str__(self) -> str:
        return f"{self.name} v{self.version}"

    def to_analysis(self) -> aprofiles.SeaStateProfile:
        """The :class:`analysis.profiles.SeaStateProfile` this stored profile holds (the one
        ORM → analysis adapter of a profile: runs, programs and sea trials use it)."""
        d = dict(self.spectrum)
        d.setdefault("name", self.name)
        d.setdefault("axis", self.axis)
        d.setdefault("band", [self.band_lo_hz, self.band_hi_hz])
        return aprofiles.SeaStateProfile.from_dict(d)

    def is_in_use(self) -> bool:
        return self.programs.exists() or self.bench_runs.exists() or self.tolerances.exists()

    def clean(self) -> None:
        if self.band_hi_hz <= self.band_lo_hz:
            raise ValidationError(
                {
                    "band_hi_hz": ValidationError(
                        _("The band must end above where it starts."), code="band_order"
                    )
                }
            )

    def save(self, *args, **kwargs):
        if self.pk and not self._state.adding:
            old = type(self).objects.filter(pk=self.pk).values(*PROFILE_FROZEN_FIELDS).first()
            changed = old and any(old[f] != getattr(self, f) for f in PROFILE_FROZEN_FIELDS)
            if changed and self.is_in_use():
                raise ValidationError(
                    _("This profile is in use and cannot be edited; make a new version."),
                    code="profile_in_use",
                )
        super().save(*args, **kwargs)


class BenchProgram(models.Model):
    """A reproducible polyharmonic motion: components from the profile and a seed."""

    audit_label = "seastates.benchprogram"  # the label the audit trail stores (kept)

    code = models.SlugField(_("program"), max_length=80, unique=True)
    profile = models.ForeignKey(
        SeaStateProfile,
        on_delete=models.PROTECT,
        related_name="programs",
        verbose_name=_("profile"),
    )
    bench = models.ForeignKey(
        Bench, on_delete=models.PROTECT, related_name="programs", verbose_name=_("bench")
    )
    seed = models.BigIntegerField(_("seed"))
    duration_s = models.FloatField(_("duration, s"))
    n_components = models.PositiveIntegerField(_("components"))
    scale = models.FloatField(_("amplitude scale"), default=1.0)
    # analysis.program.BenchProgram.to_dict(): frequencies, amplitudes, phases, limits used…
    program = models.JSONField(_("program"))
    limits = models.JSONField(_("bench limits"))
    alarm_db = models.FloatField(_("alarm band, ±dB"), default=aprogram.MOTION_ALARM_DB)
    abort_db = models.FloatField(_("abort band, ±dB"), default=aprogram.MOTION_ABORT_DB)
    sigma_deg = models.FloatField(_("σ of the motion, °"))
    notes = models.TextField(_("notes"), blank=True)
    created_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT, related_name="+"
    )
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        db_table = "seastates_benchprogram"
        ordering = ["-created_at"]
        verbose_name = _("bench program")
        verbose_name_plural = _("bench programs")

    def __str__(self) -> str:
        return self.code

    def to_analysis(self) -> aprogram.BenchProgram:
        """The :class:`analysis.program.BenchProgram` this stored program holds."""
        return aprogram.BenchProgram.from_dict(self.program)

    def save(self, *args, **kwargs):
        if self.pk and not self._state.adding and self.bench_runs.exists():
            raise ValidationError(
                _("A program that has been run cannot be edited."), code="program_in_use"
            )
        super().save(*args, **kwargs)
