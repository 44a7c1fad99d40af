"""A small, fully known world for the statistics tests.

Every σ, mean and date is chosen by the test, so the expected figures are computed directly
(numpy, or by hand) from the same numbers, never read back from the code under test.
"""

from __future__ import annotations

import datetime as dt
import itertools

from django.contrib.auth.models import Group, User
from django.utils import timezone

from dynerr_web.certification.models import Certificate, Tolerance
from dynerr_web.insight.stats.maintenance import deferred
from dynerr_web.lab.benches.models import Bench
from dynerr_web.lab.seastates.models import SeaStateProfile
from dynerr_web.registry.models import Device, DeviceModel, DeviceType, ProductionBatch
from dynerr_web.testing.benchruns.models import AnalysisResult, BenchRun, Method, Status
from dynerr_web.testing.seatrials.models import SeaTrialReference

T0 = timezone.make_aware(dt.datetime(2025, 3, 3, 9, 0))


def make_user(username: str, *roles: str) -> User:
    user = User.objects.create_user(username=username, password="pw-" + username)
    for r in roles:
        user.groups.add(Group.objects.get_or_create(name=r)[0])  # a flushed database has none
    return user


def bands(drift: float, motion: float, noise: float) -> dict:
    """The ``bands`` part of ``Evaluation.to_dict()`` (analysis.spectral) for given fractions."""
    return {
        name: {"name": name, "fraction": frac, "sigma_deg": frac, "variance_deg2": frac}
        for name, frac in (("drift", drift), ("motion", motion), ("noise", noise))
    }


class World:
    """Models, benches, profiles, tolerances; devices and runs made on demand."""

    def __init__(self):
        self._serial = itertools.count(1)
        self._seq = itertools.count(1)
        self.operator = make_user("op", "qa_operator")
        self.operator2 = make_user("op2", "qa_operator")
        incl = DeviceType.objects.create(
            code="incl", name="Inclinometer", kind="inclinometer", quantity="roll"
        )
        comp = DeviceType.objects.create(
            code="comp", name="Compass", kind="magnetic_compass", quantity="heading"
        )
        self.model = DeviceModel.objects.create(device_type=incl, manufacturer="Acme", name="IN-1")
        self.model2 = DeviceModel.objects.create(device_type=comp, manufacturer="Acme", name="MC-2")
        self.bench = self._bench("b1")
        self.bench2 = self._bench("b2")
        self.profile = self._profile("roll-4")
        self.profile2 = self._profile("roll-6")
        self.tolerance = Tolerance.objects.create(
            device_model=self.model, profile=self.profile, name="IN-1 roll", sigma_limit_deg=0.5
        )
        self.tolerance2 = Tolerance.objects.create(
            device_model=self.model2,
            profile=self.profile,
            name="MC-2 roll",
            sigma_limit_deg=2.0,
            mean_limit_deg=0.5,
        )

    def _bench(self, code: str) -> Bench:
        return Bench.objects.create(
            code=code,
            name=code,
            axis="roll",
            max_angle_deg=30,
            max_rate_dps=20,
            max_accel_dps2=50,
            f_min_hz=0.02,
            f_max_hz=1.0,
            reference_sensor="encoder",
            calibration_due=dt.date(2030, 1, 1),
        )

    def _profile(self, family: str) -> SeaStateProfile:
        return SeaStateProfile.objects.create(
            family=family,
            name=family,
            axis="roll",
            source="parametric",
            spectrum={"f": [0.1, 0.2], "G": [1.0, 1.0]},
            band_lo_hz=0.05,
            band_hi_hz=0.5,
            sigma_deg=3.0,
        )

    def batch(
        self, code: str, model: DeviceModel | None = None, produced_on: dt.date | None = None
    ) -> ProductionBatch:
        return ProductionBatch.objects.create(
            device_model=model or self.model, code=code, produced_on=produced_on
        )

    def device(
        self, batch: ProductionBatch | None = None, model: DeviceModel | None = None
    ) -> Device:
        model = model or (batch.device_model if batch else self.model)
        return Device.objects.create(
            device_model=model, batch=batch, serial=f"S{next(self._serial):05d}"
        )

    def run(
        self,
        device: Device,
        sigma: float | None,
        *,
        mean: float = 0.0,
        at: dt.datetime | None = None,
        bench: Bench | None = None,
        profile: SeaStateProfile | None = None,
        operator: User | None = None,
        status: str = Status.DONE,
        method: str = Method.SPECTRAL,
        motion_valid: bool | None = True,
        bench_in_calibration: bool | None = True,
        band_split: tuple[float, float, float] | None = None,
        findings: list[str] | None = None,
        duration_s: float = 900.0,
        ci_high_factor: float = 1.1,
    ) -> BenchRun:
        """A run; ``at`` defaults to one hour after the previous run made here. The statistics
        rows are rewritten once, when run and result are both saved (``deferred``)."""
        with deferred():
            return self._run(
                device,
                sigma,
                mean=mean,
                at=at,
                bench=bench,
                profile=profile,
                operator=operator,
                status=status,
                method=method,
                motion_valid=motion_valid,
                bench_in_calibration=bench_in_calibration,
                band_split=band_split,
                findings=findings,
                duration_s=duration_s,
                ci_high_factor=ci_high_factor,
            )

    def _run(
        self,
        device,
        sigma,
        *,
        mean,
        at,
        bench,
        profile,
        operator,
        status,
        method,
        motion_valid,
        bench_in_calibration,
        band_split,
        findings,
        duration_s,
        ci_high_factor,
    ) -> BenchRun:
        seq = next(self._seq)
        run = BenchRun.objects.create(
            device=device,
            bench=bench or self.bench,
            profile=profile or self.profile,
            method=method,
            operator=operator or self.operator,
            tested_at=at or T0 + dt.timedelta(hours=seq),
            status=status,
            motion_valid=motion_valid,
            bench_in_calibration=bench_in_calibration,
            sigma_deg=sigma,
            mean_deg=mean if sigma is not None else None,
        )
        if status == Status.DONE and sigma is not None:
            # Every finished run has its result, as in the application: the verdict is the
            # run's standing (certificates.standing), which reads the result. It meets every
            # condition of certification unless the test says otherwise (``duration_s``).
            summary: dict = {
                "sigma_deg": sigma,
                "mean_deg": mean,
                "dof_sigma": 40.0,
                # A short record resolves less: resolution 1/(0.1·T) (maximum lag T/10).
                "resolution_hz": 10.0 / duration_s,
                "motion_band_hz": [0.05, 0.5],
                "findings": findings or [f"finding of run {run.pk}"],
            }
            if band_split is not None:
                summary["bands"] = bands(*band_split)
            AnalysisResult.objects.create(
                run=run,
                analysis_version="test",
                params={},
                sigma_deg=sigma,
                mean_deg=mean,
                rms_deg=(sigma**2 + mean**2) ** 0.5,
                sigma_time_deg=sigma,
                sigma_ci_low_deg=sigma * 0.9,
                sigma_ci_high_deg=sigma * ci_high_factor,
                dof=40,
                n=1000,
                fs_hz=10,
                duration_s=duration_s,
                summary=summary,
                content_sha256="0" * 64,
            )
        return run

    def certificate(
        self,
        run: BenchRun,
        verdict: str,
        *,
        state: str = Certificate.State.ISSUED,
        tolerance: Tolerance | None = None,
        issued_at: dt.datetime | None = None,
    ) -> Certificate:
        n = next(self._seq)
        issued_at = issued_at or (run.tested_at + dt.timedelta(days=1))
        revoked = state == Certificate.State.REVOKED
        return Certificate.objects.create(
            run=run,
            tolerance=tolerance or self.tolerance,
            state=state,
            number=f"T-{n:05d}",
            year=2025,
            seq=n,
            verdict=verdict,
            prepared_by=self.operator,
            signed_at=issued_at,
            issued_at=issued_at,
            pdf_sha256="a" * 64,
            signature_hash="b" * 64,
            revoked_at=issued_at if revoked else None,
            revoke_reason="wrong serial" if revoked else "",
        )

    def sea_trial(
        self, model: DeviceModel, profile: SeaStateProfile, sigma: float, status: str = Status.DONE
    ) -> SeaTrialReference:
        return SeaTrialReference.objects.create(
            name=f"trial {sigma}",
            device_model=model,
            vessel="RV Test",
            axis="roll",
            reference_instrument="FOG INS",
            trial_date=dt.date(2024, 9, 1),
            profile=profile,
            status=status,
            sigma_deg=sigma,
            mean_deg=0.0,
        )


def seed_group(
    world: World,
    sigmas,
    *,
    batch=None,
    bench=None,
    profile=None,
    means=None,
    start: dt.datetime | None = None,
) -> list[BenchRun]:
    """One device per σ, one run each, tested an hour apart in the order given (the
    statistics rows rewritten once, at the end: ``deferred``)."""
    batch = batch or world.batch(f"G{next(world._seq):04d}")
    start = start or T0
    runs = []
    with deferred():
        for i, s in enumerate(sigmas):
            runs.append(
                world.run(
                    world.device(batch),
                    float(s),
                    mean=0.0 if means is None else float(means[i]),
                    at=start + dt.timedelta(hours=i),
                    bench=bench,
                    profile=profile,
                )
            )
    return runs
