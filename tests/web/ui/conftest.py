"""A small world for the page tests: a batch of devices, a bench, a profile and its program,
a finished run, a deterministic series and a sea trial, all made through the services."""

from __future__ import annotations

import itertools
import tempfile
from dataclasses import dataclass
from pathlib import Path

import pytest

from analysis import simulate
from dynerr_web.core import roles
from dynerr_web.testing.benchruns.models import BenchRun, DeterministicSeries
from dynerr_web.testing.benchruns.services import deterministic_series_create
from dynerr_web.testing.seatrials.models import SeaTrialReference
from dynerr_web.testing.seatrials.services import sea_trial_create
from tests.web import factories as F


@dataclass
class World:
    qa: object
    batch: object
    device: object
    bench: object
    profile: object
    program: object
    run: BenchRun
    sim: object
    series: DeterministicSeries
    trial: SeaTrialReference


def make_series(*, device, bench, operator) -> DeterministicSeries:
    """Two harmonic runs of a simulated inclinometer, named like A5_T7.csv."""
    dev = simulate.make_device("inclinometer")
    files = []
    with tempfile.TemporaryDirectory() as tmp:
        for amp, per in ((5.0, 5.0), (5.0, 7.0)):
            run = simulate.simulate_harmonic(
                dev, amplitude_deg=amp, period_s=per, fs=20.0, duration_s=10 * per, seed=3
            )
            path = simulate.write_csv(run, Path(tmp) / f"A{amp:g}_T{per:g}.csv")
            files.append(F.uploaded(path.name, path.read_bytes()))
    return deterministic_series_create(device=device, bench=bench, operator=operator, files=files)


_TRIAL_SEEDS = itertools.count(5)


def make_trial(*, device, program, profile, user) -> SeaTrialReference:
    """A sea trial: the simulated run written as a reference CSV and a device NMEA log (each
    trial its own record: the same two logs again are refused as a duplicate trial)."""
    sim = F.simulated_run(program=program, seed=next(_TRIAL_SEEDS))
    with tempfile.TemporaryDirectory() as tmp:
        info = simulate.write_pair(
            sim, Path(tmp) / "seapath.csv", Path(tmp) / "device.nmea", clock_offset_s=0.0
        )
        ref = F.uploaded("seapath.csv", Path(info["bench_path"]).read_bytes())
        dev = F.uploaded("device.nmea", Path(info["device_path"]).read_bytes())
    return sea_trial_create(
        name="Trial 1",
        device_model=device.device_model,
        device=device,
        vessel="RV Test",
        axis="roll",
        reference_instrument="FOG INS",
        trial_date=device.batch.produced_on,
        reference_log=ref,
        device_log=dev,
        profile=profile,
        user=user,
    )


@pytest.fixture
def world(db, django_capture_on_commit_callbacks) -> World:
    qa = F.make_user(role=roles.QA_OPERATOR, username="qa-world")
    batch = F.make_batch()
    device = F.make_device(batch=batch)
    program = F.make_program(user=qa)
    with django_capture_on_commit_callbacks(execute=True):
        run, sim = F.make_run(program=program, device=device, operator=qa)
        series = make_series(device=device, bench=program.bench, operator=qa)
        trial = make_trial(device=device, program=program, profile=program.profile, user=qa)
    run.refresh_from_db()
    series.refresh_from_db()
    trial.refresh_from_db()
    return World(
        qa=qa,
        batch=batch,
        device=device,
        bench=program.bench,
        profile=program.profile,
        program=program,
        run=run,
        sim=sim,
        series=series,
        trial=trial,
    )
