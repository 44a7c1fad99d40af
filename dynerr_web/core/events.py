"""Events: what a service announces when something happens, ``notify(event, obj)``.

A service in any context calls :func:`notify`; nothing happens unless its transaction
commits. Then :data:`event_committed` is sent (a Django signal, the one way a lower context
speaks to ``insight``, which delivers webhooks and e-mails). The object announced gives its own
payload: ``obj.event_payload()`` → ``(object_type, data)``.
"""

from __future__ import annotations

from django.db import models, transaction
from django.dispatch import Signal
from django.utils.translation import gettext_lazy as _

__all__ = ["Event", "event_committed", "notify"]


class Event(models.TextChoices):
    RUN_DONE = "run.done", _("run analysed")
    RUN_FAILED = "run.failed", _("run failed")
    RUN_VERDICT_CERTAIN = "run.verdict_certain", _("live run verdict certain")
    DRAFT_AWAITING_SIGNATURE = "certificate.draft", _("draft awaiting signature")
    CERTIFICATE_ISSUED = "certificate.issued", _("certificate issued")
    CERTIFICATE_REVOKED = "certificate.revoked", _("certificate revoked")


#: Sent once the transaction that called :func:`notify` commits: ``sender`` the model,
#: ``event`` and ``pk`` as keywords. A receiver must not raise (the work is committed).
event_committed = Signal()


def notify(event: str, obj: models.Model) -> None:
    """Announce ``event`` about ``obj`` (a model with ``event_payload()``) once the current
    transaction commits.

    Raises
    ------
    ValueError
        ``event`` is not an :class:`Event`.
    """
    if event not in Event.values:
        raise ValueError(f"unknown event {event!r}")
    model, pk = type(obj), obj.pk
    transaction.on_commit(lambda: event_committed.send(sender=model, event=event, pk=pk))
