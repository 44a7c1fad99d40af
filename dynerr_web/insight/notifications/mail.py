"""The e-mail of an event, in the site's language (``LANGUAGE_CODE``)."""

from __future__ import annotations

from django.conf import settings
from django.utils import translation
from django.utils.translation import gettext as _

__all__ = ["event_message"]


def _subject(event: str, obj: dict) -> str:
    ref = obj.get("number") or f"#{obj.get('id')}"
    return {
        "run.done": _("Run %(ref)s analysed: %(device)s"),
        "run.failed": _("Run %(ref)s failed: %(device)s"),
        "run.verdict_certain": _("Live run %(ref)s: the verdict is certain (%(device)s)"),
        "certificate.draft": _("Certificate draft %(ref)s awaits your signature"),
        "certificate.issued": _("Certificate %(ref)s issued"),
        "certificate.revoked": _("Certificate %(ref)s revoked"),
    }[event] % {"ref": ref, "device": obj.get("device", "")}


def event_message(event: str, payload: dict, user) -> tuple[str, str]:
    lang = settings.LANGUAGE_CODE
    obj = payload.get("object", {})
    with translation.override(lang):
        subject = _subject(event, obj)
        body = _(
            "%(subject)s.\n\nOpen it: %(url)s\n\nYou receive this because you asked for "
            "these notifications in dynerr."
        ) % {"subject": subject, "url": obj.get("url", "")}
    return subject, body
