"""A small world for the API tests: one of everything, and clients per role."""

from __future__ import annotations

import datetime as dt

import pytest
from rest_framework.authtoken.models import Token
from rest_framework.test import APIClient

from dynerr_web.core import roles
from dynerr_web.lab.standards.models import ReferenceStandard, StandardCalibration
from dynerr_web.testing.seatrials.models import SeaTrialReference
from tests.web import factories as F


@pytest.fixture
def world(db, django_capture_on_commit_callbacks):
    program = F.make_program(duration_s=300)
    device = F.make_device(batch=F.make_batch())
    with django_capture_on_commit_callbacks(execute=True):
        run, sim = F.make_run(program=program, device=device)
    trial = SeaTrialReference.objects.create(
        name="trial",
        device_model=device.device_model,
        vessel="v",
        axis="roll",
        reference_instrument="FOG INS",
        trial_date=dt.date(2025, 5, 1),
    )
    standard = ReferenceStandard.objects.create(code="ref-api", name="reference", serial="SN-1")
    calibration = StandardCalibration.objects.create(
        standard=standard, certificate_number="C-1", due_on=dt.date(2030, 1, 1)
    )
    return {
        "standard": standard,
        "calibration": calibration,
        "program": program,
        "profile": program.profile,
        "bench": program.bench,
        "device": device,
        "model": device.device_model,
        "batch": device.batch,
        "type": device.device_model.device_type,
        "run": run,
        "sim": sim,
        "raw": run.raw_files.get(),
        "trial": trial,
    }


@pytest.fixture
def clients(db) -> dict:
    """An authenticated APIClient per role (token auth), plus "none" (no role) and "anon"."""
    out = {}
    for role in (*roles.ALL_ROLES, None):
        user = F.make_user(role=role)
        c = APIClient()
        c.credentials(HTTP_AUTHORIZATION=f"Token {Token.objects.create(user=user).key}")
        c.user = user
        out[role or "none"] = c
    out["anon"] = APIClient()
    return out
