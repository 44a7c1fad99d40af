"""Reverse relations across the layers.

A lower app reads a higher app's rows through the reverse relation the higher model declares
(``device.bench_runs.all()``), never by importing the higher model. When a query needs the
model itself — a subquery, ``Exists``, a form's choices — :func:`reverse_model` names it
through the relation, so the lower app still imports nothing above it.
"""

from __future__ import annotations

from typing import Any, cast

from django.db import models

__all__ = ["reverse_model"]


def reverse_model(model: type[models.Model], relation: str) -> type[Any]:
    """The model at the far end of ``model``'s (reverse) relation ``relation``:
    ``reverse_model(Device, "bench_runs")`` is ``BenchRun``.

    Typed ``type[Any]``: the caller uses the far model's own manager and attributes, which
    the lower app cannot name; a relation always has its ``related_model`` once apps load."""
    return cast("type[Any]", model._meta.get_field(relation).related_model)
