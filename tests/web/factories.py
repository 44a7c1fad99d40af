"""Object factories for the web tests: plain functions that go through the services.

Every factory takes keyword arguments and fills the rest with valid defaults, so a test names
only what it is about. Logs come from :mod:`analysis.simulate`, whose devices know the analytic
σ of their error (the independent truth the tests compare with).
"""

from __future__ import annotations

import datetime as dt
import io
import itertools
import tempfile
from pathlib import Path

from django.contrib.auth.models import Group, User
from django.core.files.uploadedfile import SimpleUploadedFile
from django.utils import timezone

from analysis import simulate
from analysis.profiles import paper_vessel_profile
from dynerr_web.core import roles
from dynerr_web.lab.benches.models import Bench
from dynerr_web.lab.benches.services import bench_create
from dynerr_web.lab.seastates.models import BenchProgram, SeaStateProfile
from dynerr_web.lab.seastates.services import (
    analysis_program,
    profile_create_parametric,
    program_create,
)
from dynerr_web.registry.models import Device, DeviceModel, DeviceType, ProductionBatch
from dynerr_web.registry.services import (
    batch_create,
    device_create,
    device_model_create,
    device_type_create,
)
from dynerr_web.testing.benchruns.services import bench_run_create

_seq = itertools.count(1)

PASSWORD = "test-password-123"


def _n() -> int:
    return next(_seq)


def make_user(
    *, role: str | None = roles.QA_OPERATOR, username: str | None = None, **extra
) -> User:
    """A user holding `role` (a group name from :mod:`dynerr_web.core.roles`, or None)."""
    user = User.objects.create_user(
        username=username or f"{role or 'norole'}-{_n()}", password=PASSWORD, **extra
    )
    if role:
        # get_or_create: transactional tests flush the groups the data migration made.
        user.groups.add(Group.objects.get_or_create(name=role)[0])
    return user


def make_device_type(
    *,
    kind: str = DeviceType.Kind.INCLINOMETER,
    quantity: str | None = None,
    code: str | None = None,
) -> DeviceType:
    if quantity is None:
        quantity = "roll" if kind in ("inclinometer", "attitude_sensor") else "heading"
    return device_type_create(
        code=code or f"{kind}-{_n()}", name=f"{kind} {_n()}", kind=kind, quantity=quantity
    )


def make_device_model(
    *,
    device_type: DeviceType | None = None,
    name: str | None = None,
    manufacturer: str = "Acme Marine",
    **kw,
) -> DeviceModel:
    return device_model_create(
        device_type=device_type or make_device_type(**kw),
        manufacturer=manufacturer,
        name=name or f"M-{_n()}",
    )


def make_batch(
    *, device_model: DeviceModel | None = None, code: str | None = None
) -> ProductionBatch:
    model = device_model or make_device_model()
    return batch_create(
        device_model=model, code=code or f"B-{_n()}", produced_on=dt.date(2025, 3, 1)
    )


def make_device(
    *,
    device_model: DeviceModel | None = None,
    serial: str | None = None,
    batch: ProductionBatch | None = None,
    **kw,
) -> Device:
    model = device_model or (batch.device_model if batch else make_device_model(**kw))
    return device_create(device_model=model, serial=serial or f"SN{_n():05d}", batch=batch)


def make_bench(
    *, axis: str = "roll", code: str | None = None, in_calibration: bool = True, **limits
) -> Bench:
    today = timezone.localdate()
    due = today + dt.timedelta(days=200) if in_calibration else today - dt.timedelta(days=10)
    kw = {
        "max_angle_deg": 30.0,
        "max_rate_dps": 60.0,
        "max_accel_dps2": 200.0,
        "f_min_hz": 0.005,
        "f_max_hz": 2.0,
    }
    kw.update(limits)
    return bench_create(
        code=code or f"{axis}-{_n()}",
        name=f"{axis} bench",
        axis=axis,
        reference_sensor="optical encoder 0.001°",
        calibrated_on=today - dt.timedelta(days=300),
        calibration_due=due,
        **kw,
    )


def make_profile(
    *, axis: str = "roll", family: str | None = None, user=None, **kw
) -> SeaStateProfile:
    """The paper's 100-tonne vessel (:func:`analysis.profiles.paper_vessel_profile` inputs)."""
    ref = paper_vessel_profile(axis)
    m = ref.meta
    p = {
        "model": m["model"],
        "hs_m": m["hs_m"],
        "tp_s": m["tp_s"],
        "gamma": m["gamma"],
        "roll_period_s": m["natural_period_s"],
        "damping": m["damping"],
        "slope_coefficient": m["slope_coefficient"],
        "band": ref.band,
    }
    p.update(kw)
    return profile_create_parametric(
        name=f"paper vessel {axis}",
        family=family or f"pv-{_n()}",
        axis=axis,
        vessel="100 t vessel",
        displacement_t=100.0,
        user=user,
        **p,
    )


def make_program(
    *,
    profile: SeaStateProfile | None = None,
    bench: Bench | None = None,
    seed: int = 7,
    duration_s: float = 300.0,
    user=None,
    **kw,
) -> BenchProgram:
    profile = profile or make_profile(user=user)
    bench = bench or make_bench(axis="yaw" if profile.axis == "yaw" else "roll")
    return program_create(
        profile=profile,
        bench=bench,
        seed=seed,
        duration_s=duration_s,
        on_exceed="scale",
        user=user,
        **kw,
    )


def uploaded(name: str, content: bytes | str) -> SimpleUploadedFile:
    if isinstance(content, str):
        content = content.encode()
    return SimpleUploadedFile(name, content, content_type="text/csv")


def simulated_run(
    *,
    program: BenchProgram,
    kind: str = "inclinometer",
    fs: float = 20.0,
    seed: int = 11,
    **device_params,
):
    """A :class:`analysis.simulate.SimulatedRun` of a device on `program` (one period)."""
    device = simulate.make_device(kind, **device_params)
    return simulate.simulate_run(analysis_program(program), device, fs=fs, seed=seed)


def simulated_csv(run, name: str = "run.csv") -> SimpleUploadedFile:
    """The run as one CSV upload (time, reference, device)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = simulate.write_csv(run, Path(tmp) / name)
        return uploaded(name, path.read_bytes())


def make_run(
    *,
    program: BenchProgram | None = None,
    device: Device | None = None,
    operator: User | None = None,
    sim=None,
    **kw,
):
    """A queued bench run made through :func:`bench_run_create` (returns (run, simulated))."""
    program = program or make_program()
    device = device or make_device()
    operator = operator or make_user(role=roles.QA_OPERATOR)
    sim = sim or simulated_run(program=program)
    run = bench_run_create(
        device=device,
        bench=program.bench,
        operator=operator,
        log=simulated_csv(sim),
        program=program,
        **kw,
    )
    return run, sim


def csv_bytes(rows: list[list[float]], header: str = "time_s,reference_deg,device_deg") -> bytes:
    buf = io.StringIO()
    buf.write(header + "\n")
    for r in rows:
        buf.write(",".join(f"{v:.6f}" for v in r) + "\n")
    return buf.getvalue().encode()


def make_tolerance(**kw):
    """A tolerance through the certificates service (see tests/web/certification/factories)."""
    from tests.web.certification.factories import make_tolerance as _make

    return _make(**kw)


def make_certificate(**kw):
    """An issued, signed certificate of a finished run with a real analysis result (needs a
    signing key: settings.CERT_SIGNING_P12; see tests/web/certification/conftest.py)."""
    from tests.web.certification.factories import make_issued

    return make_issued(**kw)


__all__ = [
    "PASSWORD",
    "csv_bytes",
    "make_batch",
    "make_bench",
    "make_certificate",
    "make_device",
    "make_device_model",
    "make_device_type",
    "make_profile",
    "make_program",
    "make_run",
    "make_tolerance",
    "make_user",
    "paper_vessel_profile",
    "simulated_csv",
    "simulated_run",
    "uploaded",
]
