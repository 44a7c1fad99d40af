"""Writes for sea-state profiles and the bench programs synthesised from them.

A profile is the target motion spectrum of the spectral method (Gryazin & Belova 2025): the
one-sided PSD ``G(f)`` of the roll, pitch or yaw angle, deg²/Hz. A profile that a program, a run
or a tolerance uses is never edited: a change makes a new version that ``supersedes`` it.
"""

from __future__ import annotations

import math

import numpy as np
from django.core.exceptions import ValidationError
from django.db import transaction
from django.db.models import Max
from django.utils.text import slugify
from django.utils.translation import gettext as _

from analysis import profiles as aprofiles
from analysis import program as aprogram
from analysis.errors import AnalysisError
from dynerr_web.core.audit import audit_context
from dynerr_web.core.refusals import refusal_error
from dynerr_web.lab.benches.models import Bench
from dynerr_web.rawfiles.local import raw_file_local_path
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.rawfiles.uploads import Spool

from .models import BenchProgram, SeaStateProfile

__all__ = [
    "ON_EXCEED",
    "PARAMETRIC_KEYS",
    "PROGRAM_CSV_FS_HZ",
    "analysis_program",
    "profile_create_from_record",
    "profile_create_from_samples",
    "profile_create_from_table",
    "profile_create_from_trial",
    "profile_create_parametric",
    "profile_new_version",
    "profile_update",
    "program_create",
    "program_csv",
    "record_angle",
]

ON_EXCEED = ("error", "scale")
# What a parametric profile is made from (analysis.profiles.profile_parametric).
PARAMETRIC_KEYS = (
    "model",
    "hs_m",
    "tp_s",
    "gamma",
    "roll_period_s",
    "damping",
    "slope_coefficient",
)
_META_FIELDS = ("name", "vessel", "displacement_t")
_SOURCE = {
    "record": SeaStateProfile.Source.SEA_TRIAL,
    "parametric": SeaStateProfile.Source.PARAMETRIC,
    "table": SeaStateProfile.Source.TABLE,
}


def _analysis_error(err: AnalysisError, field: str | None = None) -> ValidationError:
    return ValidationError({field: refusal_error(err)}) if field else refusal_error(err)


def _band(band) -> tuple[float, float] | None:
    if band is None:
        return None
    try:
        lo, hi = (float(v) for v in band)
    except (TypeError, ValueError):
        raise ValidationError(
            {"band": ValidationError(_("A band is two frequencies in Hz."), code="band_malformed")}
        ) from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
        raise ValidationError(
            {"band": ValidationError(_("The band must satisfy 0 ≤ f1 < f2."), code="band_order")}
        )
    return lo, hi


def _family(family: str, name: str) -> str:
    slug = slugify(family or name)[:80]
    if not slug:
        raise ValidationError(
            {
                "family": ValidationError(
                    _("Give the profile a family (a short slug)."), code="family_required"
                )
            }
        )
    return slug


def _save(
    *,
    aprof,
    name: str,
    family: str,
    vessel: str,
    displacement_t: float | None,
    params: dict,
    user,
    supersedes: SeaStateProfile | None = None,
) -> SeaStateProfile:
    """Store an analysis profile as a new row (version 1 of a new family, or the next one)."""
    if supersedes is None:
        if SeaStateProfile.objects.filter(family=family).exists():
            raise ValidationError(
                {
                    "family": ValidationError(
                        _("Profile family %(f)s exists; make a new version of it instead.")
                        % {"f": family},
                        code="family_exists",
                    )
                }
            )
        version = 1
    else:
        top = SeaStateProfile.objects.filter(family=family).aggregate(v=Max("version"))["v"]
        version = (top or 0) + 1
    spectrum = aprof.to_dict()
    obj = SeaStateProfile(
        family=family,
        version=version,
        name=name or aprof.name,
        axis=aprof.axis,
        vessel=vessel or "",
        displacement_t=displacement_t,
        source=_SOURCE.get(aprof.source, SeaStateProfile.Source.TABLE),
        params=params,
        spectrum=spectrum,
        band_lo_hz=aprof.band[0],
        band_hi_hz=aprof.band[1],
        sigma_deg=aprof.sigma,
        peak_hz=aprof.peak_hz,
        supersedes=supersedes,
        created_by=user if getattr(user, "pk", None) else None,
    )
    with audit_context(actor=user):
        obj.full_clean()
        obj.save()
    return obj


def _parametric(*, axis: str, params: dict, band, name: str):
    kw = {k: params[k] for k in PARAMETRIC_KEYS if params.get(k) is not None}
    try:
        return aprofiles.profile_parametric(axis=axis, band=band, name=name or None, **kw)
    except AnalysisError as err:
        raise _analysis_error(err) from err
    except TypeError as err:  # a missing parameter
        raise refusal_error(err) from err


@transaction.atomic
def profile_create_parametric(
    *,
    name: str,
    family: str,
    axis: str,
    model: str,
    hs_m: float,
    tp_s: float,
    roll_period_s: float,
    damping: float,
    gamma: float = 3.3,
    slope_coefficient: float = 1.0,
    vessel: str = "",
    displacement_t: float | None = None,
    band=None,
    user,
) -> SeaStateProfile:
    """Profile from a wave spectrum (JONSWAP or Pierson–Moskowitz, `hs_m` m, `tp_s` s) times a
    one-degree-of-freedom hull response (natural period `roll_period_s` s, damping ratio).

    See :func:`analysis.profiles.profile_parametric` for the formula.
    """
    band = _band(band)
    params = {
        "model": model,
        "hs_m": float(hs_m),
        "tp_s": float(tp_s),
        "gamma": float(gamma),
        "roll_period_s": float(roll_period_s),
        "damping": float(damping),
        "slope_coefficient": float(slope_coefficient),
        "band": list(band) if band else None,
    }
    aprof = _parametric(axis=axis, params=params, band=band, name=name)
    return _save(
        aprof=aprof,
        name=name,
        family=_family(family, name),
        vessel=vessel,
        displacement_t=displacement_t,
        params=params,
        user=user,
    )


@transaction.atomic
def profile_create_from_table(
    *,
    name: str,
    family: str,
    axis: str,
    uploaded=None,
    f=None,
    G=None,
    band=None,
    vessel: str = "",
    displacement_t: float | None = None,
    user,
) -> SeaStateProfile:
    """Profile from a table of frequency (Hz) and PSD (deg²/Hz): an uploaded two-column CSV
    (:func:`analysis.profiles.read_profile_csv`) or the arrays `f`, `G`.

    Raises
    ------
    ValidationError
        With the reader's message (file, line) for a bad table.
    """
    band = _band(band)
    params: dict = {"band": list(band) if band else None}
    try:
        if uploaded is not None:
            with Spool() as spool:
                sp = spool.add(uploaded)
                aprof = aprofiles.read_profile_csv(sp.path, axis=axis, band=band, name=name)
            params.update(file=sp.name, sha256=sp.sha256)
        elif f is not None and G is not None:
            aprof = aprofiles.profile_from_table(
                np.asarray(f, dtype=float),
                np.asarray(G, dtype=float),
                axis=axis,
                band=band,
                name=name,
            )
        else:
            raise ValidationError(
                _("Upload a table file or give the f and G arrays."),
                code="table_or_arrays_required",
            )
    except AnalysisError as err:
        raise _analysis_error(err, "uploaded" if uploaded is not None else None) from err
    return _save(
        aprof=aprof,
        name=name,
        family=_family(family, name),
        vessel=vessel,
        displacement_t=displacement_t,
        params=params,
        user=user,
    )


def record_angle(path, *, axis: str):
    """The motion angle of a record, uniformly sampled: ``(x deg, fs Hz, channel name)``.

    The channel is roll or pitch for those axes and the heading for yaw (unwrapped across
    north); a CSV's ``reference`` column is used when the log has no named channel. Samples
    are put on a uniform grid at the record's mean rate by linear interpolation.
    """
    from analysis import readers

    quantity = "heading" if axis == "yaw" else axis
    rec = readers.read_log(path)
    ch = rec.channels.get(quantity) or rec.channels.get("reference")
    if ch is None:
        raise AnalysisError(
            f"{rec.source}: no {quantity} channel (found {', '.join(rec.channels) or 'none'})"
        )
    t = np.asarray(ch.t, dtype=float)
    v = np.asarray(ch.values, dtype=float)
    if quantity == "heading":
        v = np.unwrap(v, period=360.0)
    if t.size < 8:
        raise AnalysisError(
            f"{rec.source}: {t.size} samples of {quantity}; a profile needs many more"
        )
    fs = (t.size - 1) / (t[-1] - t[0])
    grid = t[0] + np.arange(t.size) / fs
    return np.interp(grid, t, v), float(fs), ch.name


def profile_create_from_samples(
    *,
    name: str,
    family: str,
    axis: str,
    x,
    fs: float,
    band=None,
    smoothing: str = "log",
    vessel: str = "",
    displacement_t: float | None = None,
    params: dict | None = None,
    user,
) -> SeaStateProfile:
    """Profile from uniformly sampled angle `x` (deg) at `fs` (Hz): Welch, smoothed keeping the
    variance (:func:`analysis.profiles.profile_from_record`). Yaw (heading) records are
    detrended linearly so the ship's course change does not count as motion.
    """
    band = _band(band)
    try:
        aprof = aprofiles.profile_from_record(
            x,
            fs,
            axis=axis,
            band=band,
            smoothing=smoothing,
            name=name,
            detrend="linear" if axis == "yaw" else "constant",
        )
    except AnalysisError as err:
        raise _analysis_error(err) from err
    params = {
        **(params or {}),
        "fs_hz": float(fs),
        "smoothing": smoothing,
        "band": list(band) if band else None,
    }
    with transaction.atomic():
        return _save(
            aprof=aprof,
            name=name,
            family=_family(family, name),
            vessel=vessel,
            displacement_t=displacement_t,
            params=params,
            user=user,
        )


def profile_create_from_trial(
    *, trial, name: str, family: str, user, band=None, smoothing: str = "log"
) -> SeaStateProfile:
    """A sea-state profile from a sea trial's reference channel (the ship's real motion).

    Welch's PSD of the reference angle, smoothed keeping its variance
    (:func:`analysis.profiles.profile_from_record`); the trial records it as its derived
    profile. ``trial`` is a ``SeaTrialReference`` (``testing``), reached through the
    ``sea_trials`` relation it declares on the profile: its ``file_links`` (raw-file links
    by role), ``axis``, ``vessel``, ``displacement_t`` and ``derived_profile`` are read here.

    Raises
    ------
    ValidationError
        Code ``sea_trial_incomplete`` without its reference log; the reader's refusal when the
        log has no usable channel for the trial's axis.
    """
    trial = type(trial).objects.prefetch_related("file_links__raw_file").get(pk=trial.pk)
    links = {link.file_role: link for link in trial.file_links.all()}
    if not {RawFile.Role.DEVICE_LOG, RawFile.Role.REFERENCE_LOG} <= set(links):
        # A trial without both of its logs (made outside the upload service) is refused with a
        # code, not a 500.
        raise ValidationError(
            _("Sea trial %(pk)s lacks its device or reference log; upload the trial again.")
            % {"pk": trial.pk},
            code="sea_trial_incomplete",
        )
    ref_link = links[RawFile.Role.REFERENCE_LOG]
    ref_raw = ref_link.raw_file
    try:
        with raw_file_local_path(ref_raw, name=ref_link.name) as path:
            x, fs, channel = record_angle(path, axis=trial.axis)
    except AnalysisError as err:
        raise refusal_error(err) from err
    with transaction.atomic(), audit_context(actor=user):
        profile = profile_create_from_samples(
            name=name,
            family=family,
            axis=trial.axis,
            x=x,
            fs=fs,
            band=band,
            smoothing=smoothing,
            vessel=trial.vessel,
            displacement_t=trial.displacement_t,
            params={
                "sea_trial_id": trial.pk,
                "file": ref_link.name,
                "sha256": ref_raw.sha256,
                "channel": channel,
            },
            user=user,
        )
        trial = type(trial).objects.select_for_update().get(pk=trial.pk)
        trial.derived_profile = profile
        trial.save(update_fields=["derived_profile"])
    return profile


def profile_create_from_record(
    *,
    name: str,
    family: str,
    axis: str,
    uploaded=None,
    sea_trial=None,
    band=None,
    smoothing: str = "log",
    vessel: str = "",
    displacement_t: float | None = None,
    user,
) -> SeaStateProfile:
    """Profile from a sea-trial record of the motion angle (Welch, smoothed keeping the area).

    Parameters
    ----------
    uploaded : UploadedFile, optional
        A log (CSV or NMEA) holding the angle (roll, pitch, or heading for yaw).
    sea_trial : SeaTrialReference, optional
        Use the reference-instrument log of this trial instead
        (:func:`profile_create_from_trial`).

    Raises
    ------
    ValidationError
        The reader's message for a bad file.
    """
    if sea_trial is not None:
        return profile_create_from_trial(
            trial=sea_trial, name=name, family=family, user=user, band=band, smoothing=smoothing
        )
    if uploaded is None:
        raise ValidationError(
            _("Upload a record or choose a sea trial."), code="record_or_trial_required"
        )
    with Spool() as spool:
        sp = spool.add(uploaded)
        try:
            x, fs, channel = record_angle(sp.path, axis=axis)
        except AnalysisError as err:
            raise _analysis_error(err, "uploaded") from err
    return profile_create_from_samples(
        name=name,
        family=family,
        axis=axis,
        x=x,
        fs=fs,
        band=band,
        smoothing=smoothing,
        vessel=vessel,
        displacement_t=displacement_t,
        params={"file": sp.name, "sha256": sp.sha256, "channel": channel},
        user=user,
    )


def _rebuild(profile: SeaStateProfile, changes: dict):
    """The analysis profile after `changes` (parametric inputs or the band)."""
    band = _band(changes["band"]) if "band" in changes else None
    if profile.source == SeaStateProfile.Source.PARAMETRIC:
        params = {**profile.params, **{k: changes[k] for k in PARAMETRIC_KEYS if k in changes}}
        if band is None and params.get("band"):
            band = tuple(params["band"])
        params["band"] = list(band) if band else None
        return _parametric(
            axis=profile.axis, params=params, band=band, name=changes.get("name", profile.name)
        ), params
    spectrum = dict(profile.spectrum)
    if band is not None:
        spectrum["band"] = list(band)
    try:
        aprof = aprofiles.SeaStateProfile.from_dict(spectrum)
    except AnalysisError as err:
        raise _analysis_error(err, "band") from err
    return aprof, {**profile.params, "band": list(band) if band else profile.params.get("band")}


_CHANGEABLE = set(_META_FIELDS) | set(PARAMETRIC_KEYS) | {"band"}


def _check_changes(changes: dict) -> None:
    unknown = set(changes) - _CHANGEABLE
    if unknown:
        raise ValidationError(
            _("These profile fields cannot be changed: %(f)s.") % {"f": ", ".join(sorted(unknown))},
            code="not_editable",
        )


@transaction.atomic
def profile_new_version(*, profile: SeaStateProfile, user, **changes) -> SeaStateProfile:
    """A new version of `profile` with `changes`; the old one stays as it was.

    `changes` may hold ``name``, ``vessel``, ``displacement_t``, ``band`` and, for a parametric
    profile, its inputs (``hs_m``, ``tp_s``, ``roll_period_s``, ``damping``…).
    """
    _check_changes(changes)
    profile = SeaStateProfile.objects.select_for_update().get(pk=profile.pk)
    if profile.source != SeaStateProfile.Source.PARAMETRIC and set(changes) & set(PARAMETRIC_KEYS):
        raise ValidationError(
            _("Only a parametric profile has model parameters."), code="not_parametric"
        )
    aprof, params = _rebuild(profile, changes)
    return _save(
        aprof=aprof,
        name=changes.get("name", profile.name),
        family=profile.family,
        vessel=changes.get("vessel", profile.vessel),
        displacement_t=changes.get("displacement_t", profile.displacement_t),
        params=params,
        user=user,
        supersedes=profile,
    )


@transaction.atomic
def profile_update(*, profile: SeaStateProfile, user, **changes) -> SeaStateProfile:
    """Edit a profile in place: its name, vessel and displacement always; its spectrum (band,
    parametric inputs) only while nothing uses it.

    Raises
    ------
    ValidationError
        When the spectrum of a profile in use would change: make a new version
        (:func:`profile_new_version`).
    """
    _check_changes(changes)
    profile = SeaStateProfile.objects.select_for_update().get(pk=profile.pk)
    defining = set(changes) - set(_META_FIELDS)
    if defining:
        if profile.is_in_use():
            raise ValidationError(
                _("This profile is in use and cannot be edited; make a new version."),
                code="profile_in_use",
            )
        aprof, params = _rebuild(profile, changes)
        profile.spectrum = aprof.to_dict()
        profile.params = params
        profile.band_lo_hz, profile.band_hi_hz = aprof.band
        profile.sigma_deg = aprof.sigma
        profile.peak_hz = aprof.peak_hz
    for key in set(changes) & set(_META_FIELDS):
        setattr(profile, key, changes[key])
    with audit_context(actor=user):
        profile.full_clean()
        profile.save()
    return profile


# ---- bench programs ---------------------------------------------------------------------------


def analysis_program(program: BenchProgram) -> aprogram.BenchProgram:
    """The :class:`analysis.program.BenchProgram` a stored program holds
    (:meth:`BenchProgram.to_analysis`)."""
    return program.to_analysis()


def _program_code(profile: SeaStateProfile, bench: Bench, seed: int) -> str:
    base = slugify(f"{profile.family}-v{profile.version}-{bench.code}-s{seed}")[:70]
    code, k = base, 1
    while BenchProgram.objects.filter(code=code).exists():
        k += 1
        code = f"{base}-{k}"
    return code


@transaction.atomic
def program_create(
    *,
    profile: SeaStateProfile,
    bench: Bench,
    seed: int,
    duration_s: float = 900.0,
    n_components: int | None = None,
    on_exceed: str = "error",
    alarm_db: float = aprogram.MOTION_ALARM_DB,
    abort_db: float = aprogram.MOTION_ABORT_DB,
    user,
    code: str | None = None,
    notes: str = "",
) -> BenchProgram:
    """Synthesize a reproducible polyharmonic bench program for `profile` within `bench`'s limits.

    Components ``A_i = √(2·G(f_i)·Δf_i)`` with phases from `seed`
    (:func:`analysis.program.synthesize_program`).

    Parameters
    ----------
    on_exceed : {"error", "scale"}
        When the motion would exceed a bench limit: refuse, or scale the amplitudes down.

    Raises
    ------
    ValidationError
        The :class:`~analysis.errors.BenchLimitError` message (which limit, its value, the
        value asked for), or inconsistent arguments.
    """
    if on_exceed not in ON_EXCEED:
        raise ValidationError(
            {"on_exceed": ValidationError(_("Choose error or scale."), code="invalid_choice")}
        )
    if not 0 < alarm_db < abort_db:
        raise ValidationError(
            {
                "abort_db": ValidationError(
                    _("The abort band must be wider than the alarm band (0 < alarm < abort)."),
                    code="abort_band_too_narrow",
                )
            }
        )
    if duration_s <= 0:
        raise ValidationError(
            {
                "duration_s": ValidationError(
                    _("The duration must be positive."), code="not_positive"
                )
            }
        )
    if bench.axis != profile.axis and not {bench.axis, profile.axis} <= {"roll", "pitch"}:
        raise ValidationError(
            {
                "bench": ValidationError(
                    _("Bench %(b)s turns about %(ba)s; the profile is for %(pa)s.")
                    % {"b": bench.code, "ba": bench.axis, "pa": profile.axis},
                    code="bench_axis_mismatch",
                )
            }
        )
    try:
        prog = aprogram.synthesize_program(
            profile.to_analysis(),
            limits=bench.limits(),
            seed=int(seed),
            n_components=None if n_components is None else int(n_components),
            duration_s=float(duration_s),
            on_exceed=on_exceed,
        )
    except AnalysisError as err:
        raise _analysis_error(err) from err
    data = prog.to_dict()
    obj = BenchProgram(
        code=code or _program_code(profile, bench, int(seed)),
        profile=profile,
        bench=bench,
        seed=int(seed),
        duration_s=float(duration_s),
        n_components=prog.n_components,
        scale=float(prog.scale),
        program=data,
        limits=bench.limits_dict(),
        alarm_db=float(alarm_db),
        abort_db=float(abort_db),
        sigma_deg=float(prog.sigma),
        notes=notes,
        created_by=user if getattr(user, "pk", None) else None,
    )
    with audit_context(actor=user):
        obj.full_clean()
        obj.save()
    return obj


PROGRAM_CSV_FS_HZ = 50.0


def program_csv(*, program: BenchProgram, fs_hz: float = PROGRAM_CSV_FS_HZ) -> str:
    """The time table for the bench controller (``t_s,angle_deg,rate_dps`` at `fs_hz` Hz over
    one period), regenerated from the stored components: the same program gives the same file.
    """
    if not fs_hz > 2 * (program.bench.f_max_hz or 0):
        raise ValidationError(
            {
                "fs_hz": ValidationError(
                    _("The table rate must exceed twice the bench's highest frequency."),
                    code="table_rate_too_low",
                )
            }
        )
    return analysis_program(program).to_csv(float(fs_hz))
