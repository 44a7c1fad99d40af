"""Load demonstration data made by the simulator, through the same services the site uses.

``python manage.py demo_data`` is idempotent: what exists (by its natural key) is left alone,
so running it twice changes nothing. It prints the demo users and their password
(``DYNERR_DEMO_PASSWORD``, default ``dynerr-demo``).

What it makes: users for each role; device types (inclinometer, magnetic compass, gyrocompass),
models, 12 inclinometers in two batches, 6 magnetic compasses, 2 gyrocompasses; the paper's
100-tonne vessel roll and yaw profiles; three benches (roll, yaw, and a roll bench out of
calibration); tolerances for each model × profile from the standards' presets; 15-minute
programs; finished runs (fs 20 Hz, 900 s) simulated by :mod:`analysis.simulate` and analysed
by ``bench_run_create`` + ``bench_run_analyse``; a deterministic series (±2/5/10° × 3/5/7/10
s); sea trials (the real NBP1406 gyrocompass against its Seapath 330 when
``../shared/data/real`` is present, else simulated; simulated inclinometer and compass trials
under the demo profiles); issued certificates for some runs, one of them revoked and replaced
(the signing key is made under ``settings.CERT_SIGNING_P12`` when absent).

And every record the lab keeps (:meth:`Command._lab_records`): a customer with an order on the
batch INC-2025-02; environmental limits on the INC-200 and the conditions of every run of it
(the run on the overdue bench at 33.8 °C, outside them, so its block shows); the reference
standards of the roll and yaw benches with their calibration certificates (a small PDF kept
byte for byte), the yaw bench's found out of tolerance with the impact review of the
certificate it supported; a non-conformance of a batch; a webhook subscriber (an https
address under example.com) with its delivery log; and a certificate that shows the customer,
the conditions and the reference. The webhook deliveries go through the app's own delivery
code, but the HTTP POST is answered inside this command by a stand-in receiver that checks
the signature as the README's receiver does: demo_data never sends a request out, and the
subscriber is left paused so that ``make run`` never does either.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import logging
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any
from unittest import mock

from django.conf import settings
from django.contrib.auth.models import Group, User
from django.core.files.uploadedfile import SimpleUploadedFile
from django.core.management.base import BaseCommand, CommandError
from django.utils import timezone

from analysis import simulate
from analysis.profiles import paper_vessel_profile
from dynerr_web import celery_app
from dynerr_web.certification import selectors as csel
from dynerr_web.certification import services as csvc
from dynerr_web.certification.models import (
    Certificate,
    DecisionRule,
    ImpactReview,
    Tolerance,
    ValidationReport,
)
from dynerr_web.certification.services import (
    impact_review_record,
    standard_mark_out_of_tolerance,
    tolerance_create_from_preset,
)
from dynerr_web.certification.signing import ensure_signing_key
from dynerr_web.certification.validation.services import validation_run
from dynerr_web.core import roles
from dynerr_web.core.audit import audit_context
from dynerr_web.insight.home.demo_live import demo_live_run
from dynerr_web.insight.home.demo_typetests import demo_type_tests
from dynerr_web.insight.notifications import delivery as webhook_delivery
from dynerr_web.insight.notifications import urlguard
from dynerr_web.insight.notifications.models import WebhookSubscriber
from dynerr_web.insight.notifications.services import (
    webhook_subscriber_create,
    webhook_subscriber_update,
)
from dynerr_web.insight.stats.models import NonConformance
from dynerr_web.insight.stats.services import nonconformance_open, nonconformances_check
from dynerr_web.lab.benches.models import Bench
from dynerr_web.lab.benches.services import bench_create
from dynerr_web.lab.seastates.models import BenchProgram, SeaStateProfile
from dynerr_web.lab.seastates.services import (
    analysis_program,
    profile_create_parametric,
    program_create,
)
from dynerr_web.lab.standards.models import ReferenceStandard
from dynerr_web.lab.standards.services import standard_calibration_record, standard_create
from dynerr_web.registry.models import Customer, Device, DeviceModel, DeviceType, ProductionBatch
from dynerr_web.registry.services import (
    batch_create,
    customer_assign,
    customer_create,
    device_create,
    device_model_create,
    device_type_create,
)
from dynerr_web.testing.benchruns.models import BenchRun, DeterministicSeries, Status
from dynerr_web.testing.benchruns.services import (
    bench_run_analyse,
    bench_run_create,
    bench_run_record_environment,
    deterministic_series_analyse,
    deterministic_series_create,
)
from dynerr_web.testing.seatrials.models import SeaTrialReference
from dynerr_web.testing.seatrials.services import (
    sea_trial_analyse,
    sea_trial_create,
    sea_trial_derive_profile,
)

DEMO_PASSWORD_DEFAULT = "dynerr-demo"  # noqa: S105 - printed on purpose: demo accounts only
FS_HZ = 20.0
DURATION_S = 900.0

USERS = (
    ("operator", roles.QA_OPERATOR, "Olga", "Operator"),
    ("lead", roles.QA_LEAD, "Lev", "Lead"),
    ("manager", roles.MANAGER, "Maria", "Manager"),
    ("auditor", roles.AUDITOR, "Anton", "Auditor"),
    ("admin", roles.ADMIN, "Ada", "Admin"),
)

TYPES = (
    ("inclinometer", "Electronic inclinometer", DeviceType.Kind.INCLINOMETER, "roll"),
    ("magnetic-compass", "Magnetic compass", DeviceType.Kind.MAGNETIC_COMPASS, "heading"),
    ("gyrocompass", "Gyrocompass", DeviceType.Kind.GYROCOMPASS, "heading"),
)
MODELS = (
    ("inclinometer", "Acme Marine", "INC-200", "MEMS inclinometer, ±45°, 100 Hz output"),
    ("magnetic-compass", "Baltic Instruments", "KM-145", "Magnetic compass with heading sender"),
    ("gyrocompass", "NaviGyro", "GX-1", "Fibre-optic gyrocompass"),
)
# Output resolution (quantisation step) of each model, °, for the uncertainty budget.
RESOLUTIONS = {"INC-200": 0.01, "KM-145": 0.1, "GX-1": 0.01}
# (batch code, model name, number of devices, serial prefix, produced on)
BATCHES = (
    ("INC-2025-01", "INC-200", 6, "INC25A", dt.date(2025, 1, 20)),
    ("INC-2025-02", "INC-200", 6, "INC25B", dt.date(2025, 4, 14)),
    ("KM-2025-01", "KM-145", 6, "KM25A", dt.date(2025, 2, 10)),
    ("GX-2024-07", "GX-1", 2, "GX24", dt.date(2024, 7, 1)),
)
# The lab's latitude (Saint Petersburg), for limits stated as … · sec φ.
LAB_LATITUDE_DEG = 59.9

NBP = "openrvdas-nbp1406"

CUSTOMER = "Baltic Shipyard JSC"
ORDER = "PO-2025-0147"
# Environmental limits of the INC-200 (its data sheet, demo): 15–30 °C, ≤ 80 % RH, 22–26 V.
INC_LIMITS = {
    "env_temperature_min_c": 15.0,
    "env_temperature_max_c": 30.0,
    "env_humidity_max_pct": 80.0,
    "env_supply_min_v": 22.0,
    "env_supply_max_v": 26.0,
}
OUT_OF_LIMITS_C = 33.8
# (code, bench, name, manufacturer, model, serial): the benches' reference sensors.
STANDARDS = (
    (
        "roll-1-encoder",
        "roll-1",
        "Angle encoder of roll bench No. 1",
        "Renishaw",
        "RESOLUTE RA26",
        "RA26-0042",
    ),
    (
        "yaw-1-encoder",
        "yaw-1",
        "Angle encoder of yaw bench No. 1",
        "Heidenhain",
        "RCN 8380",
        "RCN-77213",
    ),
)
WEBHOOK_HOST = "hooks.example.com"  # an RFC 2606 name; never looked up, never contacted
WEBHOOK_URL = f"https://{WEBHOOK_HOST}/dynerr/qa"
DEMO_ADDRESS = "93.184.215.14"  # a public address the stand-in "resolves" the name to


class _DemoReceiver:
    """Stands in for the subscriber's HTTPS endpoint while demo_data runs (no network): it
    checks the signature as a real receiver does and answers 200, or 401 when it is wrong.

    It replaces both network steps of a delivery: the name lookup of the URL's host (so the
    demo loads on a machine without DNS: the demo host "resolves" to :data:`DEMO_ADDRESS`)
    and the POST (:func:`~dynerr_web.insight.notifications.delivery.post_to`), so no packet
    leaves."""

    def __init__(self, secret: str):
        self.secret, self.calls = secret, 0

    def resolve(self, host: str, port: int) -> list[str]:
        if host != WEBHOOK_HOST:
            raise RuntimeError(f"demo_data must not look up {host}")
        return [DEMO_ADDRESS]

    def __call__(self, target, body, headers, *, timeout):
        self.calls += 1
        if (target.host, target.address) != (WEBHOOK_HOST, DEMO_ADDRESS):
            raise RuntimeError(f"demo_data must not send to {target.host}")
        ok = webhook_delivery.verify(
            self.secret,
            body,
            headers[webhook_delivery.SIGNATURE_HEADER],
            headers[webhook_delivery.TIMESTAMP_HEADER],
        )
        return 200 if ok else 401

    def patched(self):
        """The context in which the demo's deliveries are answered by this receiver."""
        stack = contextlib.ExitStack()
        stack.enter_context(mock.patch.object(urlguard, "resolve", self.resolve))
        stack.enter_context(mock.patch.object(webhook_delivery, "post_to", self))
        return stack


def _calibration_pdf(number: str, standard: str, issuer: str, on: dt.date) -> SimpleUploadedFile:
    """A one-page stand-in for the scanned calibration certificate (demo)."""
    import io

    from reportlab.lib.pagesizes import A4
    from reportlab.pdfgen import canvas

    buf = io.BytesIO()
    pdf = canvas.Canvas(buf, pagesize=A4, invariant=1)
    pdf.setFont("Helvetica-Bold", 16)
    pdf.drawString(72, 760, f"Calibration certificate {number}")
    pdf.setFont("Helvetica", 11)
    for i, line in enumerate(
        (
            f"Instrument: {standard}",
            f"Calibrated on {on.isoformat()} by {issuer}",
            "Demonstration document made by dynerr's demo_data; not a real certificate.",
        )
    ):
        pdf.drawString(72, 730 - 18 * i, line)
    pdf.showPage()
    pdf.save()
    return SimpleUploadedFile(f"{number}.pdf", buf.getvalue(), content_type="application/pdf")


def _real_data_dir() -> Path:
    env = os.environ.get("DYNERR_REAL_DATA")
    if env:
        return Path(env)
    return Path(settings.BASE_DIR) / ".." / "shared" / "data" / "real"


def _upload(path: Path, name: str | None = None) -> SimpleUploadedFile:
    return SimpleUploadedFile(name or path.name, path.read_bytes())


class Command(BaseCommand):
    help = "Load demonstration data made by the simulator (idempotent)."

    def add_arguments(self, parser):
        parser.add_argument(
            "--quiet-users", action="store_true", help="do not print the demo users and password"
        )

    def handle(self, *args, **opts):
        if settings.DYNERR_ENV == "prod":
            # It makes (or resets to the demo password) accounts named admin, lead, …
            raise CommandError(
                "demo_data makes accounts with a known password; it does not "
                "run with DYNERR_ENV=prod (use dev for a demonstration)."
            )
        t0 = time.monotonic()
        self.password = os.environ.get("DYNERR_DEMO_PASSWORD", DEMO_PASSWORD_DEFAULT)
        self.tmp = Path(tempfile.mkdtemp(prefix="dynerr-demo-"))
        # The demo analyses each run at once through the task (eagerly, in this process), so
        # no message is left on the broker for a worker that will start later.
        eager = celery_app.conf.task_always_eager
        celery_app.conf.task_always_eager = True
        trace_log = logging.getLogger("celery.app.trace")  # one INFO line per task otherwise
        level = trace_log.level
        trace_log.setLevel(logging.WARNING)
        try:
            self._load(opts)
        finally:
            celery_app.conf.task_always_eager = eager
            trace_log.setLevel(level)
            shutil.rmtree(self.tmp, ignore_errors=True)
        self.stdout.write(
            self.style.SUCCESS(
                f"demo data ready in {time.monotonic() - t0:.1f} s: {Device.objects.count()} "
                f"devices, {BenchRun.objects.count()} runs, {SeaTrialReference.objects.count()} "
                "sea trials"
            )
        )
        if not opts["quiet_users"]:
            self.stdout.write(f"Demo users (password: {self.password}):")
            for username, role, *_ in USERS:
                self.stdout.write(f"  {username:<9} {roles.LABELS[role]}")

    def _load(self, opts) -> None:
        users = self._users()
        self.lead, self.operator = users["lead"], users["operator"]
        with audit_context(actor=self.lead, reason="demo data"):
            models = self._devices()
            benches = self._benches()
            profiles = self._profiles()
            self._tolerances(models, profiles)
            programs = self._programs(profiles, benches)
        with audit_context(actor=self.operator, reason="demo data"):
            self._runs(models, benches, programs)
            self._deterministic(models, benches)
            demo_live_run(
                device=Device.objects.filter(device_model=models["inclinometer"])
                .order_by("pk")
                .all()[0],
                like=programs["roll"],
                operator=self.operator,
                lead=self.lead,
                folder=self.tmp,
                fs=FS_HZ,
            )
        with audit_context(actor=self.lead, reason="demo data"):
            self._sea_trials(models, profiles, programs)
            demo_type_tests(
                models={"gyro": models["gyrocompass"], "compass": models["magnetic-compass"]},
                folder=self.tmp,
                lead=self.lead,
                operator=self.operator,
            )
        if not ValidationReport.objects.exists():
            # the quick pack, so the demo's certificates name a validation report in force
            ensure_signing_key()  # the report is signed with the certificates' key
            validation_run(user=users["admin"], quick=True)
        self._certificates(programs)
        self._lab_records(models, benches, programs, profiles)

    # -- people and things ------------------------------------------------------------------
    def _users(self) -> dict[str, User]:
        out = {}
        for username, role, first, last in USERS:
            user, created = User.objects.get_or_create(
                username=username,
                defaults={
                    "first_name": first,
                    "last_name": last,
                    "email": f"{username}@dynerr.example",
                },
            )
            if created or not user.check_password(self.password):
                user.set_password(self.password)
                user.save()
            # The admin role reaches the Django admin; staff status is what its login form asks.
            if role == roles.ADMIN and not user.is_staff:
                user.is_staff = True
                user.save(update_fields=["is_staff"])
            # get_or_create: a flushed database (manage.py flush) has lost the role groups
            # the core migration made; roles are the groups' names alone
            user.groups.add(Group.objects.get_or_create(name=role)[0])
            out[username] = user
        return out

    def _devices(self) -> dict[str, DeviceModel]:
        types = {}
        for code, name, kind, quantity in TYPES:
            types[code] = DeviceType.objects.filter(code=code).first() or device_type_create(
                code=code, name=name, kind=kind, quantity=quantity, user=self.lead
            )
        models = {}
        for type_code, maker, name, desc in MODELS:
            models[type_code] = DeviceModel.objects.filter(
                manufacturer=maker, name=name
            ).first() or device_model_create(
                device_type=types[type_code],
                manufacturer=maker,
                name=name,
                description=desc,
                resolution_deg=RESOLUTIONS.get(name),
                user=self.lead,
            )
        by_name = {m.name: m for m in models.values()}
        for code, model_name, n, prefix, produced in BATCHES:
            model = by_name[model_name]
            batch = ProductionBatch.objects.filter(code=code).first() or batch_create(
                device_model=model, code=code, produced_on=produced, user=self.lead
            )
            for i in range(1, n + 1):
                serial = f"{prefix}{i:03d}"
                if not Device.objects.filter(device_model=model, serial=serial).exists():
                    device_create(
                        device_model=model,
                        serial=serial,
                        batch=batch,
                        firmware="1.4.2" if i % 2 else "1.5.0",
                        received_on=produced + dt.timedelta(days=30),
                        user=self.lead,
                    )
        return models

    def _benches(self) -> dict[str, Bench]:
        today = timezone.localdate()
        spec: dict[str, dict[str, Any]] = {
            "roll-1": {
                "name": "Roll bench No. 1",
                "axis": "roll",
                "max_angle_deg": 30.0,
                "max_rate_dps": 40.0,
                "max_accel_dps2": 120.0,
                "f_min_hz": 0.01,
                "f_max_hz": 2.0,
                "reference_sensor": "Renishaw RESOLUTE encoder, 0.0005°",
                "calibration_certificate": "CAL-2025-114",
                # certificate: U = 0.002° (k = 2), scale ±0.05 %, time stamps ±2 ms
                "ref_uncertainty_deg": 0.002,
                "ref_uncertainty_k": 2.0,
                "ref_scale_error": 0.0005,
                "timing_uncertainty_s": 0.002,
                "calibrated_on": today - dt.timedelta(days=120),
                "calibration_due": today + dt.timedelta(days=245),
            },
            "yaw-1": {
                "name": "Yaw bench No. 1",
                "axis": "yaw",
                "max_angle_deg": 180.0,
                "max_rate_dps": 30.0,
                "max_accel_dps2": 60.0,
                "f_min_hz": 0.005,
                "f_max_hz": 1.0,
                "reference_sensor": "Heidenhain RCN 8380 encoder, 0.0001°",
                "calibration_certificate": "CAL-2025-087",
                "ref_uncertainty_deg": 0.001,
                "ref_uncertainty_k": 2.0,
                "ref_scale_error": 0.0002,
                "timing_uncertainty_s": 0.005,
                "calibrated_on": today - dt.timedelta(days=200),
                "calibration_due": today + dt.timedelta(days=165),
            },
            "roll-2": {
                "name": "Roll bench No. 2 (calibration overdue)",
                "axis": "roll",
                "max_angle_deg": 20.0,
                "max_rate_dps": 30.0,
                "max_accel_dps2": 90.0,
                "f_min_hz": 0.02,
                "f_max_hz": 1.5,
                "reference_sensor": "optical encoder, 0.001°",
                "calibration_certificate": "CAL-2024-051",
                "calibrated_on": today - dt.timedelta(days=420),
                "calibration_due": today - dt.timedelta(days=55),
            },
        }
        return {
            code: Bench.objects.filter(code=code).first()
            or bench_create(code=code, user=self.lead, **kw)
            for code, kw in spec.items()
        }

    def _profiles(self) -> dict[str, SeaStateProfile]:
        out = {}
        for axis in ("roll", "yaw"):
            family = f"paper-vessel-{axis}"
            existing = SeaStateProfile.objects.filter(family=family).order_by("-version").first()
            if existing:
                out[axis] = existing
                continue
            ref = paper_vessel_profile(axis)
            m = ref.meta
            out[axis] = profile_create_parametric(
                name=f"100-tonne vessel, sea state 3–4 ({axis})",
                family=family,
                axis=axis,
                model=m["model"],
                hs_m=m["hs_m"],
                tp_s=m["tp_s"],
                gamma=m["gamma"],
                roll_period_s=m["natural_period_s"],
                damping=m["damping"],
                slope_coefficient=m["slope_coefficient"],
                vessel="100-tonne patrol vessel",
                displacement_t=100.0,
                band=ref.band,
                user=self.lead,
            )
        return out

    def _tolerances(self, models, profiles) -> None:
        """Tolerances from the standards' presets (certificates.presets), fixed before the runs.

        Inclinometer: MSC.363(92) (1° or 5 % of reading, k = 2), guarded acceptance; magnetic
        compass: A.382(X) / MSC.116(73) ±1.5° (k = 2), the non-binary rule; gyrocompass:
        ISO 22090-1 ±1.5°·sec φ at the lab's latitude (59.9° N), simple acceptance.
        """
        plan = {
            "inclinometer": ("imo-msc363-inclinometer", DecisionRule.GUARDED, None),
            "magnetic-compass": ("imo-a382-magnetic", DecisionRule.NON_BINARY, None),
            "gyrocompass": ("iso-22090-1-gyro", DecisionRule.SIMPLE, LAB_LATITUDE_DEG),
        }
        for type_code, model in models.items():
            axis = "roll" if type_code == "inclinometer" else "yaw"
            profile = profiles[axis]
            if Tolerance.objects.filter(device_model=model, profile=profile).exists():
                continue
            preset, rule, latitude = plan[type_code]
            tolerance_create_from_preset(
                actor=self.lead,
                preset=preset,
                device_model=model,
                profile=profile,
                decision_rule=rule,
                latitude_deg=latitude,
                reason="demo data",
            )

    def _programs(self, profiles, benches) -> dict[str, BenchProgram]:
        out = {}
        for key, axis, bench_code, seed in (
            ("roll", "roll", "roll-1", 2025),
            ("yaw", "yaw", "yaw-1", 2026),
            ("roll-old", "roll", "roll-2", 2027),
        ):
            code = f"demo-{key}-{seed}"
            out[key] = BenchProgram.objects.filter(code=code).first() or program_create(
                profile=profiles[axis],
                bench=benches[bench_code],
                seed=seed,
                duration_s=DURATION_S,
                on_exceed="scale",
                user=self.lead,
                code=code,
                notes="demo program, 15 minutes",
            )
        return out

    # -- runs -------------------------------------------------------------------------------
    def _simulated_log(
        self,
        program: BenchProgram,
        device,
        *,
        seed: int,
        name: str,
        heading_base: float | None = None,
    ):
        sim = simulate.simulate_run(
            analysis_program(program),
            device,
            fs=FS_HZ,
            seed=seed,
            **({"base_heading_deg": heading_base} if heading_base is not None else {}),
        )
        path = simulate.write_csv(sim, self.tmp / name)
        return sim, _upload(path)

    def _runs(self, models, benches, programs) -> int:
        now = timezone.now()
        n = 0
        plan: list[tuple[Device, Any, Any, float | None]] = []
        for i, dev in enumerate(
            Device.objects.filter(device_model=models["inclinometer"]).order_by("serial")
        ):
            # A spread of devices: most fine, one noisy, one slow.
            params = {"noise_deg": 0.02 + 0.004 * (i % 4), "natural_hz": 5.0 - 0.3 * (i % 3)}
            if i == 7:
                params["noise_deg"] = 0.12
            plan.append(
                (dev, programs["roll"], simulate.make_device("inclinometer", **params), None)
            )
        for i, dev in enumerate(
            Device.objects.filter(device_model=models["magnetic-compass"]).order_by("serial")
        ):
            params = {"natural_period_s": 12.0 + 1.5 * (i % 3), "drift_deg": 0.4 + 0.1 * (i % 2)}
            plan.append(
                (dev, programs["yaw"], simulate.make_device("compass", **params), 355.0 + i)
            )
        first_inc = plan[0][0]
        plan.append((first_inc, programs["roll-old"], simulate.make_device("inclinometer"), None))
        for k, (dev, program, model, base) in enumerate(plan):
            if dev.bench_runs.filter(program=program).exists():
                continue
            _sim, log = self._simulated_log(
                program,
                model,
                seed=100 + k,
                name=f"{dev.serial}_{program.bench.code}.csv",
                heading_base=base,
            )
            run = bench_run_create(
                device=dev,
                bench=program.bench,
                operator=self.operator,
                log=log,
                program=program,
                tested_at=now - dt.timedelta(days=45 - 2 * k, hours=k % 5),
            )
            run = bench_run_analyse(run_id=run.pk)
            if run.status != Status.DONE:
                self.stderr.write(f"run {run.pk} of {dev}: {run.status} {run.error}")
            n += 1
        return n

    def _deterministic(self, models, benches) -> None:
        device = (
            Device.objects.filter(device_model=models["inclinometer"]).order_by("serial").first()
        )
        if DeterministicSeries.objects.filter(device=device).exists():
            return
        model = simulate.make_device("inclinometer")
        files = []
        for amp in (2.0, 5.0, 10.0):
            for per in (3.0, 5.0, 7.0, 10.0):
                sim = simulate.simulate_harmonic(
                    model,
                    amplitude_deg=amp,
                    period_s=per,
                    fs=FS_HZ,
                    duration_s=per * 10,
                    seed=int(amp * 100 + per),
                )
                path = simulate.write_csv(sim, self.tmp / f"A{amp:g}_T{per:g}.csv")
                files.append(_upload(path))
        assert device is not None  # the demo's devices are made before their series
        series = deterministic_series_create(
            device=device,
            bench=benches["roll-1"],
            operator=self.operator,
            files=files,
            tested_at=timezone.now() - dt.timedelta(days=50),
        )
        deterministic_series_analyse(series_id=series.pk)

    # -- sea trials -------------------------------------------------------------------------
    def _sea_trials(self, models, profiles, programs) -> None:
        real = _real_data_dir() / NBP
        gyro_model = models["gyrocompass"]
        if not SeaTrialReference.objects.filter(device_model=gyro_model).exists():
            device = Device.objects.filter(device_model=gyro_model).order_by("serial").first()
            if (real / "NBP1406_gyr1-2014-08-01.log").exists():
                ref = sea_trial_create(
                    name="RVIB N.B. Palmer NBP1406: gyrocompass vs Seapath 330",
                    device_model=gyro_model,
                    device=device,
                    vessel="RVIB Nathaniel B. Palmer",
                    displacement_t=6800.0,
                    axis="yaw",
                    reference_instrument="Kongsberg Seapath 330 GNSS/INS",
                    trial_date=dt.date(2014, 8, 1),
                    reference_log=_upload(real / "NBP1406_s330-2014-08-01.log"),
                    device_log=_upload(real / "NBP1406_gyr1-2014-08-01.log"),
                    profile=profiles["yaw"],
                    user=self.lead,
                )
            else:
                self.stdout.write(f"{real} is absent: the gyrocompass trial is simulated")
                ref = self._simulated_trial(
                    name="Simulated gyrocompass trial",
                    model=gyro_model,
                    device=device,
                    program=programs["yaw"],
                    sim_device=simulate.make_device(
                        "compass", natural_period_s=4.0, drift_deg=0.1, quantization_deg=0.01
                    ),
                    base=10.0,
                    profile=profiles["yaw"],
                )
            ref = sea_trial_analyse(reference_id=ref.pk)
            if ref.status == Status.DONE and ref.derived_profile_id is None:
                sea_trial_derive_profile(
                    reference=ref,
                    name=f"{ref.vessel} yaw (from trial)",
                    family="palmer-yaw-trial",
                    user=self.lead,
                )
        # The paper's sea trials on the 100-tonne vessel (simulated here): σ at sea beside the
        # bench σ for the same model and profile.
        for key, sim_device, base in (
            ("inclinometer", simulate.make_device("inclinometer", noise_deg=0.03), None),
            ("magnetic-compass", simulate.make_device("compass"), 120.0),
        ):
            model = models[key]
            if SeaTrialReference.objects.filter(device_model=model).exists():
                continue
            axis = "roll" if key == "inclinometer" else "yaw"
            ref = self._simulated_trial(
                name=f"100-tonne vessel trial, {model.name} (simulated)",
                model=model,
                device=None,
                program=programs[axis],
                sim_device=sim_device,
                base=base,
                profile=profiles[axis],
            )
            sea_trial_analyse(reference_id=ref.pk)

    # -- certificates -----------------------------------------------------------------------
    def _certificates(self, programs) -> None:
        """Issued certificates for some runs (operator prepares, lead signs with the demo
        password), one revoked and replaced; the run on the overdue bench stays uncertified."""
        if Certificate.objects.exists():
            return
        ensure_signing_key()  # settings.CERT_SIGNING_P12; a self-signed demo key
        issued = []
        for key, n in (("roll", 4), ("yaw", 2)):
            runs = (
                BenchRun.objects.filter(program=programs[key], status=Status.DONE)
                .select_related("device")
                .order_by("tested_at")[:n]
            )
            for run in runs:
                tol = csel.tolerances_for_run(run=run).first()
                if tol is None or not all(
                    c.ok for c in csel.certification_conditions(run=run, tolerance=tol)
                ):
                    continue
                draft = csvc.certificate_prepare(run=run, tolerance=tol, prepared_by=self.operator)
                issued.append(
                    csvc.certificate_sign(
                        certificate=draft, signer=self.lead, password=self.password
                    )
                )
        if issued:
            old = issued[0]
            csvc.certificate_revoke(
                certificate=old,
                actor=self.lead,
                password=self.password,
                reason="demo: the device firmware was recorded wrongly",
            )
            draft = csvc.certificate_prepare(
                run=old.run, tolerance=old.tolerance, prepared_by=self.operator, supersedes=old
            )
            csvc.certificate_sign(certificate=draft, signer=self.lead, password=self.password)

    # -- every record the lab keeps (issue 17) ----------------------------------------------
    def _lab_records(self, models, benches, programs, profiles) -> None:
        inc = models["inclinometer"]
        with audit_context(actor=self.lead, reason="demo data"):
            customer = self._customer()
            self._environment_limits(inc)
            standards = self._standards(benches)
        with audit_context(actor=self.operator, reason="demo data"):
            self._environments(inc)
        receiver = _DemoReceiver("")
        with receiver.patched():
            subscriber = self._webhook_subscriber()
            receiver.secret = subscriber.secret
            self._certified_run(inc, customer, programs["roll"])
            self._impact_review(models["magnetic-compass"], standards["yaw-1-encoder"], programs)
        if subscriber.active:  # paused: make run's worker never posts to it
            webhook_subscriber_update(subscriber=subscriber, user=self.lead, active=False)
        self._nonconformance(inc, profiles["roll"])

    def _customer(self) -> Customer:
        customer = Customer.objects.filter(name=CUSTOMER).first() or customer_create(
            user=self.lead,
            name=CUSTOMER,
            address="Kanonersky Island 19, 198184 Saint Petersburg",
            contact_name="Irina Volkova",
            contact_email="i.volkova@baltic-shipyard.example",
            contact_phone="+7 812 555 01 47",
        )
        batch = ProductionBatch.objects.get(code="INC-2025-02")
        if batch.customer_id is None:
            customer_assign(
                customer=customer, user=self.lead, batches=[batch], order_reference=ORDER
            )
        return customer

    def _environment_limits(self, model: DeviceModel) -> None:
        if model.env_temperature_min_c is not None:
            return
        for field, value in INC_LIMITS.items():  # as the admin form sets them
            setattr(model, field, value)
        model.full_clean()
        model.save(update_fields=list(INC_LIMITS))

    def _environments(self, model: DeviceModel) -> None:
        """The conditions of every INC-200 run; the one on the overdue bench outside them."""
        runs = BenchRun.objects.filter(
            device__device_model=model, ambient_temperature_c__isnull=True
        ).select_related("bench")
        for k, run in enumerate(runs.order_by("pk")):
            hot = run.bench.code == "roll-2"
            bench_run_record_environment(
                run=run,
                operator=self.operator,
                temperature=OUT_OF_LIMITS_C if hot else 20.5 + 0.3 * (k % 5),
                humidity=45.0 + 2.0 * (k % 4),
                supply_voltage=24.0 + 0.1 * (k % 3),
            )

    def _standards(self, benches) -> dict[str, ReferenceStandard]:
        out = {}
        for code, bench_code, name, maker, model_name, serial in STANDARDS:
            standard = ReferenceStandard.objects.filter(code=code).first()
            if standard is None:
                bench = benches[bench_code]
                standard = standard_create(
                    code=code,
                    name=name,
                    manufacturer=maker,
                    model_name=model_name,
                    serial=serial,
                    bench=bench,
                    user=self.lead,
                )
                issuer = "D. I. Mendeleyev Institute for Metrology (VNIIM)"
                standard_calibration_record(
                    standard=standard,
                    calibrated_on=bench.calibrated_on,
                    due_on=bench.calibration_due,
                    certificate_number=bench.calibration_certificate,
                    issuer=issuer,
                    uncertainty_deg=bench.ref_uncertainty_deg,
                    uncertainty_k=bench.ref_uncertainty_k or 2.0,
                    file=_calibration_pdf(
                        bench.calibration_certificate,
                        f"{maker} {model_name} {serial}",
                        issuer,
                        bench.calibrated_on,
                    ),
                    user=self.lead,
                )
            out[code] = standard
        return out

    def _webhook_subscriber(self) -> WebhookSubscriber:
        return WebhookSubscriber.objects.filter(url=WEBHOOK_URL).first() or (
            webhook_subscriber_create(
                name="Baltic Shipyard QA system (demo; paused)",
                url=WEBHOOK_URL,
                events=["run.done", "certificate.issued", "certificate.revoked"],
                user=self.lead,
            )
        )

    def _new_run(self, device, program, *, seed: int, days_ago: int, environment=None):
        sim_device = simulate.make_device(
            "inclinometer" if program.bench.axis == "roll" else "compass"
        )
        _sim, log = self._simulated_log(
            program,
            sim_device,
            seed=seed,
            name=f"{device.serial}_{program.bench.code}_c.csv",
            heading_base=None if program.bench.axis == "roll" else 200.0,
        )
        with audit_context(actor=self.operator, reason="demo data"):
            run = bench_run_create(
                device=device,
                bench=program.bench,
                operator=self.operator,
                log=log,
                program=program,
                environment=environment,
                tested_at=timezone.now() - dt.timedelta(days=days_ago),
            )
            return bench_run_analyse(run_id=run.pk)

    def _issue(self, run) -> Certificate | None:
        tol = csel.tolerances_for_run(run=run).first()
        bad = (
            []
            if tol is None
            else [c for c in csel.certification_conditions(run=run, tolerance=tol) if not c.ok]
        )
        if tol is None or bad:
            self.stderr.write(f"run {run.pk} cannot be certified: {bad or 'no tolerance'}")
            return None
        draft = csvc.certificate_prepare(run=run, tolerance=tol, prepared_by=self.operator)
        return csvc.certificate_sign(certificate=draft, signer=self.lead, password=self.password)

    def _certified_run(self, model, customer, program) -> None:
        """A run of the customer's device, its conditions recorded, on the bench whose
        reference standard is registered: its certificate shows all three."""
        device = Device.objects.get(device_model=model, serial="INC25B003")
        if device.bench_runs.filter(reference_links__isnull=False).exists():
            return
        run = self._new_run(
            device,
            program,
            seed=300,
            days_ago=2,
            environment={"temperature": 21.4, "humidity": 46.0, "supply_voltage": 24.1},
        )
        self._issue(run)

    def _impact_review(self, model, standard, programs) -> None:
        """A compass certified on the yaw bench, whose encoder is then found out of tolerance
        since before that run: the lead reviews the certificate (no effect, with the reason)."""
        if ImpactReview.objects.filter(standard=standard).exists():
            return
        device = Device.objects.filter(device_model=model).order_by("serial").last()
        run = self._new_run(device, programs["yaw"], seed=301, days_ago=3)
        certificate = self._issue(run)
        if certificate is None:
            return
        standard_mark_out_of_tolerance(
            standard=standard,
            since=timezone.localdate() - dt.timedelta(days=10),
            reason="interim check: 0.012° beyond its specification at 170° (demo)",
            user=self.lead,
        )
        impact_review_record(
            standard=standard,
            certificate=certificate,
            decision=ImpactReview.Decision.NO_EFFECT,
            reason="the encoder's 0.012° error is under 2 % of the device's σ and of the "
            "1.5° limit: the verdict stands (demo)",
            reviewer=self.lead,
            password=self.password,
        )

    def _nonconformance(self, model, profile) -> None:
        """What the control chart of the INC-200 signals; the noisy device's run (σ far above
        the others) opened by the lead when the chart's rules find nothing on the demo's few
        points."""
        if NonConformance.objects.exists():
            return
        if nonconformances_check(device_model_id=model.pk, profile_id=profile.pk):
            return
        noisy = (
            BenchRun.objects.filter(device__device_model=model, status=Status.DONE)
            .select_related("device__batch", "result")
            .order_by("-result__sigma_deg")
            .first()
        )
        # the demo's runs are analysed before this, and every demo device is in a batch
        assert noisy is not None and noisy.device.batch is not None
        with audit_context(actor=self.lead, reason="demo data"):
            nonconformance_open(
                batch=noisy.device.batch,
                rule="manual",
                first_run=noisy,
                points=[
                    {
                        "run_id": noisy.pk,
                        "serial": noisy.device.serial,
                        "sigma_deg": noisy.result.sigma_deg,
                    }
                ],
                description=f"{noisy.device.serial}: σ {noisy.result.sigma_deg:.3f}° far above "
                "the batch's other devices; held for investigation (demo).",
                user=self.lead,
            )

    def _simulated_trial(self, *, name, model, device, program, sim_device, base, profile):
        sim = simulate.simulate_run(
            analysis_program(program),
            sim_device,
            fs=FS_HZ,
            seed=77,
            **({"base_heading_deg": base} if base is not None else {}),
        )
        stem = model.name.lower().replace(" ", "-")
        info = simulate.write_pair(
            sim,
            self.tmp / f"{stem}-reference.csv",
            self.tmp / f"{stem}-device.nmea",
            clock_offset_s=0.0,
        )
        axis = profile.axis
        return sea_trial_create(
            name=name,
            device_model=model,
            device=device,
            vessel="100-tonne patrol vessel",
            displacement_t=100.0,
            axis=axis,
            reference_instrument="FOG strapdown INS" if axis == "roll" else "gyrocompass",
            trial_date=timezone.localdate() - dt.timedelta(days=90),
            reference_log=_upload(Path(info["bench_path"])),
            device_log=_upload(Path(info["device_path"])),
            profile=profile,
            user=self.lead,
        )
