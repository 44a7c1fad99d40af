"""The demo's live run (``manage.py demo_data``): a 5-minute roll program played three times
(15 minutes planned), streamed chunk by chunk through the live services, opened with the
inclinometer's tolerance (so its sequential design is fixed before the first sample), stopped
by the bench controller once the verdict is certain (or at the planned end), then analysed
like an upload. A program of one 15-minute period could not stop early: its motion check
needs the whole period. Idempotent: a device that already has a live run is left alone."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from analysis import simulate
from dynerr_web.certification.models import Tolerance
from dynerr_web.lab.seastates.models import BenchProgram
from dynerr_web.lab.seastates.services import analysis_program, program_create
from dynerr_web.registry.models import Device
from dynerr_web.testing.benchruns.live import services as live
from dynerr_web.testing.benchruns.live.models import LiveRun
from dynerr_web.testing.benchruns.live.state import watch
from dynerr_web.testing.benchruns.services import bench_run_analyse

__all__ = ["demo_live_run"]

#: Chunks the demo stream is cut into (18 s each).
CHUNKS = 50
#: The program's period and the planned run, s.
PERIOD_S, PLANNED_S = 300.0, 900.0


def demo_live_run(*, device: Device, like: BenchProgram, operator, lead, folder: Path, fs: float):
    """Stream one simulated run of `device` live on a 5-minute program of `like`'s profile
    and bench; returns the LiveRun."""
    done = LiveRun.objects.filter(device=device).first()
    if done is not None:
        return done
    code = "demo-roll-live-2030"
    program = BenchProgram.objects.filter(code=code).first() or program_create(
        profile=like.profile,
        bench=like.bench,
        seed=2030,
        duration_s=PERIOD_S,
        on_exceed="scale",
        user=lead,
        code=code,
        notes="demo program, 5 minutes, played three times in the live run",
    )
    tol = Tolerance.objects.filter(
        device_model=device.device_model, profile=program.profile
    ).first()
    decision = (
        {
            "sigma_limit_deg": tol.sigma_limit_deg,
            "k": tol.sigma_factor,
            "mean_limit_deg": tol.mean_limit_deg,
            "duration_s": PLANNED_S,
        }
        if tol is not None and tol.sigma_limit_deg
        else None
    )
    run = live.live_run_start(
        device=device, bench=program.bench, operator=operator, program=program, decision=decision
    )
    sim = simulate.simulate_run(
        analysis_program(program),
        simulate.make_device("inclinometer"),
        fs=fs,
        seed=4242,
        duration_s=PLANNED_S,
    )
    data = simulate.write_csv(sim, folder / f"{device.serial}_live.csv").read_bytes()
    cuts = np.linspace(0, len(data), CHUNKS + 1).astype(int)
    reason = "the program ended"
    for seq, (a, b) in enumerate(itertools.pairwise(cuts)):
        live.live_chunk_append(live=run, seq=seq, data=data[a:b], user=operator)
        watch(LiveRun.objects.get(pk=run.pk))
        if LiveRun.objects.get(pk=run.pk).verdict:
            reason = "the verdict is certain (run.verdict_certain)"
            break
    run = live.live_run_stop(live=run, user=operator, reason=reason)
    if run.run_id:
        bench_run_analyse(run_id=run.run_id)
    return run
