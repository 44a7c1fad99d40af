"""Keeping :class:`~dynerr_web.stats.models.CountingRun` exact.

:func:`refresh_devices` recomputes the rows of some devices from their runs and certificates
(the same rules as :func:`~dynerr_web.stats.selectors.counting_runs`); the signal handlers of
:func:`connect` call it whenever a run, a certificate or a device is saved or deleted, inside
the writer's transaction. :func:`rebuild` recomputes every row (after a bulk load, in the
migration that made the table, or to check the maintained rows: :func:`computed_rows`).
"""

from __future__ import annotations

from collections.abc import Iterable

from django.db import transaction
from django.db.models import OuterRef, Subquery
from django.db.models.signals import post_delete, post_save

from dynerr_web.benchruns.models import BenchRun, Status
from dynerr_web.certificates.models import Certificate
from dynerr_web.core.jobs import send_task_on_commit
from dynerr_web.devices.models import Device

from .models import CountingRun

__all__ = ["computed_rows", "connect", "rebuild", "refresh_devices"]

#: Columns compared by :func:`computed_rows` and written by :func:`refresh_devices`.
COLUMNS = ("run_id", "device_id", "device_model_id", "batch_id", "profile_id", "bench_id",
           "operator_id", "tested_at", "sigma_deg", "mean_deg", "certified",
           "certificate_verdict", "deciding")


def computed_rows(device_ids: Iterable[int] | None = None) -> list[tuple]:
    """The rows :class:`CountingRun` must hold for `device_ids` (all devices when None),
    computed from scratch, ordered by run id."""
    from .selectors import _counting_q  # the one definition of "counts"

    issued = Certificate.objects.filter(run=OuterRef("pk"), state=Certificate.State.ISSUED)
    qs = BenchRun.objects.filter(_counting_q()).order_by()
    if device_ids is not None:
        qs = qs.filter(device_id__in=list(device_ids))
    rows = qs.annotate(cert_verdict=Subquery(issued.values("verdict")[:1])).values_list(
        "id", "device_id", "device__device_model_id", "device__batch_id", "profile_id",
        "bench_id", "operator_id", "tested_at", "sigma_deg", "mean_deg", "cert_verdict")
    out = [(*r[:10], r[10] is not None, r[10] or "") for r in rows]
    # The deciding run of each device: certified first, then the latest (tested_at, id).
    best: dict[int, tuple] = {}
    for r in out:  # one pass over the runs of the devices asked for
        k = (r[10], r[7], r[0])
        if r[1] not in best or k > best[r[1]][0]:
            best[r[1]] = (k, r[0])
    deciding = {v[1] for v in best.values()}
    return sorted((*r, r[0] in deciding) for r in out)


def _write(rows: list[tuple]) -> None:
    CountingRun.objects.bulk_create(
        [CountingRun(**dict(zip(COLUMNS, r, strict=True))) for r in rows], batch_size=2000)


@transaction.atomic
def refresh_devices(device_ids: Iterable[int]) -> None:
    """Rewrite the :class:`CountingRun` rows of these devices from their runs."""
    ids = sorted({int(d) for d in device_ids if d is not None})
    if not ids:
        return
    CountingRun.objects.filter(device_id__in=ids).delete()
    _write(computed_rows(ids))


@transaction.atomic
def rebuild(chunk: int = 5000) -> int:
    """Recompute every row, `chunk` devices at a time; returns the rows written."""
    CountingRun.objects.all().delete()
    ids = list(Device.objects.order_by("pk").values_list("pk", flat=True))
    n = 0
    for lo in range(0, len(ids), chunk):  # chunks of devices, not statistics
        rows = computed_rows(ids[lo:lo + chunk])
        _write(rows)
        n += len(rows)
    return n


# Fixtures (``raw`` saves) are followed too: each refresh recomputes from the rows already
# there, so the order in which a fixture loads runs and certificates does not matter.


def _on_run(sender, instance, **kwargs):
    refresh_devices([instance.device_id])
    if kwargs.get("signal") is post_save and instance.status == Status.DONE:
        # After the commit, the run rules of the run's control chart (stats.tasks); best
        # effort like the analysis tasks: a broker that refuses it is logged.
        send_task_on_commit("stats", "control_rules_check", instance.pk)


def _on_certificate(sender, instance, **kwargs):
    refresh_devices(BenchRun.objects.filter(pk=instance.run_id)
                    .values_list("device_id", flat=True))


def _on_device(sender, instance, created=False, **kwargs):
    # A new device has no runs; a changed one may have a new model or batch.
    if not created:
        refresh_devices([instance.pk])


def connect() -> None:
    """Register the handlers (from ``StatsConfig.ready``)."""
    uid = "stats.maintenance"
    post_save.connect(_on_run, sender=BenchRun, dispatch_uid=f"{uid}.run.save")
    post_delete.connect(_on_run, sender=BenchRun, dispatch_uid=f"{uid}.run.delete")
    post_save.connect(_on_certificate, sender=Certificate, dispatch_uid=f"{uid}.cert.save")
    post_delete.connect(_on_certificate, sender=Certificate, dispatch_uid=f"{uid}.cert.delete")
    post_save.connect(_on_device, sender=Device, dispatch_uid=f"{uid}.device.save")
