"""Reads for sea-state profiles and bench programs."""

from __future__ import annotations

from django.db.models import Count, Max, OuterRef, Q, QuerySet, Subquery

from .models import BenchProgram, SeaStateProfile

__all__ = [
    "profile_get",
    "profile_latest",
    "profile_list",
    "profile_versions",
    "program_get",
    "program_list",
]


def profile_list(
    *, filters: dict | None = None, latest_only: bool = False, with_spectrum: bool = False
) -> QuerySet[SeaStateProfile]:
    """Profiles, newest version first within a family.

    Filters: ``axis``, ``source``, ``family``, ``q`` (name or vessel). `latest_only` keeps the
    newest version of each family. The spectrum JSON is deferred unless `with_spectrum`.
    """
    f = filters or {}
    qs = SeaStateProfile.objects.select_related("created_by", "supersedes").annotate(
        n_programs=Count("programs", distinct=True)
    )
    if not with_spectrum:
        qs = qs.defer("spectrum")
    for key in ("axis", "source", "family"):
        if f.get(key):
            qs = qs.filter(**{key: f[key]})
    if f.get("q"):
        qs = qs.filter(Q(name__icontains=f["q"]) | Q(vessel__icontains=f["q"]))
    if latest_only:
        top = (
            SeaStateProfile.objects.filter(family=OuterRef("family"))
            .values("family")
            .annotate(v=Max("version"))
            .values("v")
        )
        qs = qs.filter(version=Subquery(top))
    return qs.order_by("family", "-version")


def profile_get(*, profile_id: int) -> SeaStateProfile:
    return SeaStateProfile.objects.select_related("created_by", "supersedes").get(pk=profile_id)


def profile_versions(*, family: str) -> QuerySet[SeaStateProfile]:
    return SeaStateProfile.objects.filter(family=family).defer("spectrum").order_by("-version")


def profile_latest(*, family: str) -> SeaStateProfile | None:
    return SeaStateProfile.objects.filter(family=family).order_by("-version").first()


def program_list(*, filters: dict | None = None) -> QuerySet[BenchProgram]:
    """Programs with profile and bench (component arrays deferred).

    Filters: ``profile``, ``bench`` (ids), ``axis``.
    """
    f = filters or {}
    qs = BenchProgram.objects.select_related("profile", "bench", "created_by").defer(
        "program", "profile__spectrum"
    )
    for key in ("profile", "bench"):
        if f.get(key):
            qs = qs.filter(**{f"{key}_id": f[key]})
    if f.get("axis"):
        qs = qs.filter(profile__axis=f["axis"])
    return qs.order_by("-created_at")


def program_get(*, program_id: int) -> BenchProgram:
    return BenchProgram.objects.select_related("profile", "bench", "created_by").get(pk=program_id)
