"""Writes for type tests: plans and their items (the QA lead), a device's record and the upload
of one planned test's record(s) (the operator). Every row is audited by the model signals
(``core.audit``) under the acting user (:func:`~dynerr_web.core.audit.audit_context`).

The upload (:func:`type_test_result_upload`) spools the files (hashed as they stream), reads
them with the readers bench runs use and runs the test in the request (small arithmetic: no
worker job) *before* anything is stored — an unreadable file, or a record the test itself
refuses (``too_few_headings``, ``rate_not_reached``…), is a ``ValidationError`` with the
words and code on ``log`` and leaves no row and no file — then keeps the files under their
SHA-256 (``rawfiles``) with the result.
"""

from __future__ import annotations

from pathlib import Path

from django.core.exceptions import ValidationError
from django.db import transaction
from django.db.models import Max
from django.utils.translation import gettext as _

import analysis
from analysis.errors import AnalysisError
from analysis.typetests import TypeTestError
from analysis.typetests import presets as tt_presets
from dynerr_web.core.audit import audit_context
from dynerr_web.core.refusals import refusal_error
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.rawfiles.services import (
    link_defaults,
    refuse_same_file_twice,
    store_spooled,
    stored_files_guard,
)
from dynerr_web.rawfiles.uploads import Spool
from dynerr_web.registry.models import Device, DeviceModel, DeviceType

from .compute import evaluate, read_records
from .kinds import KINDS, kind_of
from .models import (
    ResultState,
    TypeTestPlan,
    TypeTestPlanItem,
    TypeTestRecord,
    TypeTestResult,
)
from .wording import type_test_refusal_message

__all__ = [
    "default_plan_items",
    "type_test_device_upload",
    "type_test_plan_create",
    "type_test_plan_item_add",
    "type_test_plan_item_update",
    "type_test_record_open",
    "type_test_result_upload",
]


def _user(user):
    return user if getattr(user, "pk", None) else None


def default_plan_items(kind: str) -> list[dict]:
    """The tests a plan starts with for a device type kind (gyro-compass, magnetic compass,
    else the follow-up, course change, static and dynamic tests of any heading device)."""
    if kind == DeviceType.Kind.GYROCOMPASS:
        return [
            {"test": "follow_up", "params": {"rates_dps": [10.0, 20.0]}},
            {"test": "course_change"},
            {"test": "settling", "params": {"latitude_deg": 55.0}},
            {"test": "static"},
            {"test": "output", "preset": "a821-hsc", "params": {"power_cut_s": None}},
            {
                "test": "speed_error",
                "params": {"speed_kn": None, "course_deg": None, "latitude_deg": 55.0},
            },
        ]
    if kind == DeviceType.Kind.MAGNETIC_COMPASS:
        return [
            {"test": "follow_up", "preset": "iso22090-2", "params": {"rates_dps": [20.0]}},
            {"test": "static", "preset": "iso25862-b"},
            {"test": "swirl", "params": {"field_ut": None}},
            {"test": "card_settling", "params": {"limit_s": None}},
            {"test": "friction", "params": {"field_ut": None}},
        ]
    return [
        {"test": "follow_up", "params": {"rates_dps": [10.0, 20.0]}},
        {"test": "course_change"},
        {"test": "static"},
        {"test": "dynamic"},
    ]


def _clean_item(
    *,
    test: str,
    preset: str | None,
    rule: str,
    params: dict | None,
    limit_overrides: dict | None,
) -> tuple[str, dict, dict]:
    """``(preset, params, limit_overrides)`` checked against the test's presets and kind."""
    if test not in KINDS:
        raise ValidationError(
            {
                "test": ValidationError(
                    _("Unknown type test %(t)s.") % {"t": test}, code="unknown_test"
                )
            }
        )
    preset = preset or tt_presets.default_preset(test)
    try:
        lims = tt_presets.limits(test, preset)
    except TypeTestError as err:
        raise ValidationError(
            {
                "preset": ValidationError(
                    _("Unknown preset %(p)s for this test (expected one of %(all)s).")
                    % {"p": preset, "all": ", ".join(tt_presets.preset_names(test))},
                    code=err.code,
                )
            }
        ) from err
    if rule not in ("simple", "guarded", "non_binary"):
        raise ValidationError(
            {
                "rule": ValidationError(
                    _("Unknown decision rule %(r)s.") % {"r": rule}, code="unknown_rule"
                )
            }
        )
    allowed = set(kind_of(test).params)
    out_params: dict = {}
    for key, value in (params or {}).items():
        if key not in allowed:
            raise ValidationError(
                {
                    "params": ValidationError(
                        _("This test takes no parameter %(k)s.") % {"k": key},
                        code="unknown_parameter",
                    )
                }
            )
        out_params[key] = value
    quantities = {lim.quantity for lim in lims.values()}
    overrides: dict = {}
    for key, value in (limit_overrides or {}).items():
        if key not in quantities:
            raise ValidationError(
                {
                    "limit_overrides": ValidationError(
                        _("The preset limits no quantity %(q)s (it limits %(all)s).")
                        % {"q": key, "all": ", ".join(sorted(quantities))},
                        code="unknown_quantity",
                    )
                }
            )
        if value in (None, ""):
            continue
        try:
            v = float(value)
        except (TypeError, ValueError):
            v = float("nan")
        if not v > 0:
            raise ValidationError(
                {
                    "limit_overrides": ValidationError(
                        _("A limit must be a positive number."), code="bad_limit"
                    )
                }
            )
        overrides[key] = v
    return preset, out_params, overrides


@transaction.atomic
def type_test_plan_create(
    *,
    device_model: DeviceModel,
    name: str,
    user,
    note: str = "",
    items: list[dict] | None = None,
) -> TypeTestPlan:
    """A device model's type-test plan with `items` (each a dict of
    :func:`type_test_plan_item_add`'s keywords; default :func:`default_plan_items` of its
    type's kind).

    Raises
    ------
    ValidationError
        ``plan_exists`` (the model has one), or an item's refusal.
    """
    if TypeTestPlan.objects.filter(device_model=device_model).exists():
        raise ValidationError(
            _("Device model %(m)s already has a type-test plan.") % {"m": device_model},
            code="plan_exists",
        )
    if items is None:
        items = default_plan_items(device_model.device_type.kind)
    with audit_context(actor=_user(user)):
        plan = TypeTestPlan(device_model=device_model, name=name, note=note, created_by=_user(user))
        plan.full_clean(exclude=["created_by"])
        plan.save()
        for item in items:
            type_test_plan_item_add(plan=plan, user=user, **item)
    return plan


@transaction.atomic
def type_test_plan_item_add(
    *,
    plan: TypeTestPlan,
    test: str,
    user,
    preset: str | None = None,
    rule: str = "simple",
    params: dict | None = None,
    limit_overrides: dict | None = None,
    lab_clause: str = "",
    program: str | None = None,
) -> TypeTestPlanItem:
    """Append a test to the plan (position after the last).

    Raises
    ------
    ValidationError
        An unknown test, preset, rule, parameter or limited quantity; a limit ≤ 0.
    """
    preset, params, overrides = _clean_item(
        test=test, preset=preset, rule=rule, params=params, limit_overrides=limit_overrides
    )
    last = plan.items.aggregate(m=Max("position"))["m"] or 0
    with audit_context(actor=_user(user)):
        item = TypeTestPlanItem(
            plan=plan,
            position=last + 1,
            test=test,
            preset=preset,
            rule=rule,
            params=params,
            limit_overrides=overrides,
            lab_clause=lab_clause,
            program=kind_of(test).program if program is None else program,
        )
        item.full_clean()
        item.save()
    return item


@transaction.atomic
def type_test_plan_item_update(
    *,
    item: TypeTestPlanItem,
    user,
    preset: str,
    rule: str,
    params: dict,
    limit_overrides: dict,
    lab_clause: str,
    program: str,
) -> TypeTestPlanItem:
    """Change a planned test's preset, rule, parameters, the lab's limits and clause, program.

    Results already made keep what they were judged against (their JSON holds the limits).
    """
    preset, params, overrides = _clean_item(
        test=item.test, preset=preset, rule=rule, params=params, limit_overrides=limit_overrides
    )
    with audit_context(actor=_user(user)):
        item.preset = preset
        item.rule = rule
        item.params = params
        item.limit_overrides = overrides
        item.lab_clause = lab_clause
        item.program = program
        item.full_clean()
        item.save()
    return item


@transaction.atomic
def type_test_record_open(*, device: Device, user) -> TypeTestRecord:
    """The device's type-test record, opened on its model's plan the first time.

    Raises
    ------
    ValidationError
        ``no_plan``: the device's model has no type-test plan yet.
    """
    existing = TypeTestRecord.objects.filter(device=device).first()
    if existing is not None:
        return existing
    plan = TypeTestPlan.objects.filter(device_model_id=device.device_model_id).first()
    if plan is None:
        raise ValidationError(
            _("Device model %(m)s has no type-test plan: a QA lead makes it first.")
            % {"m": device.device_model},
            code="no_plan",
        )
    with audit_context(actor=_user(user)):
        record = TypeTestRecord(device=device, plan=plan, created_by=_user(user))
        record.full_clean(exclude=["created_by"])
        record.save()
    return record


def type_test_result_upload(
    *, record: TypeTestRecord, item: TypeTestPlanItem, files: list, user
) -> TypeTestResult:
    """Read, test and keep one planned test's record(s).

    Parameters
    ----------
    files : list of UploadedFile
        One record (card settling: one per side, at most two).

    Raises
    ------
    ValidationError
        On ``log``: the reader's refusal (its code: ``no_time_column``, ``not_a_number``…),
        ``too_many_files``, an empty or too large file; the test's own refusal (its
        :class:`~analysis.typetests.TypeTestError` code: ``too_few_headings``,
        ``rate_not_reached``, ``parameter_required``…); ``wrong_plan`` when the item is not of
        the record's plan. Nothing is stored.
    """
    if item.plan_id != record.plan_id:
        raise ValidationError(_("This test is not in the plan of this record."), code="wrong_plan")
    files = [f for f in files if f is not None]
    if not files:
        raise ValidationError(
            {"log": ValidationError(_("Choose the record to upload."), code="no_file")}
        )
    k = kind_of(item.test)
    with Spool() as spool:
        spooled = [spool.add(f) for f in files]
        try:
            recs = read_records(item.test, [Path(sp.path) for sp in spooled])
        except AnalysisError as err:
            raise ValidationError({"log": refusal_error(err)}) from err
        try:
            result_json = evaluate(
                recs,
                preset=item.preset,
                rule=item.rule,
                params=item.params,
                limit_overrides=item.limit_overrides,
                lab_clause=item.lab_clause,
            )
        except TypeTestError as err:
            # Bad input changes nothing: the test's refusal is the upload's, with its code.
            raise ValidationError({"log": refusal_error(err, type_test_refusal_message)}) from err
        role = RawFile.Role.LOG if k.files == "pair" else RawFile.Role.DEVICE_LOG
        with stored_files_guard() as created, audit_context(actor=_user(user)):
            result = TypeTestResult(
                record=record,
                item=item,
                state=ResultState.DONE,
                verdict=result_json["verdict"],
                result=result_json,
                analysis_version=analysis.__version__,
                created_by=_user(user),
            )
            result.full_clean(exclude=["created_by", "result"])
            result.save()
            raws = [store_spooled(sp, role=role, user=user, created=created) for sp in spooled]
            refuse_same_file_twice(raws, fields=["log", "log2"])
            for raw, sp in zip(raws, spooled, strict=True):
                result.raw_files.add(raw, through_defaults=link_defaults(sp, role=role, user=user))
    return result


@transaction.atomic
def type_test_device_upload(
    *, device: Device, item: TypeTestPlanItem, files: list, user
) -> TypeTestResult:
    """:func:`type_test_record_open` and :func:`type_test_result_upload` in one transaction:
    a refused upload does not leave a record opened for it either."""
    record = type_test_record_open(device=device, user=user)
    return type_test_result_upload(record=record, item=item, files=files, user=user)
