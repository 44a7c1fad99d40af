"""Tolerances with their decision rules, and the certificates issued against them.

An issued certificate never changes (service and database both refuse); a correction revokes
it with a reason and issues a replacement that names it (ISO/IEC 17025 §7.8.8).
"""

from __future__ import annotations

import datetime as dt

from django.conf import settings
from django.core.exceptions import ValidationError
from django.db import models
from django.db.models import Q
from django.urls import reverse
from django.utils import timezone
from django.utils.translation import gettext_lazy as _

from dynerr_web.core.contentmac import content_mac, content_mac_ok
from dynerr_web.core.immutable import ImmutableQuerySet
from dynerr_web.lab.seastates.models import SeaStateProfile
from dynerr_web.lab.standards.models import ReferenceStandard
from dynerr_web.registry.models import DeviceModel
from dynerr_web.testing.benchruns.models import BenchRun


class DecisionRule(models.TextChoices):
    SIMPLE = "simple", _("simple acceptance (ILAC-G8 §4.2.1)")
    GUARDED = "guarded", _("guarded acceptance, w = U (ILAC-G8 §4.2.2)")
    NON_BINARY = "non_binary", _("non-binary: pass / conditional pass / conditional fail / fail")


class Verdict(models.TextChoices):
    PASS = "pass", _("Pass")
    CONDITIONAL_PASS = "conditional_pass", _("Conditional pass")
    CONDITIONAL_FAIL = "conditional_fail", _("Conditional fail")
    FAIL = "fail", _("Fail")


class Tolerance(models.Model):
    audit_label = "certificates.tolerance"  # the label the audit trail stores (kept)

    device_model = models.ForeignKey(
        DeviceModel,
        on_delete=models.PROTECT,
        related_name="tolerances",
        verbose_name=_("device model"),
    )
    profile = models.ForeignKey(
        SeaStateProfile,
        on_delete=models.PROTECT,
        related_name="tolerances",
        verbose_name=_("profile"),
    )
    name = models.CharField(_("name"), max_length=160)
    preset = models.CharField(_("preset"), max_length=60, blank=True)
    source_clause = models.CharField(_("source clause"), max_length=300, blank=True)
    sigma_limit_deg = models.FloatField(
        _("σ limit, °"), help_text=_("The limit L that k·σ is compared with (k below).")
    )
    mean_limit_deg = models.FloatField(_("|mean| limit, °"), null=True, blank=True)
    band_lo_hz = models.FloatField(_("band from, Hz"), null=True, blank=True)
    band_hi_hz = models.FloatField(_("band to, Hz"), null=True, blank=True)
    band_sigma_limit_deg = models.FloatField(_("σ limit in band, °"), null=True, blank=True)
    # How a limit stated as an amplitude is compared with σ: the limit applies to k·σ.
    sigma_factor = models.FloatField(_("k (limit applies to k·σ)"), default=1.0)
    comparison_note = models.CharField(_("how σ is compared"), max_length=500, blank=True)
    decision_rule = models.CharField(
        _("decision rule"), max_length=20, choices=DecisionRule.choices, default=DecisionRule.SIMPLE
    )
    active = models.BooleanField(default=True)
    created_at = models.DateTimeField(auto_now_add=True)
    # When the limits and the decision rule were last set: they must be fixed before the run
    # is recorded (ILAC-G8), so certification compares this with the run's creation. Retiring
    # or renaming does not move it.
    fixed_at = models.DateTimeField(
        _("limits and rule fixed at"), default=timezone.now, editable=False
    )

    class Meta:
        db_table = "certificates_tolerance"
        ordering = ["device_model", "profile", "name"]
        indexes = [models.Index(fields=["device_model", "profile"])]
        verbose_name = _("tolerance")
        verbose_name_plural = _("tolerances")

    def __str__(self) -> str:
        k = "" if self.sigma_factor == 1 else f"{self.sigma_factor:.3g}·"
        return f"{self.name}: {k}σ ≤ {self.sigma_limit_deg:g}°"

    def clean(self) -> None:
        errors = {}
        if not (self.sigma_limit_deg and self.sigma_limit_deg > 0):
            errors["sigma_limit_deg"] = _("The limit must be positive.")
        if not (self.sigma_factor and self.sigma_factor > 0):
            errors["sigma_factor"] = _("k must be positive.")
        if self.mean_limit_deg is not None and not self.mean_limit_deg > 0:
            errors["mean_limit_deg"] = _("The limit must be positive.")
        if self.band_sigma_limit_deg is not None:
            if not self.band_sigma_limit_deg > 0:
                errors["band_sigma_limit_deg"] = _("The limit must be positive.")
            if self.band_lo_hz is None or self.band_lo_hz < 0:
                errors["band_lo_hz"] = _("A band limit needs the band's lower edge (≥ 0 Hz).")
        elif self.band_lo_hz is not None or self.band_hi_hz is not None:
            errors["band_sigma_limit_deg"] = _("A band needs its σ limit.")
        if (
            self.band_lo_hz is not None
            and self.band_hi_hz is not None
            and self.band_hi_hz <= self.band_lo_hz
        ):
            errors["band_hi_hz"] = _("The band must end above where it starts.")
        if errors:
            raise ValidationError(errors)

    def is_in_use(self) -> bool:
        return self.certificates.exclude(state=Certificate.State.DISCARDED).exists()

    def save(self, *args, **kwargs):
        if self.pk and not self._state.adding:
            old = type(self).objects.filter(pk=self.pk).values(*TOLERANCE_FROZEN_FIELDS).first()
            changed = {f for f in TOLERANCE_FROZEN_FIELDS if old and old[f] != getattr(self, f)}
            if changed and self.is_in_use():
                raise ValidationError(
                    _(
                        "This tolerance is named on a certificate and "
                        "cannot be changed; make a new one."
                    ),
                    code="tolerance_in_use",
                )
            if changed - {"name"}:
                self.fixed_at = timezone.now()
                if kwargs.get("update_fields") is not None:
                    kwargs["update_fields"] = {*kwargs["update_fields"], "fixed_at"}
        super().save(*args, **kwargs)


# What a tolerance *is*; frozen once a certificate names it.
TOLERANCE_FROZEN_FIELDS = (
    "device_model_id",
    "profile_id",
    "name",
    "preset",
    "source_clause",
    "sigma_limit_deg",
    "mean_limit_deg",
    "band_lo_hz",
    "band_hi_hz",
    "band_sigma_limit_deg",
    "sigma_factor",
    "comparison_note",
    "decision_rule",
)


class CertificateCounter(models.Model):
    """Last number issued in a year; rows are locked while a number is taken (gap-free)."""

    audit_label = "certificates.certificatecounter"  # the label the audit trail stores (kept)

    year = models.PositiveIntegerField(primary_key=True)
    last = models.PositiveIntegerField(default=0)

    class Meta:
        db_table = "certificates_certificatecounter"
        verbose_name = _("certificate counter")
        verbose_name_plural = _("certificate counters")

    def __str__(self) -> str:
        return f"{self.year}: {self.last}"


class ImmutableCertificateError(ValidationError):
    """An issued or revoked certificate was about to change (other than being revoked)."""


#: The only columns an issued certificate may change, and only once, to become revoked (its
#: standing and the MAC of its standing, ``state_mac``).
REVOKE_COLUMNS = ("state", "revoked_at", "revoked_by_id", "revoke_reason", "state_mac")


class Certificate(models.Model):
    audit_label = "certificates.certificate"  # the label the audit trail stores (kept)

    class State(models.TextChoices):
        DRAFT = "draft", _("prepared, awaiting review")
        ISSUED = "issued", _("issued")
        REVOKED = "revoked", _("revoked")
        DISCARDED = "discarded", _("discarded draft")

    run = models.ForeignKey(BenchRun, on_delete=models.PROTECT, related_name="certificates")
    tolerance = models.ForeignKey(Tolerance, on_delete=models.PROTECT, related_name="certificates")
    state = models.CharField(
        max_length=10, choices=State.choices, default=State.DRAFT, db_index=True
    )
    number = models.CharField(max_length=20, unique=True, null=True, blank=True)
    year = models.PositiveIntegerField(null=True, blank=True)
    seq = models.PositiveIntegerField(null=True, blank=True)
    verdict = models.CharField(max_length=20, choices=Verdict.choices, blank=True, db_index=True)
    decision = models.JSONField(default=dict, blank=True)  # rule, limit, U, guard band, risk
    figures = models.JSONField(default=dict, blank=True)  # every number printed, frozen
    remarks = models.TextField(blank=True)
    prepared_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.PROTECT, related_name="+"
    )
    prepared_at = models.DateTimeField(auto_now_add=True)
    signed_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT, related_name="+"
    )
    signed_name = models.CharField(max_length=200, blank=True)
    signed_at = models.DateTimeField(null=True, blank=True)
    signature_meaning = models.CharField(max_length=40, blank=True)
    # sha256 of the record (number, run, result, figures, decision, signer, time, meaning):
    # printed on the PDF.
    record_sha256 = models.CharField(max_length=64, blank=True)
    # sha256 over the record hash and the PDF hash: binds the signature to this record.
    signature_hash = models.CharField(max_length=64, blank=True)
    # SHA-256 fingerprint of the lab certificate that signed the PDF (PAdES).
    signing_cert_sha256 = models.CharField(max_length=64, blank=True)
    issued_at = models.DateTimeField(null=True, blank=True)
    pdf = models.FileField(upload_to="certificates/%Y/", max_length=300, blank=True)
    pdf_sha256 = models.CharField(max_length=64, blank=True, db_index=True)
    # HMAC of the number, record, PDF and signature hashes under a key the database never
    # holds (core.contentmac), written when it is issued: a record rewritten with recomputed
    # plain hashes fails it. Filled for older certificates by migration certificates 0005.
    content_mac = models.CharField(max_length=64, blank=True, default="")
    # HMAC of the number and the standing (state, revoked_at, revoked_by, revoke_reason)
    # under the same key, written at issue and again at revocation: a revoked certificate
    # turned back into "issued" (or its reason rewritten) by whoever can lift the triggers
    # fails it. Filled for older certificates by migration certificates 0006.
    state_mac = models.CharField(max_length=64, blank=True, default="")
    supersedes = models.OneToOneField(
        "self", null=True, blank=True, on_delete=models.PROTECT, related_name="superseded_by"
    )
    revoked_at = models.DateTimeField(null=True, blank=True)
    revoked_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT, related_name="+"
    )
    revoke_reason = models.TextField(blank=True)

    class Meta:
        db_table = "certificates_certificate"
        ordering = ["-issued_at", "-prepared_at"]
        constraints = [
            models.UniqueConstraint(fields=["year", "seq"], name="uniq_cert_year_seq"),
            # One valid certificate per run; a correction revokes it first.
            models.UniqueConstraint(
                fields=["run"], condition=Q(state="issued"), name="uniq_issued_cert_per_run"
            ),
            models.CheckConstraint(
                condition=Q(state__in=["draft", "discarded"])
                | (
                    Q(number__isnull=False)
                    & Q(seq__isnull=False)
                    & Q(signed_at__isnull=False)
                    & ~Q(pdf_sha256="")
                    & ~Q(signature_hash="")
                ),
                name="cert_issued_is_complete",
            ),
            models.CheckConstraint(
                condition=~Q(state="revoked")
                | (Q(revoked_at__isnull=False) & ~Q(revoke_reason="")),
                name="cert_revoked_has_reason",
            ),
        ]
        indexes = [models.Index(fields=["run", "state"])]
        verbose_name = _("certificate")
        verbose_name_plural = _("certificates")

    def __str__(self) -> str:
        return self.number or f"draft {self.pk}"

    def event_payload(self) -> tuple[str, dict]:
        """``("certificate", data)``: the object of an event about it (``core.events``)."""
        site = settings.SITE_URL.rstrip("/")
        return "certificate", {
            "id": self.pk,
            "number": self.number,
            "state": self.state,
            "run": self.run_id,
            "verdict": self.verdict or None,
            "device": str(self.run.device),
            "url": site + reverse("certificates:certificate_detail", args=[self.pk]),
        }

    @property
    def is_final(self) -> bool:
        """Issued or revoked: the record and its PDF never change."""
        return self.state in (self.State.ISSUED, self.State.REVOKED)

    def verify_url(self) -> str:
        from django.urls import reverse

        if not self.number:
            return ""
        return settings.SITE_URL + reverse("certificates:verify", args=[self.number])

    MAC_KIND = "certificates.certificate"

    def mac_parts(self) -> tuple[str, ...]:
        return (
            f"number={self.number}",
            self.record_sha256,
            self.pdf_sha256,
            self.signature_hash,
        )

    def expected_mac(self) -> str:
        """The ``content_mac`` this certificate's number and hashes call for."""
        return content_mac(self.MAC_KIND, *self.mac_parts())

    def mac_ok(self) -> bool:
        return content_mac_ok(self.content_mac, self.MAC_KIND, *self.mac_parts())

    STATE_MAC_KIND = "certificates.certificate.state"

    def state_mac_parts(self) -> tuple[str, ...]:
        """The number and the standing, the free-text reason last (so no colon in it can
        shift another part); ``revoked_at`` in UTC, ISO 8601 with microseconds."""
        at = self.revoked_at
        return (
            f"number={self.number}",
            f"state={self.state}",
            f"revoked_at={'' if at is None else at.astimezone(dt.UTC).isoformat()}",
            f"revoked_by={'' if self.revoked_by_id is None else self.revoked_by_id}",
            f"reason={self.revoke_reason}",
        )

    def expected_state_mac(self) -> str:
        """The ``state_mac`` this certificate's number and standing call for."""
        return content_mac(self.STATE_MAC_KIND, *self.state_mac_parts())

    def state_mac_ok(self) -> bool:
        return content_mac_ok(self.state_mac, self.STATE_MAC_KIND, *self.state_mac_parts())

    def save(self, *args, **kwargs):
        if self.pk and not self._state.adding:
            old = type(self).objects.filter(pk=self.pk).first()
            if old is not None and old.is_final:
                changed = {
                    f.attname
                    for f in self._meta.concrete_fields
                    if getattr(old, f.attname) != getattr(self, f.attname)
                }
                revoking = (
                    old.state == self.State.ISSUED
                    and self.state == self.State.REVOKED
                    and changed <= set(REVOKE_COLUMNS)
                )
                if changed and not revoking:
                    raise ImmutableCertificateError(
                        _(
                            "Certificate %(n)s is %(s)s and cannot be changed (%(f)s); correct it "
                            "by revoking it and issuing a replacement."
                        )
                        % {
                            "n": old.number,
                            "s": old.get_state_display(),
                            "f": ", ".join(sorted(changed)),
                        }
                    )
        super().save(*args, **kwargs)

    def delete(self, *args, **kwargs):
        if self.is_final:
            raise ImmutableCertificateError(
                _("Certificate %(n)s is kept for ever; it can only be revoked.")
                % {"n": self.number}
            )
        return super().delete(*args, **kwargs)


class ImpactReview(models.Model):
    """The review of one certificate a reference found out of tolerance supported."""

    audit_label = "standards.impactreview"  # the label the audit trail stores (kept)

    class Decision(models.TextChoices):
        NO_EFFECT = "no_effect", _("no effect on the result")
        RETEST = "retest", _("re-test the device")
        REVOKE = "revoke", _("revoke the certificate")

    standard = models.ForeignKey(
        ReferenceStandard, on_delete=models.PROTECT, related_name="impact_reviews"
    )
    certificate = models.ForeignKey(
        Certificate, on_delete=models.PROTECT, related_name="impact_reviews"
    )
    out_of_tolerance_since = models.DateField()
    decision = models.CharField(_("decision"), max_length=12, choices=Decision.choices)
    reason = models.TextField(_("reason"))
    reviewer = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.PROTECT, related_name="+"
    )
    signed_name = models.CharField(max_length=200)
    signed_at = models.DateTimeField()

    class Meta:
        db_table = "standards_impactreview"
        ordering = ["-signed_at"]
        constraints = [
            models.UniqueConstraint(
                fields=["standard", "certificate", "out_of_tolerance_since"],
                name="uniq_impact_review",
            )
        ]
        verbose_name = _("impact review")
        verbose_name_plural = _("impact reviews")

    def __str__(self) -> str:
        return f"{self.standard_id} · {self.certificate_id} · {self.decision}"


class ValidationReport(models.Model):
    """One run of the validation pack on this installation (ISO/IEC 17025 §7.11.2), kept.

    ``manage.py validate_software`` runs the published reference cases and the installation
    checks, and stores the JSON report and its signed PDF here. Rows are append-only: a new
    validation is a new report. Certificates name the report in force when they are signed
    (``figures["validation"]``).
    """

    class Status(models.TextChoices):
        PASS = "pass", _("passed")
        FAIL = "fail", _("failed")
        INCOMPLETE = "incomplete", _("incomplete (cases skipped)")

    number = models.CharField(_("number"), max_length=20, unique=True)
    year = models.PositiveIntegerField()
    seq = models.PositiveIntegerField()
    ran_at = models.DateTimeField(_("ran at"))
    ran_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT, related_name="+"
    )
    ran_by_name = models.CharField(max_length=200, blank=True)
    variant = models.CharField(max_length=10, default="full")
    status = models.CharField(_("status"), max_length=12, choices=Status.choices)
    # SHA-256 over the software's identity (analysis and web source hashes, library versions):
    # a certificate signed under another identity names no report in force.
    software_sha256 = models.CharField(max_length=64, db_index=True)
    software = models.JSONField(default=dict)
    installation = models.JSONField(default=dict)
    seconds = models.FloatField(default=0.0)
    report_json = models.TextField()
    json_sha256 = models.CharField(max_length=64)
    pdf = models.FileField(upload_to="validation/%Y/", max_length=300)
    pdf_sha256 = models.CharField(max_length=64)
    signing_cert_sha256 = models.CharField(max_length=64, blank=True)
    # HMAC of the number and both hashes under a key the database never holds (core.contentmac).
    content_mac = models.CharField(max_length=64, blank=True, default="")

    objects = ImmutableQuerySet.as_manager()

    class Meta:
        ordering = ["-ran_at", "-seq"]
        constraints = [
            models.UniqueConstraint(fields=["year", "seq"], name="uniq_validation_year_seq")
        ]
        verbose_name = _("validation report")
        verbose_name_plural = _("validation reports")

    def __str__(self) -> str:
        return f"{self.number} ({self.status})"

    MAC_KIND = "certification.validationreport"

    def expected_mac(self) -> str:
        return content_mac(
            self.MAC_KIND, f"number={self.number}", self.json_sha256, self.pdf_sha256
        )

    def mac_ok(self) -> bool:
        return content_mac_ok(
            self.content_mac,
            self.MAC_KIND,
            f"number={self.number}",
            self.json_sha256,
            self.pdf_sha256,
        )

    def save(self, *args, **kwargs):
        if self.pk and not self._state.adding:
            raise ValidationError(_("Validation reports are kept unchanged."), code="immutable")
        self.content_mac = self.expected_mac()
        super().save(*args, **kwargs)

    def delete(self, *args, **kwargs):
        raise ValidationError(_("Validation reports are kept unchanged."), code="immutable")


class TypeTestReport(models.Model):
    """A device's signed type-test report as issued (issue 23 item 3), kept.

    Issued once from the record as it stands (:func:`..typetest_report.typetest_report_issue`):
    its number (``TT-<record>-<n>``), the content it prints (``content``, with its SHA-256),
    the signed PDF and its SHA-256; a download serves these bytes. Rows are append-only (the
    model and the database's triggers, :mod:`.dbguard`): after a new result a new report is
    issued, naming the one it ``supersedes``.
    """

    record = models.ForeignKey(
        "testing.TypeTestRecord",
        on_delete=models.PROTECT,
        related_name="reports",
        verbose_name=_("type-test record"),
    )
    seq = models.PositiveIntegerField(_("issue of the record"))
    number = models.CharField(_("number"), max_length=24, unique=True)
    issued_at = models.DateTimeField(_("issued at"))
    issued_by = models.ForeignKey(
        settings.AUTH_USER_MODEL,
        null=True,
        blank=True,
        on_delete=models.PROTECT,
        related_name="+",
        verbose_name=_("issued by"),
    )
    issued_by_name = models.CharField(_("issued by (name)"), max_length=200, blank=True)
    supersedes = models.OneToOneField(
        "self",
        null=True,
        blank=True,
        on_delete=models.PROTECT,
        related_name="superseded_by",
        verbose_name=_("supersedes"),
    )
    verdict = models.CharField(_("verdict"), max_length=20)
    content = models.JSONField(_("content printed"), default=list)
    content_sha256 = models.CharField(_("SHA-256 of the printed content"), max_length=64)
    pdf = models.FileField(_("PDF file"), upload_to="typetests/%Y/", max_length=300)
    pdf_sha256 = models.CharField(_("SHA-256 of the PDF"), max_length=64)
    signing_cert_sha256 = models.CharField(_("signing certificate SHA-256"), max_length=64)
    # HMAC of the number and both hashes under a key the database never holds (core.contentmac).
    content_mac = models.CharField(_("content MAC"), max_length=64, blank=True, default="")

    objects = ImmutableQuerySet.as_manager()

    class Meta:
        ordering = ["record", "-seq"]
        constraints = [
            models.UniqueConstraint(fields=["record", "seq"], name="uniq_typetest_report_seq")
        ]
        verbose_name = _("type-test report")
        verbose_name_plural = _("type-test reports")

    def __str__(self) -> str:
        return self.number

    MAC_KIND = "certification.typetestreport"

    def expected_mac(self) -> str:
        return content_mac(
            self.MAC_KIND, f"number={self.number}", self.content_sha256, self.pdf_sha256
        )

    def mac_ok(self) -> bool:
        return content_mac_ok(
            self.content_mac,
            self.MAC_KIND,
            f"number={self.number}",
            self.content_sha256,
            self.pdf_sha256,
        )

    def save(self, *args, **kwargs):
        if self.pk and not self._state.adding:
            raise ValidationError(_("Type-test reports are kept unchanged."), code="immutable")
        self.content_mac = self.expected_mac()
        super().save(*args, **kwargs)

    def delete(self, *args, **kwargs):
        raise ValidationError(_("Type-test reports are kept unchanged."), code="immutable")
