"""A live run and its journal: every received chunk kept byte for byte, append-only.

The journal is the durable record of a stream: a chunk is committed before it is
acknowledged, so a listener, web or worker restart loses nothing that was acknowledged, and a
sender that lost the acknowledgement sends the same sequence number again (acknowledged once,
stored once). When the run is finished the chunks of each stream, in sequence order, are the
bytes of its raw log (:func:`~.services.live_run_finish`), stored like an upload.
"""

from __future__ import annotations

from django.conf import settings
from django.core.exceptions import ValidationError
from django.db import models
from django.urls import reverse
from django.utils.translation import gettext_lazy as _

from dynerr_web.core.immutable import ImmutableQuerySet
from dynerr_web.lab.benches.models import Bench
from dynerr_web.lab.seastates.models import BenchProgram, SeaStateProfile
from dynerr_web.registry.models import Device

from ..models import BenchRun

#: Gaps of a run's stream kept by place (``LiveRun.losses``); beyond, only counted.
MAX_LOSSES = 200


class LiveState(models.TextChoices):
    RECORDING = "recording", _("recording")
    FINISHED = "finished", _("finished")
    REFUSED = "refused", _("refused")


class Stream(models.TextChoices):
    """The two logs a run may have (the upload's ``log`` and ``bench_log``)."""

    LOG = "log", _("log")
    BENCH_LOG = "bench_log", _("bench log")


class Transport(models.TextChoices):
    HTTP = "http", "HTTP"
    UDP = "udp", "UDP"
    TCP = "tcp", "TCP"


class LiveRun(models.Model):
    """A bench run in progress: what it is (as an upload names it) and its stream's state.

    ``state`` is ``recording`` while chunks are accepted; ``finished`` once the journal became
    the :class:`~dynerr_web.testing.benchruns.models.BenchRun` ``run`` (queued for the normal
    analysis); ``refused`` when the recorded logs could not make a run (``error`` says why).
    ``source`` is the IEC 61162-450 source identifier (the tag block's ``s:``) whose UDP/TCP
    sentences are this run's ``log`` stream while it records (unique among recording runs).
    """

    audit_label = "benchruns.liverun"

    device = models.ForeignKey(
        Device, on_delete=models.PROTECT, related_name="live_runs", verbose_name=_("device")
    )
    bench = models.ForeignKey(
        Bench, on_delete=models.PROTECT, related_name="live_runs", verbose_name=_("bench")
    )
    program = models.ForeignKey(
        BenchProgram, null=True, blank=True, on_delete=models.PROTECT, related_name="live_runs"
    )
    profile = models.ForeignKey(
        SeaStateProfile, null=True, blank=True, on_delete=models.PROTECT, related_name="live_runs"
    )
    heading = models.BooleanField(default=False)
    params = models.JSONField(default=dict, blank=True)
    operator = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.PROTECT, related_name="live_runs"
    )
    source = models.CharField(_("stream source"), max_length=32, blank=True, default="")
    state = models.CharField(
        max_length=10, choices=LiveState.choices, default=LiveState.RECORDING, db_index=True
    )
    run = models.OneToOneField(
        BenchRun, null=True, blank=True, on_delete=models.PROTECT, related_name="live"
    )
    error = models.TextField(blank=True, default="")
    stopped_by = models.ForeignKey(
        settings.AUTH_USER_MODEL,
        verbose_name=_("stopped by"),
        null=True,
        blank=True,
        on_delete=models.PROTECT,
        related_name="+",
    )
    stopped_at = models.DateTimeField(_("stopped at"), null=True, blank=True)
    stop_reason = models.CharField(_("stop reason"), max_length=200, blank=True, default="")
    # Bytes after the last line end of the streams when the run stopped: a line cut by the
    # stop, kept in the journal but not in the run's log.
    cut_bytes = models.PositiveIntegerField(_("bytes cut by the stop"), default=0)
    # When the sequential rule first reported a certain verdict (run.verdict_certain sent).
    verdict = models.CharField(max_length=10, blank=True, default="")
    verdict_at = models.DateTimeField(_("verdict certain at"), null=True, blank=True)
    # The tolerance and the sequential design, fixed when the run was opened (before any
    # sample): limits, k, rule, planned duration, ``analysis.sequential.SequentialDesign``
    # as a dict and its fingerprint. Empty: no tolerance stated, the run goes its full length.
    decision = models.JSONField(
        _("sequential decision, fixed at the start"), default=dict, blank=True
    )
    # The sequential rule's look that made the verdict certain (LookState.to_dict()).
    sequential = models.JSONField(
        _("sequential state at the certain verdict"), default=dict, blank=True
    )
    # What the transport lost or repeated (the UDP/TCP listener, from the tag block's line
    # count ``n:`` per source): lines never received (a gap in n), repeats dropped (an n
    # already taken, so the journal holds each line once), lines that arrived out of order
    # and were put back in order, and where the gaps were (``losses``: the first
    # :data:`MAX_LOSSES` ``{"source", "after_n", "missing", "at"}``).
    lines_lost = models.PositiveIntegerField(_("lines lost in transport"), default=0)
    duplicates_dropped = models.PositiveIntegerField(_("repeated lines dropped"), default=0)
    lines_reordered = models.PositiveIntegerField(_("lines put back in order"), default=0)
    losses = models.JSONField(_("where lines were lost"), default=list, blank=True)
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        db_table = "benchruns_liverun"
        ordering = ["-created_at"]
        constraints = [
            models.UniqueConstraint(
                fields=["source"],
                condition=models.Q(state="recording") & ~models.Q(source=""),
                name="uniq_recording_source",
            )
        ]
        verbose_name = _("live run")
        verbose_name_plural = _("live runs")

    def __str__(self) -> str:
        return f"live run {self.pk} · {self.device}"

    def event_payload(self) -> tuple[str, dict]:
        """``("live_run", data)``: the object of an event about this live run."""
        site = settings.SITE_URL.rstrip("/")
        return "live_run", {
            "id": self.pk,
            "state": self.state,
            "verdict": self.verdict or None,
            "device": str(self.device),
            "device_serial": self.device.serial,
            "bench": self.bench.code,
            "source": self.source or None,
            "run": self.run_id,
            "url": site + reverse("benchruns:live_detail", args=[self.pk]),
        }


class LiveChunk(models.Model):
    """One received piece of a stream, as received (append-only: never changed or deleted).

    ``seq`` counts from 0 per run and stream, without holes: the journal is refused a gap,
    so the concatenation in ``seq`` order is the stream.
    """

    audit_label = "benchruns.livechunk"

    live = models.ForeignKey(
        LiveRun, on_delete=models.PROTECT, related_name="chunks", verbose_name=_("live run")
    )
    stream = models.CharField(
        _("stream"), max_length=10, choices=Stream.choices, default=Stream.LOG
    )
    seq = models.PositiveBigIntegerField()
    data = models.BinaryField(_("bytes received"))
    size = models.PositiveIntegerField()
    sha256 = models.CharField(max_length=64)
    transport = models.CharField(_("transport"), max_length=4, choices=Transport.choices)
    received_at = models.DateTimeField(_("received at"), auto_now_add=True)

    objects = ImmutableQuerySet.as_manager()

    class Meta:
        db_table = "benchruns_livechunk"
        ordering = ["live", "stream", "seq"]
        constraints = [
            models.UniqueConstraint(fields=["live", "stream", "seq"], name="uniq_live_chunk_seq")
        ]
        verbose_name = _("live chunk")
        verbose_name_plural = _("live chunks")

    def __str__(self) -> str:
        return f"live run {self.live_id} {self.stream} #{self.seq}"

    def save(self, *args, **kwargs):
        if self.pk and not self._state.adding:
            raise ValidationError(_("Live chunks are kept unchanged."), code="immutable")
        super().save(*args, **kwargs)

    def delete(self, *args, **kwargs):
        raise ValidationError(_("Live chunks are kept unchanged."), code="immutable")
