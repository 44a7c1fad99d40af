"""Reads for sea-trial references."""

from __future__ import annotations

from django.db.models import Q, QuerySet

from dynerr_web.testing.benchruns.models import Status

from .models import SeaTrialReference

__all__ = ["sea_trial_for", "sea_trial_get", "sea_trial_list"]

_RELATED = (
    "device",
    "device_model",
    "device_model__device_type",
    "profile",
    "derived_profile",
    "created_by",
)


def sea_trial_list(*, filters: dict | None = None) -> QuerySet[SeaTrialReference]:
    """Trials, newest first (curves deferred). Filters: ``device_model``, ``device``,
    ``profile`` (ids), ``axis``, ``status``, ``q`` (name or vessel)."""
    f = filters or {}
    qs = SeaTrialReference.objects.select_related(*_RELATED).defer(
        "curves", "profile__spectrum", "derived_profile__spectrum"
    )
    for key in ("device_model", "device", "profile"):
        if f.get(key):
            qs = qs.filter(**{f"{key}_id": f[key]})
    for key in ("axis", "status"):
        if f.get(key):
            qs = qs.filter(**{key: f[key]})
    if f.get("q"):
        qs = qs.filter(Q(name__icontains=f["q"]) | Q(vessel__icontains=f["q"]))
    return qs.order_by("-trial_date", "-pk")


def sea_trial_get(*, reference_id: int) -> SeaTrialReference:
    return (
        SeaTrialReference.objects.select_related(*_RELATED)
        .prefetch_related("file_links__raw_file")
        .get(pk=reference_id)
    )


def sea_trial_for(*, device_model, profile) -> SeaTrialReference | None:
    """The finished sea trial to show beside a bench result of `device_model` under `profile`.

    A trial named for this profile (or any version of its family) comes first, then one whose
    derived profile is it; the most recent wins. None when there is none.
    """
    if device_model is None or profile is None:
        return None
    model_id = getattr(device_model, "pk", device_model)
    base = (
        SeaTrialReference.objects.select_related(*_RELATED)
        .defer("curves")
        .filter(device_model_id=model_id, status=Status.DONE)
    )
    family = getattr(profile, "family", None)
    for cond in (
        Q(profile=profile),
        Q(profile__family=family),
        Q(derived_profile=profile),
        Q(derived_profile__family=family),
    ):
        hit = base.filter(cond).order_by("-trial_date", "-pk").first()
        if hit is not None:
            return hit
    return None
