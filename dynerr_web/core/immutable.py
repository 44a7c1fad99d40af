"""The queryset of append-only models (raw files, analysis results).

Their ``save()`` and ``delete()`` refuse changes; the bulk paths of a QuerySet write rows
without calling either (and without the audit signals), so they are refused here too.
"""

from __future__ import annotations

from django.core.exceptions import ValidationError
from django.db import models
from django.utils.translation import gettext_lazy as _

__all__ = ["ImmutableQuerySet"]


class ImmutableQuerySet(models.QuerySet):
    """Refuses ``update()``, ``bulk_update()``, ``delete()`` and ``bulk_create()``: they write
    rows without ``save()`` / ``delete()`` (which refuse changes) and without the audit
    signals."""

    def update(self, **kwargs):
        raise ValidationError(
            _("%(model)s rows are kept unchanged; update() is refused.")
            % {"model": self.model._meta.verbose_name},
            code="immutable",
        )

    def bulk_update(self, objs, fields, batch_size=None):
        # Refused here, before bulk_update opens its transaction around update().
        return self.update()

    def delete(self):
        raise ValidationError(
            _("%(model)s rows are kept unchanged; delete() is refused.")
            % {"model": self.model._meta.verbose_name},
            code="immutable",
        )

    def bulk_create(self, objs, *args, **kwargs):
        raise ValidationError(
            _(
                "%(model)s rows are made one by one with save(), so each "
                "leaves an audit entry; bulk_create() is refused."
            )
            % {"model": self.model._meta.verbose_name},
            code="bulk_create_refused",
        )
