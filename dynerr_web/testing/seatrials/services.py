"""Writes for sea-trial references: a device (or a device model) against a reference
instrument on a real ship, two logs on their own clocks, analysed by the same spectral method
as a bench run, and the sea-state profile derived from the reference channel.
"""

from __future__ import annotations

import datetime as dt
import logging

from django.core.exceptions import NON_FIELD_ERRORS, ValidationError
from django.urls import reverse
from django.utils.translation import gettext as _

import analysis
from analysis.errors import AnalysisError, OptionError
from analysis.estimators import DEFAULT_ESTIMATOR, ESTIMATORS
from analysis.options import AnalysisOptions
from analysis.spectral import evaluate_pair
from dynerr_web.core import idempotency
from dynerr_web.core.audit import audit_context
from dynerr_web.core.jobs import run_job, send_task_on_commit
from dynerr_web.core.refusals import refusal_error
from dynerr_web.core.versions import software_versions
from dynerr_web.lab.benches.models import Axis
from dynerr_web.lab.seastates.models import SeaStateProfile
from dynerr_web.lab.seastates.services import (
    profile_create_from_trial,
)
from dynerr_web.rawfiles import parsecache
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.rawfiles.parsecache import parsed_record
from dynerr_web.rawfiles.services import (
    link_defaults,
    refuse_same_file_twice,
    store_spooled,
    stored_files_guard,
)
from dynerr_web.rawfiles.uploads import Spool
from dynerr_web.registry.models import Device, DeviceModel
from dynerr_web.testing.benchruns.curves import build_curves
from dynerr_web.testing.benchruns.models import Status
from dynerr_web.testing.benchruns.services import (
    option_error,
    read_pair_records,
    replayed,
)
from dynerr_web.testing.benchruns.summary import ResultSummary

from .models import SeaTrialRawFile, SeaTrialReference

__all__ = [
    "DuplicateSeaTrial",
    "sea_trial_analyse",
    "sea_trial_create",
    "sea_trial_derive_profile",
]


class DuplicateSeaTrial(ValidationError):
    """The same two logs were already uploaded for this device model and axis.

    ``existing`` is that :class:`SeaTrialReference`; the message names it and its address.
    """

    def __init__(self, existing: SeaTrialReference):
        self.existing = existing
        text = _(
            "These two logs were already uploaded as sea trial “%(name)s” (%(date)s, axis "
            "%(axis)s, no. %(id)s): %(url)s. It is the same record, so nothing was added; "
            "open it there, or choose another axis to compare."
        ) % {
            "name": existing.name,
            "date": existing.trial_date.isoformat(),
            "axis": existing.get_axis_display(),
            "id": existing.pk,
            "url": reverse("references:trial_detail", args=[existing.pk]),
        }
        super().__init__({NON_FIELD_ERRORS: ValidationError(text, code="duplicate_sea_trial")})


def _same_trial(
    *, device_model: DeviceModel, axis: str, ref_sha256: str, dev_sha256: str
) -> SeaTrialReference | None:
    """The sea trial of this model and axis already holding these reference and device logs."""
    return (
        SeaTrialReference.objects.filter(device_model=device_model, axis=axis)
        .filter(raw_files__sha256=ref_sha256)
        .filter(raw_files__sha256=dev_sha256)
        .order_by("pk")
        .first()
    )


log = logging.getLogger(__name__)


def _quantity(axis: str) -> str:
    return "heading" if axis == Axis.YAW else axis


def _file_links(ref: SeaTrialReference) -> tuple[SeaTrialRawFile, SeaTrialRawFile]:
    """(device log, reference log) by the roles the files have for this trial (its links:
    the same bytes may be a run's bench log, stored first under that role)."""
    files = {link.file_role: link for link in ref.file_links.all()}
    try:
        return files[RawFile.Role.DEVICE_LOG], files[RawFile.Role.REFERENCE_LOG]
    except KeyError as exc:
        raise AnalysisError(f"sea trial {ref.pk} lacks its {exc.args[0]} file") from None


def sea_trial_create(
    *,
    name: str,
    device_model: DeviceModel,
    vessel: str,
    axis: str,
    reference_instrument: str,
    trial_date: dt.date,
    reference_log,
    device_log,
    device: Device | None = None,
    heading: bool | None = None,
    profile: SeaStateProfile | None = None,
    displacement_t: float | None = None,
    estimator: str = DEFAULT_ESTIMATOR,
    compensate_latency: bool = False,
    user,
    idempotency_key: str | None = None,
) -> SeaTrialReference:
    """Accept a sea trial: read both logs, keep them, queue the analysis.

    Parameters
    ----------
    reference_log, device_log : UploadedFile
        The reference instrument's log (e.g. a Seapath INS, a FOG strapdown INS) and the
        device's log, NMEA 0183 or CSV, each on its own clock (logger timestamps or RMC/ZDA).
    axis : {"roll", "pitch", "yaw"}
        Which angle is compared (yaw compares headings, wrapped at ±180°).
    profile : SeaStateProfile, optional
        The profile the trial stands for (bench σ under the same model and profile is shown
        beside it).
    estimator, compensate_latency : str, bool
        The analysis options (:class:`analysis.options.AnalysisOptions`), both stored.
    idempotency_key : str, optional
        A retry with the same key and the same logs returns the first trial (``replayed``).

    Raises
    ------
    DuplicateSeaTrial
        A :class:`ValidationError` (code ``duplicate_sea_trial``) when a sea trial of this
        device model and axis already holds these two logs (the same bytes): it is the same
        record; the error names it (``existing``). Nothing stored.
    ValidationError
        The reader's message for a bad file, the pairing error (no overlap…); nothing stored.
    """
    if device is not None and device.device_model_id != device_model.pk:
        raise ValidationError(
            {
                "device": ValidationError(
                    _("Device %(d)s is not a %(m)s.") % {"d": device, "m": device_model},
                    code="device_wrong_model",
                )
            }
        )
    options = _trial_options(estimator=estimator, compensate_latency=compensate_latency)
    if heading is None:
        heading = axis == Axis.YAW
    params = options.to_params()
    key = idempotency.clean_key(idempotency_key)
    with Spool() as spool:
        sp_ref = spool.add(reference_log)
        sp_dev = spool.add(device_log)
        fp = idempotency.fingerprint(
            "sea_trial",
            device_model.pk,
            device.pk if device else None,
            axis,
            heading,
            params,
            sp_ref.sha256,
            sp_dev.sha256,
        )
        scope = {
            "user": user,
            "scope": "references.seatrialreference",
            "key": key,
            "fingerprint": fp,
        }
        earlier = replayed(SeaTrialReference, **scope)
        if earlier is not None:
            return earlier
        same = _same_trial(
            device_model=device_model,
            axis=axis,
            ref_sha256=sp_ref.sha256,
            dev_sha256=sp_dev.sha256,
        )
        if same is not None:
            raise DuplicateSeaTrial(same)
        try:
            _pair, summaries, (dev_rec, ref_rec) = read_pair_records(
                sp_dev.path,
                sp_ref.path,
                quantity=_quantity(axis),
                heading=heading,
                options=options,
            )
        except AnalysisError as err:
            field = (
                "reference_log"
                if str(getattr(err, "path", "")) == str(sp_ref.path)
                else "device_log"
            )
            raise ValidationError({field: refusal_error(err)}) from err
        try:
            with stored_files_guard() as created, audit_context(actor=user):
                ref = SeaTrialReference(
                    name=name,
                    device=device,
                    device_model=device_model,
                    vessel=vessel,
                    displacement_t=displacement_t,
                    axis=axis,
                    heading=heading,
                    reference_instrument=reference_instrument,
                    trial_date=trial_date,
                    profile=profile,
                    params=params,
                    status=Status.QUEUED,
                    created_by=user if getattr(user, "pk", None) else None,
                )
                # created_by is null for system work (demo data, commands): not blank=True.
                ref.full_clean(exclude=[] if ref.created_by_id else ["created_by"])
                ref.save()
                # each kept with the record parsed here: the worker does not parse it again
                read_options = parsecache.read_options(options)
                raws = [
                    store_spooled(
                        sp_ref,
                        role=RawFile.Role.REFERENCE_LOG,
                        user=user,
                        summary=summaries.get(sp_ref.name),
                        created=created,
                        record=ref_rec,
                        read_options=read_options,
                    ),
                    store_spooled(
                        sp_dev,
                        role=RawFile.Role.DEVICE_LOG,
                        user=user,
                        summary=summaries.get(sp_dev.name),
                        created=created,
                        record=dev_rec,
                        read_options=read_options,
                    ),
                ]
                refuse_same_file_twice(raws, fields=["reference_log", "device_log"])
                # each with the name and role it has for this trial (the bytes may be a run's)
                for raw, sp, role in (
                    (raws[0], sp_ref, RawFile.Role.REFERENCE_LOG),
                    (raws[1], sp_dev, RawFile.Role.DEVICE_LOG),
                ):
                    ref.raw_files.add(raw, through_defaults=link_defaults(sp, role=role, user=user))
                send_task_on_commit("references.analyse_sea_trial", ref.pk)
                idempotency.claim(**scope, object_id=ref.pk)
        except idempotency.IdempotencyConflict:
            return replayed(SeaTrialReference, **scope)
    return ref


def _trial_options(*, estimator: str, compensate_latency: bool) -> AnalysisOptions:
    """A new trial's options (both stated), or ``ValidationError``: an unknown estimator on
    ``estimator`` (code ``unknown_estimator``), another refusal as a run's."""
    try:
        return AnalysisOptions.from_params(
            {"estimator": estimator, "compensate_latency": bool(compensate_latency)}
        )
    except OptionError as err:
        if err.code != "unknown_estimator":
            raise option_error(err) from err
        raise ValidationError(
            {
                "estimator": ValidationError(
                    _("Choose one of %(e)s.") % {"e": ", ".join(ESTIMATORS)},
                    code="unknown_estimator",
                )
            }
        ) from err


def sea_trial_analyse(*, reference_id: int) -> SeaTrialReference:
    """σ, mean and spectra of the device against the reference (the worker's service).

    Same method as a bench run (:func:`analysis.spectral.evaluate`, formulas 1 and 2); the
    motion band is the profile's when one is named, else estimated from the reference.
    Idempotent: a done trial is left alone; an analysis error marks it failed.
    """
    return run_job(
        SeaTrialReference,
        reference_id,
        compute=_sea_trial_compute,
        write=_sea_trial_write,
        queryset=(
            SeaTrialReference.objects.select_related("profile").prefetch_related(
                "file_links__raw_file"
            )
        ),
    )


def _sea_trial_compute(ref: SeaTrialReference):
    """The evaluation of the trial's two logs (outside any transaction), with the stored
    params read through :class:`~analysis.options.AnalysisOptions`."""
    options = AnalysisOptions.from_params(ref.params)
    dev, ref_link = _file_links(ref)
    with (
        # named as this trial uploaded them (the bytes may be stored under another's name)
        parsed_record(dev.raw_file, params=options, name=dev.name) as dev_rec,
        parsed_record(ref_link.raw_file, params=options, name=ref_link.name) as ref_rec,
    ):
        pair, _summaries, _records = read_pair_records(
            dev_rec, ref_rec, quantity=_quantity(ref.axis), heading=ref.heading, options=options
        )
    band = (ref.profile.band_lo_hz, ref.profile.band_hi_hz) if ref.profile else None
    if band is not None and band[1] >= pair.fs / 2:
        band = None  # the logs are too slow for the profile's band: estimate it instead
    # evaluate_pair: the pair's own findings (time base, gaps, latency) reach the result
    ev = evaluate_pair(pair, heading=ref.heading, motion_band=band, **options.engine_kwargs())
    summary = ResultSummary.build(
        ev.to_dict(arrays=False), pair=pair.to_dict(arrays=False), software=software_versions()
    ).to_dict()
    curves = build_curves(ev=ev, t=pair.t, x=pair.x, y=pair.y)
    return ev, summary, curves


def _sea_trial_write(ref: SeaTrialReference, value) -> list[str]:
    ev, summary, curves = value
    ref.sigma_deg = ev.sigma
    ref.mean_deg = ev.mean
    ref.summary = summary
    ref.curves = curves
    ref.analysis_version = analysis.__version__
    return ["sigma_deg", "mean_deg", "summary", "curves", "analysis_version"]


def sea_trial_derive_profile(
    *, reference: SeaTrialReference, name: str, family: str, user, band=None, smoothing: str = "log"
) -> SeaStateProfile:
    """A sea-state profile from the trial's reference channel (the ship's real motion):
    :func:`dynerr_web.lab.seastates.services.profile_create_from_trial`.

    Raises
    ------
    ValidationError
        When the reference log has no usable channel for the trial's axis.
    """
    return profile_create_from_trial(
        trial=reference, name=name, family=family, user=user, band=band, smoothing=smoothing
    )
