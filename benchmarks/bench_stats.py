"""Server time and SQL query count of the statistics dashboard and batch page at volume.

Run (PostgreSQL, a database of its own)::

    createdb -h 127.0.0.1 -U postgres dynerr_stats_bench     # once per seeding
    DATABASE_URL=postgres://postgres@127.0.0.1:5432/dynerr_stats_bench \\
        .venv/bin/python benchmarks/bench_stats.py [--requests 30] [--scale 1] [--reuse]
    # 100 000 devices, 1 000 000 runs:
    ... bench_stats.py --devices 100000 --runs 1000000 --requests 10
    # smoke run (CI): a tenth of the data, 3 requests, nothing timed is asserted
    ... bench_stats.py --quick

It migrates the configured database, seeds 10 000 devices in 200 batches with 50 000 bench runs
(times ``--scale``; every row is named ``bench-stats…``/``BS-…``), a third of the devices
with an issued certificate, and times requests made in-process with Django's test Client
(``force_login`` as a manager): the dashboard unfiltered, the dashboard for one device model
and profile, and a batch page, plus ``selectors.dashboard()`` alone for both filters. The
pages are timed in interleaved rounds (one request of each per round, ``--requests`` rounds),
so a burst of load on a shared machine spreads over all of them. It reports the median and
95th percentile of the server time and the SQL query count (``CaptureQueriesContext``) —
first on a tenth of the data, then on all of it, so a count that grows with the data shows
(exit status 1). The seeding recomputes the statistics' maintained rows (``CountingRun``,
``RunTally``) as the signals would have. Target: dashboard
p95 ≤ 300 ms at 10 000 / 50 000 and ≤ 1 s at 100 000 / 1 000 000, the same query count at
every size.

Seeding writes with plain INSERTs only (:class:`_Inserter`: ``COPY`` on PostgreSQL): analysis
results and certificates are append-only, their querysets refuse ``bulk_create()``, and no
audit entry is written for these rows (benchmark data, in a database of its own).

The rows stay: issued certificates can never be deleted (the certificates app's database
guard), which is why the benchmark wants a database of its own. ``--reuse`` measures the rows
an earlier run left (no seeding, one size only); to seed again, recreate the database.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("DJANGO_SETTINGS_MODULE", "dynerr_web.settings")
os.environ.setdefault("DYNERR_ENV", "dev")
os.environ.setdefault("DEBUG", "0")

import django

django.setup()

from django.contrib.auth.models import Group, User  # noqa: E402
from django.core.management import call_command  # noqa: E402
from django.db import connection, transaction  # noqa: E402
from django.test import Client  # noqa: E402
from django.test.utils import CaptureQueriesContext  # noqa: E402
from django.utils import timezone  # noqa: E402

from dynerr_web.certification.models import Certificate, Tolerance  # noqa: E402
from dynerr_web.insight.stats import selectors  # noqa: E402
from dynerr_web.insight.stats.filters import StatsFilter  # noqa: E402
from dynerr_web.insight.stats.maintenance import refresh_devices  # noqa: E402
from dynerr_web.lab.benches.models import Bench  # noqa: E402
from dynerr_web.lab.seastates.models import SeaStateProfile  # noqa: E402
from dynerr_web.registry.models import (  # noqa: E402
    Device,
    DeviceModel,
    DeviceType,
    ProductionBatch,
)
from dynerr_web.testing.benchruns.models import AnalysisResult, BenchRun  # noqa: E402
from dynerr_web.testing.seatrials.models import SeaTrialReference  # noqa: E402

TAG = "bench-stats"
SERIAL = "BS-"
#: The full size: 10 000 devices in 200 batches, 50 000 runs (``--scale`` multiplies them).
N_DEVICES, N_BATCHES, N_RUNS = 10_000, 200, 50_000
N_MODELS, N_PROFILES, N_BENCHES, N_OPERATORS = 5, 3, 6, 8
#: Typical device σ per model, ° (inclinometers ~0.3°, compasses ~1.2°: METHOD.md's values).
MODEL_SIGMA = (0.30, 0.45, 1.20, 0.80, 0.36)
T_START = timezone.make_aware(dt.datetime(2024, 1, 8, 8, 0))
#: Runs built and inserted at a time.
CHUNK = 50_000


@dataclass(frozen=True)
class Size:
    """How much the benchmark seeds: devices in batches of equal size, and runs."""

    devices: int
    batches: int
    runs: int

    @classmethod
    def scaled(cls, scale: float, devices: int | None = None, runs: int | None = None) -> Size:
        devices = round(N_DEVICES * scale) if devices is None else devices
        runs = round(N_RUNS * scale) if runs is None else runs
        # Batches of 50 devices, at least ten (a tenth is one batch or more), a multiple of ten.
        batches = max(10, round(devices / (N_DEVICES / N_BATCHES) / 10) * 10)
        if devices < batches or runs < devices:
            raise SystemExit(
                f"{devices} devices and {runs} runs: want at least {batches} "
                "devices and a run per device"
            )
        return cls(devices=devices - devices % batches, batches=batches, runs=runs)


# --------------------------------------------------------------------------------------------
# inserting: INSERT only, never bulk_create() of the immutable results


class _Inserter:
    """Rows of one model written with plain INSERTs (``COPY … FROM STDIN`` on PostgreSQL,
    multi-row ``INSERT`` elsewhere), their ids given here.

    The benchmark's only write path for results and certificates: ``AnalysisResult``'s
    immutable queryset refuses ``bulk_create()`` (each real result is saved one by one and
    audited), and the append-only guards let an INSERT through. Values pass through each
    field's ``pre_save``/``get_db_prep_save``, so defaults, ``auto_now_add`` and JSON columns
    come out as the ORM would write them, and a field added later is written too.
    Benchmark-only: no audit entry, no signal.
    """

    def __init__(self, model):
        self.model = model
        self.fields = list(model._meta.concrete_fields)
        self.table = connection.ops.quote_name(model._meta.db_table)
        self.columns = ", ".join(connection.ops.quote_name(f.column) for f in self.fields)
        with connection.cursor() as cur:
            cur.execute(f"SELECT MAX(id) FROM {self.table}")
            self.next_id = (cur.fetchone()[0] or 0) + 1

    def insert(self, objs) -> list:
        """Give `objs` (unsaved instances) ids and INSERT them; returns them."""
        rows = []
        for obj in objs:  # preparing rows to write, not computing statistics
            obj.pk = self.next_id
            self.next_id += 1
            rows.append(
                tuple(f.get_db_prep_save(f.pre_save(obj, True), connection) for f in self.fields)
            )
            obj._state.adding = False
        if not rows:
            return objs
        with connection.cursor() as cur:
            if connection.vendor == "postgresql":
                with cur.cursor.copy(f"COPY {self.table} ({self.columns}) FROM STDIN") as cp:
                    for r in rows:
                        cp.write_row(r)
            else:
                marks = ", ".join(["%s"] * len(self.fields))
                step = max(1, connection.ops.bulk_batch_size(self.fields, rows))
                for i in range(0, len(rows), step):
                    chunk = rows[i : i + step]
                    cur.execute(
                        f"INSERT INTO {self.table} ({self.columns}) VALUES "
                        + ", ".join([f"({marks})"] * len(chunk)),
                        [v for r in chunk for v in r],
                    )
        return objs

    def close(self) -> None:
        """Move the id sequence past the ids given here (PostgreSQL; SQLite follows alone)."""
        if connection.vendor == "postgresql":
            with connection.cursor() as cur:
                cur.execute(
                    "SELECT setval(pg_get_serial_sequence(%s, 'id'), %s)",
                    [self.model._meta.db_table, self.next_id - 1],
                )


# --------------------------------------------------------------------------------------------
# seeding


#: The tables seeded with :class:`_Inserter` (the small ones use ``bulk_create``).
_INSERTED = (ProductionBatch, Device, BenchRun, AnalysisResult, Certificate)


def _fixed_rows():
    """Users, types, models, profiles, benches, tolerances, sea trials (small tables)."""
    ops = [User(username=f"{TAG}-op{i}") for i in range(N_OPERATORS)]
    manager = User(username=f"{TAG}-manager")
    User.objects.bulk_create([*ops, manager])
    users = {u.username: u for u in User.objects.filter(username__startswith=TAG)}
    ops = [users[f"{TAG}-op{i}"] for i in range(N_OPERATORS)]
    manager = users[f"{TAG}-manager"]
    manager.groups.add(Group.objects.get(name="manager"))
    qa = Group.objects.get(name="qa_operator")
    for u in ops:
        u.groups.add(qa)
    types = DeviceType.objects.bulk_create(
        [
            DeviceType(
                code=f"{TAG}-incl",
                name="Bench-stats inclinometer",
                kind="inclinometer",
                quantity="roll",
            ),
            DeviceType(
                code=f"{TAG}-comp",
                name="Bench-stats compass",
                kind="magnetic_compass",
                quantity="heading",
            ),
        ]
    )
    models = DeviceModel.objects.bulk_create(
        [
            DeviceModel(
                device_type=types[0 if MODEL_SIGMA[i] < 0.6 else 1],
                manufacturer=TAG,
                name=f"M{i + 1}",
            )
            for i in range(N_MODELS)
        ]
    )
    profiles = SeaStateProfile.objects.bulk_create(
        [
            SeaStateProfile(
                family=f"{TAG}-p{i + 1}",
                name=f"{TAG} sea state {i + 3}",
                axis="roll",
                source="parametric",
                spectrum={"f": [0.05, 0.1, 0.2], "G": [1, 4, 1]},
                band_lo_hz=0.04,
                band_hi_hz=0.4,
                sigma_deg=2.0 + i,
            )
            for i in range(N_PROFILES)
        ]
    )
    benches = Bench.objects.bulk_create(
        [
            Bench(
                code=f"{TAG}-b{i + 1}",
                name=f"{TAG} bench {i + 1}",
                axis="roll",
                max_angle_deg=30,
                max_rate_dps=20,
                max_accel_dps2=50,
                f_min_hz=0.02,
                f_max_hz=1,
                reference_sensor="encoder",
                calibration_due=dt.date(2099, 1, 1),
            )
            for i in range(N_BENCHES)
        ]
    )
    tolerances = Tolerance.objects.bulk_create(
        [
            Tolerance(
                device_model=m,
                profile=p,
                name=f"{TAG} {m.name} {p.family}",
                sigma_limit_deg=round(MODEL_SIGMA[i] * (1.35 + 0.1 * j), 3),
                mean_limit_deg=0.5 if MODEL_SIGMA[i] > 0.6 else None,
            )
            for i, m in enumerate(models)
            for j, p in enumerate(profiles)
        ]
    )
    SeaTrialReference.objects.bulk_create(
        [
            SeaTrialReference(
                name=f"{TAG} trial {i}",
                device_model=m,
                vessel=f"{TAG} vessel",
                axis="roll",
                reference_instrument="FOG INS",
                trial_date=dt.date(2023, 9, 1),
                profile=p,
                status="done",
                sigma_deg=MODEL_SIGMA[i] * 0.8,
                mean_deg=0.0,
            )
            for i, m in enumerate(models)
            for p in profiles[:2]
        ]
    )
    return {
        "ops": ops,
        "manager": manager,
        "models": models,
        "profiles": profiles,
        "benches": benches,
        "tolerances": {(t.device_model_id, t.profile_id): t for t in tolerances},
    }


def _seed_part(
    fixed, rng, size: Size, *, batch_from: int, batch_to: int, runs: int, cert_seq: int
) -> int:
    """Batches ``batch_from … batch_to − 1``, their devices and ``runs`` runs among them,
    inserted in chunks of :data:`CHUNK` runs (memory stays flat at a million runs)."""
    per_batch = size.devices // size.batches
    models, profiles, benches, ops = (
        fixed["models"],
        fixed["profiles"],
        fixed["benches"],
        fixed["ops"],
    )
    ins = fixed["inserters"]
    batches = ins[ProductionBatch].insert(
        [
            ProductionBatch(
                device_model_id=models[b % N_MODELS].pk,
                code=f"{TAG}-{b + 1:05d}",
                produced_on=(T_START + dt.timedelta(days=3 * b)).date(),
            )
            for b in range(batch_from, batch_to)
        ]
    )
    devices = ins[Device].insert(
        [
            Device(
                device_model_id=batch.device_model_id,
                batch_id=batch.pk,
                serial=f"{SERIAL}{b * per_batch + k + 1:07d}",
            )
            for b, batch in zip(range(batch_from, batch_to), batches, strict=True)
            for k in range(per_batch)
        ]
    )
    device_ids = np.array([d.pk for d in devices])
    fixed["new_devices"] = device_ids.tolist()
    del devices
    n_dev = device_ids.size
    # 5 % of the devices are never tested (pending); every other one gets a first run, the rest
    # of the runs are retests spread at random.
    tested = np.flatnonzero(rng.random(n_dev) >= 0.05)
    which = np.concatenate([tested, rng.choice(tested, size=max(runs - tested.size, 0))])
    which.sort(kind="stable")
    runs = which.size
    batch_idx = which // per_batch + batch_from
    model_idx = batch_idx % N_MODELS
    profile_idx = np.where(
        rng.random(runs) < 0.85, batch_idx % N_PROFILES, rng.integers(0, N_PROFILES, runs)
    )
    bench_idx = rng.integers(0, N_BENCHES, runs)
    bias = np.where(bench_idx == N_BENCHES - 1, 1.12, 1.0)  # one bench reads 12 % high
    drift = 1.0 + 0.08 * np.sin(batch_idx / 9.0)  # the line drifts slowly batch to batch
    sigma = np.asarray(MODEL_SIGMA)[model_idx] * drift * bias * rng.lognormal(0, 0.18, runs)
    mean = rng.normal(0, 0.15, runs) * np.asarray(MODEL_SIGMA)[model_idx]
    u = rng.random(runs)
    status = np.select([u < 0.02, u < 0.035, u < 0.045], ["failed", "queued", "running"], "done")
    deterministic = rng.random(runs) < 0.03
    motion_valid = rng.random(runs) >= 0.02
    day = rng.uniform(0, 21, runs)
    fr = rng.dirichlet((1.0, 6.0, 1.0), runs)
    latest = {}  # device index → (run id, run index) of its last done spectral run
    for lo in range(0, runs, CHUNK):  # chunks of rows to insert, not statistics
        idx = range(lo, min(lo + CHUNK, runs))
        done = [bool(status[i] == "done" and not deterministic[i]) for i in idx]
        run_objs = ins[BenchRun].insert(
            [
                BenchRun(
                    device_id=int(device_ids[which[i]]),
                    bench_id=benches[bench_idx[i]].pk,
                    profile_id=profiles[profile_idx[i]].pk,
                    method="deterministic" if deterministic[i] else "spectral",
                    operator_id=ops[i % N_OPERATORS].pk,
                    # Test time: the batch's production day plus up to three weeks, in device order.
                    tested_at=T_START
                    + dt.timedelta(days=3 * int(batch_idx[i]) + float(day[i]), minutes=i % 100_000),
                    status=str(status[i]),
                    motion_valid=bool(motion_valid[i]) if status[i] == "done" else None,
                    bench_in_calibration=True,
                    sigma_deg=float(sigma[i]) if ok else None,
                    mean_deg=float(mean[i]) if ok else None,
                )
                for i, ok in zip(idx, done, strict=True)
            ]
        )
        results = []
        for i, r, ok in zip(idx, run_objs, done, strict=True):
            if not ok:
                continue
            latest[int(which[i])] = (r.pk, i)
            d, m, z = (float(v) for v in fr[i])
            results.append(
                AnalysisResult(
                    run_id=r.pk,
                    analysis_version=TAG,
                    params={},
                    sigma_deg=r.sigma_deg,
                    mean_deg=r.mean_deg,
                    rms_deg=float(np.hypot(r.sigma_deg, r.mean_deg)),
                    sigma_time_deg=r.sigma_deg,
                    sigma_ci_low_deg=r.sigma_deg * 0.85,
                    sigma_ci_high_deg=r.sigma_deg * 1.2,
                    dof=38,
                    n=90_000,
                    fs_hz=100,
                    duration_s=900,
                    content_sha256="0" * 64,
                    summary={
                        "sigma_deg": r.sigma_deg,
                        "mean_deg": r.mean_deg,
                        "bands": {
                            "drift": {"fraction": d},
                            "motion": {"fraction": m},
                            "noise": {"fraction": z},
                        },
                        "findings": [
                            f"Error variance split: {d:.0%} low-frequency drift, "
                            f"{m:.0%} motion band, {z:.0%} high-frequency noise."
                        ],
                    },
                )
            )
        ins[AnalysisResult].insert(results)
    # A certificate on the latest done run of a third of the tested devices.
    certs = []
    now = timezone.now()
    for dev, (run_id, i) in latest.items():
        if int(device_ids[dev]) % 3:
            continue
        cert_seq += 1
        t = fixed["tolerances"][(models[model_idx[i]].pk, profiles[profile_idx[i]].pk)]
        ok = float(sigma[i]) * t.sigma_factor <= t.sigma_limit_deg
        certs.append(
            Certificate(
                run_id=run_id,
                tolerance_id=t.pk,
                state="issued",
                number=f"BS-{cert_seq:07d}",
                year=1999,
                seq=cert_seq,
                verdict="pass" if ok else "fail",
                prepared_by_id=fixed["ops"][0].pk,
                signed_at=now,
                issued_at=now,
                pdf_sha256="a" * 64,
                signature_hash="b" * 64,
            )
        )
    for lo in range(0, len(certs), CHUNK):
        ins[Certificate].insert(certs[lo : lo + CHUNK])
    return cert_seq


def _seed(fixed, rng, size: Size, *, part: slice, cert_seq: int) -> int:
    """One slice of the batches (and the same share of the runs) in one transaction."""
    b0, b1 = part.start, part.stop
    runs = round(size.runs * (b1 - b0) / size.batches)
    with transaction.atomic():
        fixed["inserters"] = {m: _Inserter(m) for m in _INSERTED}
        seq = _seed_part(fixed, rng, size, batch_from=b0, batch_to=b1, runs=runs, cert_seq=cert_seq)
        for i in fixed["inserters"].values():
            i.close()
        # The INSERTs bypass the signals that keep the statistics' CountingRun and RunTally
        # rows: recompute them for the devices just seeded (and their batches), as the signals
        # would have.
        ids = fixed["new_devices"]
        for lo in range(0, len(ids), 5000):
            refresh_devices(ids[lo : lo + 5000])
    return seq


# --------------------------------------------------------------------------------------------
# measuring


def _p95(times: list[float]) -> float:
    times = sorted(times)
    return times[min(len(times) - 1, int(np.ceil(0.95 * len(times))) - 1)]


def _report(label: str, client, n: int, fixed) -> dict:
    """Median and p95 of each page (and of ``selectors.dashboard()`` alone), the pages timed
    in interleaved rounds — one request of each per round — so a burst of load on a shared
    machine spreads over all of them; then each page's query count."""
    model, profile = fixed["models"][0], fixed["profiles"][0]
    batch = ProductionBatch.objects.filter(code__startswith=TAG).order_by("-produced_on").first()
    pages = {
        "dashboard": "/stats/",
        "dashboard (model+profile)": f"/stats/?device_model={model.pk}&profile={profile.pk}",
        "batch page": f"/stats/batches/{batch.pk}/",
    }
    selector_filters = {
        "selectors.dashboard()": StatsFilter(),
        "selectors.dashboard(m+p)": StatsFilter(device_model=model.pk, profile=profile.pk),
    }
    runs = BenchRun.objects.count()
    devices = Device.objects.count()
    print(
        f"\n{label}: {devices} devices, {runs} runs in the database "
        f"({connection.vendor}, {n} interleaved rounds)"
    )
    for url in pages.values():  # warm caches, templates, connection
        client.get(url)
    times: dict[str, list[float]] = {k: [] for k in (*pages, *selector_filters)}
    for _ in range(n):
        for name, url in pages.items():
            t0 = time.perf_counter()
            resp = client.get(url)
            times[name].append(time.perf_counter() - t0)
            if resp.status_code != 200:
                raise SystemExit(f"{url}: HTTP {resp.status_code}")
        for name, f in selector_filters.items():
            t0 = time.perf_counter()
            selectors.dashboard(f)
            times[name].append(time.perf_counter() - t0)
    out = {}
    for name, url in pages.items():
        with CaptureQueriesContext(connection) as q:
            client.get(url)
        out[name] = len(q.captured_queries)
    for name, f in selector_filters.items():
        with CaptureQueriesContext(connection) as q:
            selectors.dashboard(f)
        out[name] = len(q.captured_queries)
    print(f"  {'page':<28}{'median ms':>10}{'p95 ms':>10}{'queries':>9}")
    for name, t in times.items():
        print(
            f"  {name:<28}{statistics.median(t) * 1e3:>10.1f}{_p95(t) * 1e3:>10.1f}{out[name]:>9}"
        )
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--requests",
        type=int,
        default=None,
        help="interleaved rounds, one request per page each (default 30; 3 with --quick)",
    )
    ap.add_argument(
        "--scale",
        type=float,
        default=None,
        help="multiply the 10 000 devices / 50 000 runs (default 1; 0.1 with --quick)",
    )
    ap.add_argument("--devices", type=int, default=None, help="devices (overrides --scale)")
    ap.add_argument("--runs", type=int, default=None, help="runs (overrides --scale)")
    ap.add_argument(
        "--quick",
        action="store_true",
        help="smoke run: a tenth of the data, 3 requests; checks the pages answer "
        "and the query count, times nothing",
    )
    ap.add_argument(
        "--reuse",
        action="store_true",
        help="measure the rows an earlier run seeded (no seeding, one size)",
    )
    ap.add_argument("--seed", type=int, default=20250303)
    args = ap.parse_args(argv)
    scale = args.scale if args.scale is not None else (0.1 if args.quick else 1.0)
    n_requests = args.requests if args.requests is not None else (3 if args.quick else 30)
    size = Size.scaled(scale, args.devices, args.runs)

    call_command("migrate", interactive=False, verbosity=0)
    present = Device.objects.filter(serial__startswith=SERIAL).count()
    client = Client()
    if args.reuse:
        if present != size.devices:
            raise SystemExit(f"--reuse: {present} seeded devices found, {size.devices} expected")
        fixed = _load_fixed()
        client.force_login(fixed["manager"])
        _report("seeded data reused", client, n_requests, fixed)
        return 0
    if present:
        db = connection.settings_dict["NAME"]
        raise SystemExit(
            f"{db} already holds the benchmark's rows, and issued certificates can never be "
            "deleted (certificates' database guard): measure them with --reuse, or start from "
            f"an empty database (dropdb {db}; createdb {db})."
        )
    rng = np.random.default_rng(args.seed)
    print(
        f"seeding {size.devices} devices in {size.batches} batches, {size.runs} runs: "
        "a tenth, then the rest"
    )
    t0 = time.perf_counter()
    with transaction.atomic():
        fixed = _fixed_rows()
    tenth = size.batches // 10
    seq = _seed(fixed, rng, size, part=slice(0, tenth), cert_seq=0)
    print(f"seeded a tenth in {time.perf_counter() - t0:.1f} s")
    _analyze()
    client.force_login(fixed["manager"])
    small = _report("a tenth of the data", client, n_requests, fixed)
    t0 = time.perf_counter()
    _seed(fixed, rng, size, part=slice(tenth, size.batches), cert_seq=seq)
    print(f"seeded the rest in {time.perf_counter() - t0:.1f} s")
    _analyze()
    full = _report("all the data", client, n_requests, fixed)
    same = all(small[k] == full[k] for k in small)
    print(
        f"\nquery counts {'identical' if same else 'DIFFER'} at both sizes: "
        + ", ".join(f"{k} {small[k]}→{full[k]}" for k in small)
    )
    return 0 if same else 1


def _analyze():
    # Fresh planner statistics and visibility map after a bulk load, as autovacuum would give
    # a live database.
    if connection.vendor == "postgresql":
        with connection.cursor() as cur:
            cur.execute("VACUUM ANALYZE")


def _load_fixed():
    return {
        "manager": User.objects.get(username=f"{TAG}-manager"),
        "models": list(DeviceModel.objects.filter(manufacturer=TAG).order_by("name")),
        "profiles": list(SeaStateProfile.objects.filter(family__startswith=TAG).order_by("family")),
    }


if __name__ == "__main__":
    raise SystemExit(main())
