"""Type-test plans (per device model), records (per device) and results (per planned test).

A :class:`TypeTestPlan` is the ordered list of the tests a device model's type test makes
(:class:`TypeTestPlanItem`: the test, its preset with the clause and edition it stands for,
the lab's own clause text and limits if any, the bench program). A :class:`TypeTestRecord`
collects one device's results; a :class:`TypeTestResult` holds the uploaded record(s) as raw
files (:class:`TypeTestRawFile`, stored under their SHA-256 as a run's), the analysis as
JSON (``schema`` :data:`RESULT_SCHEMA`) and the verdict, or the test's refusal.
"""

from __future__ import annotations

from django.conf import settings
from django.db import models
from django.utils.translation import gettext_lazy as _

from dynerr_web.rawfiles.models import RawFile, RawFileLink
from dynerr_web.registry.models import Device, DeviceModel

from .kinds import TestKind
from .wording import rate_band_text

__all__ = [
    "RESULT_SCHEMA",
    "ResultState",
    "TypeTestPlan",
    "TypeTestPlanItem",
    "TypeTestRawFile",
    "TypeTestRecord",
    "TypeTestResult",
]

#: Version of the JSON a result stores (``TypeTestResult.result``).
RESULT_SCHEMA = 1

RULES = [
    ("simple", _("simple acceptance")),
    ("guarded", _("guarded acceptance")),
    ("non_binary", _("non-binary statement")),
]


class TypeTestPlan(models.Model):
    """The type test of a device model: which tests, in which order, against which limits."""

    device_model = models.OneToOneField(
        DeviceModel,
        on_delete=models.PROTECT,
        related_name="type_test_plan",
        verbose_name=_("device model"),
    )
    name = models.CharField(_("name"), max_length=160)
    note = models.TextField(_("note"), blank=True, default="")
    created_by = models.ForeignKey(
        settings.AUTH_USER_MODEL,
        null=True,
        blank=True,
        on_delete=models.PROTECT,
        related_name="+",
        verbose_name=_("created by"),
    )
    created_at = models.DateTimeField(_("created at"), auto_now_add=True)

    class Meta:
        ordering = ["device_model"]
        verbose_name = _("type-test plan")
        verbose_name_plural = _("type-test plans")

    def __str__(self) -> str:
        return self.name


class TypeTestPlanItem(models.Model):
    """One planned test: its preset (clause and edition from :mod:`analysis.typetests.presets`),
    the lab's own clause and limits where it sets them, the parameters and the bench program."""

    plan = models.ForeignKey(
        TypeTestPlan, on_delete=models.CASCADE, related_name="items", verbose_name=_("plan")
    )
    position = models.PositiveSmallIntegerField(_("position"))
    test = models.CharField(_("test"), max_length=20, choices=TestKind.choices)
    preset = models.CharField(_("preset"), max_length=30)
    rule = models.CharField(_("decision rule"), max_length=12, choices=RULES, default="simple")
    # {quantity: limit} the lab applies instead of the preset's, with its own clause text.
    limit_overrides = models.JSONField(_("lab limits"), default=dict, blank=True)
    lab_clause = models.CharField(_("lab clause"), max_length=300, blank=True, default="")
    # rates_dps, latitude_deg, true_heading_deg, field_ut, power_cut_s, limit_s (kinds.KINDS)
    params = models.JSONField(_("parameters"), default=dict, blank=True)
    program = models.TextField(_("bench program"), blank=True, default="")

    class Meta:
        ordering = ["plan", "position"]
        constraints = [
            models.UniqueConstraint(fields=["plan", "position"], name="uniq_typetest_item_position")
        ]
        verbose_name = _("planned type test")
        verbose_name_plural = _("planned type tests")

    def __str__(self) -> str:
        return f"{self.position}. {self.get_test_display()} ({self.preset})"


class TypeTestRecord(models.Model):
    """One device's type test: the results of its model's plan."""

    device = models.OneToOneField(
        Device, on_delete=models.PROTECT, related_name="type_test_record", verbose_name=_("device")
    )
    plan = models.ForeignKey(
        TypeTestPlan, on_delete=models.PROTECT, related_name="records", verbose_name=_("plan")
    )
    created_by = models.ForeignKey(
        settings.AUTH_USER_MODEL,
        null=True,
        blank=True,
        on_delete=models.PROTECT,
        related_name="+",
        verbose_name=_("created by"),
    )
    created_at = models.DateTimeField(_("created at"), auto_now_add=True)

    class Meta:
        ordering = ["-created_at"]
        verbose_name = _("type-test record")
        verbose_name_plural = _("type-test records")

    def __str__(self) -> str:
        return f"{self.device} — {self.plan}"


class ResultState(models.TextChoices):
    DONE = "done", _("done")
    REFUSED = "refused", _("refused by the test")


class TypeTestResult(models.Model):
    """One planned test made on the device: its record(s), the analysis, the verdict.

    A later upload for the same item is a new result; the record's status shows the latest.
    A record the test cannot use (an unreadable file, or the test's own refusal: a turntable
    that never reached the plateau rate…) is refused at upload and leaves no result; ``state``
    ``refused`` with ``refusal_code`` is only read from results stored before that rule.
    """

    record = models.ForeignKey(
        TypeTestRecord, on_delete=models.CASCADE, related_name="results", verbose_name=_("record")
    )
    item = models.ForeignKey(
        TypeTestPlanItem,
        on_delete=models.PROTECT,
        related_name="results",
        verbose_name=_("planned test"),
    )
    state = models.CharField(_("state"), max_length=10, choices=ResultState.choices)
    verdict = models.CharField(_("verdict"), max_length=20, blank=True, default="")
    result = models.JSONField(_("result"), default=dict, blank=True)
    schema = models.PositiveSmallIntegerField(_("schema version"), default=RESULT_SCHEMA)
    refusal_code = models.CharField(_("refusal code"), max_length=40, blank=True, default="")
    refusal_message = models.TextField(_("refusal"), blank=True, default="")
    analysis_version = models.CharField(_("analysis version"), max_length=40, blank=True)
    raw_files: models.ManyToManyField[RawFile, TypeTestRawFile] = models.ManyToManyField(
        RawFile, through="TypeTestRawFile", related_name="type_test_results", blank=True
    )
    created_by = models.ForeignKey(
        settings.AUTH_USER_MODEL,
        null=True,
        blank=True,
        on_delete=models.PROTECT,
        related_name="+",
        verbose_name=_("uploaded by"),
    )
    created_at = models.DateTimeField(_("created at"), auto_now_add=True)

    class Meta:
        ordering = ["-created_at", "-pk"]
        verbose_name = _("type-test result")
        verbose_name_plural = _("type-test results")

    def __str__(self) -> str:
        return f"{self.item} — {self.verdict or self.state}"

    @property
    def checks(self) -> list[dict]:
        """The stored checks, each with ``band``: the rate band it was judged in (""
        for none, :func:`.wording.rate_band_text`)."""
        return [c | {"band": rate_band_text(c)} for c in (self.result or {}).get("checks") or []]

    @property
    def parts(self) -> list[dict]:
        """Each analysis result's dict (one per follow-up rate)."""
        return list((self.result or {}).get("parts") or [])

    @property
    def figure(self) -> dict:
        return dict((self.result or {}).get("figure") or {})


class TypeTestRawFile(RawFileLink):
    """A type-test result's raw file with the name and role it has there."""

    result = models.ForeignKey(TypeTestResult, on_delete=models.CASCADE, related_name="file_links")
    raw_file = models.ForeignKey(RawFile, on_delete=models.CASCADE, related_name="type_test_links")

    class Meta:
        unique_together = [("result", "raw_file")]
        ordering = ["pk"]
        verbose_name = _("raw file of a type-test result")
        verbose_name_plural = _("raw files of type-test results")
