"""The sequential rule on a live run: fixed at the start (design and fingerprint stored before
any sample), fed chunk by chunk, certain when ``analysis.sequential`` says so, the same as the
offline decision on the same samples, and recorded with ``run.verdict_certain``."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from django.core.exceptions import ValidationError

from analysis import readers, simulate
from analysis.prepare import load_pair
from analysis.sequential import decide_sequentially
from dynerr_web.core import roles
from dynerr_web.lab.seastates.services import analysis_program
from dynerr_web.testing.benchruns.live import services
from dynerr_web.testing.benchruns.live.models import LiveRun
from dynerr_web.testing.benchruns.live.state import LiveMonitor
from dynerr_web.testing.benchruns.live.views import state_payload
from tests.web import factories as F

pytestmark = pytest.mark.django_db

#: The planned run: fifteen periods of a 60 s program (the motion check needs one, the
#: certificate's resolution of the band's 0.05 Hz edge about 370 s).
RUN_S = 900.0


@pytest.fixture
def program():
    return F.make_program(duration_s=60.0)


@pytest.fixture
def qa():
    return F.make_user(role=roles.QA_OPERATOR)


def _chunks(program, n_chunks: int):
    device = simulate.make_device("inclinometer")
    sim = simulate.simulate_run(
        analysis_program(program), device, fs=20.0, seed=11, duration_s=RUN_S
    )
    data = F.simulated_csv(sim).read()
    cuts = np.linspace(0, len(data), n_chunks + 1).astype(int)
    return data, [data[a:b] for a, b in itertools.pairwise(cuts)], sim


def _open(program, qa, **decision):
    return services.live_run_start(
        device=F.make_device(),
        bench=program.bench,
        operator=qa,
        program=program,
        decision={"duration_s": RUN_S, **decision} if decision else None,
    )


def _offline(path, live: LiveRun, program):
    """The same samples decided by ``analysis.sequential`` alone, on the stored design's terms."""
    d = live.decision
    pair = load_pair(readers.read_log(path))
    profile = program.profile
    return decide_sequentially(
        pair.x,
        pair.y,
        pair.fs,
        k=d["k"],
        sigma_limit=d["sigma_limit_deg"],
        mean_limit=d["mean_limit_deg"],
        rule=d["rule"],
        looks=tuple(d["design"]["looks_s"]),
        min_duration_s=d["design"]["min_duration_s"],
        min_dof=d["design"]["min_dof"],
        evaluate_options={"motion_band": (profile.band_lo_hz, profile.band_hi_hz)},
    )


def test_the_design_is_fixed_when_the_run_opens(program, qa):
    live = _open(program, qa, sigma_limit_deg=1.0)
    d = live.decision
    assert d["sigma_limit_deg"] == 1.0 and d["k"] == 2.0 and d["rule"] == "guarded"
    assert d["duration_s"] == RUN_S
    assert len(d["fingerprint"]) == 64
    looks = d["design"]["looks_s"]
    assert looks[-1] == pytest.approx(RUN_S) and looks == sorted(looks)
    # never before a fifth of the run, nor before the motion check (one program period)
    assert d["design"]["min_duration_s"] >= max(0.2 * RUN_S, program.duration_s) - 1e-9
    # and not before the record resolves the band the certificate assesses (BT: b·T const)
    assert d["design"]["min_duration_s"] > 300.0


def test_a_stopping_rule_that_cannot_be_fixed_is_refused_and_opens_nothing(program, qa):
    before = LiveRun.objects.count()
    with pytest.raises(ValidationError) as err:
        _open(program, qa, sigma_limit_deg=-1.0)
    assert err.value.error_list[0].code == "decision_invalid"
    assert LiveRun.objects.count() == before


def test_without_a_tolerance_the_run_goes_its_full_length(program, qa):
    live = _open(program, qa)
    _data, chunks, _sim = _chunks(program, 4)
    for seq, chunk in enumerate(chunks):
        services.live_chunk_append(live=live, seq=seq, data=chunk)
    seq_state = LiveMonitor(LiveRun.objects.get(pk=live.pk)).state().sequential
    assert seq_state["verdict"] == "continue" and seq_state["reason"] == "no_tolerance"


def test_a_device_well_inside_its_tolerance_is_certain_early_as_offline(
    program, qa, media_root, django_capture_on_commit_callbacks, client
):
    data, chunks, sim = _chunks(program, 10)
    # the limit on 2σ is 8 × the simulated device's σ: certain at the first look allowed
    live = _open(program, qa, sigma_limit_deg=8 * sim.sigma_analytic)
    monitor = LiveMonitor(LiveRun.objects.get(pk=live.pk))
    states = []
    with django_capture_on_commit_callbacks(execute=True):
        for seq, chunk in enumerate(chunks):
            services.live_chunk_append(live=live, seq=seq, data=chunk)
            states.append(monitor.state())
            body_live = LiveRun.objects.get(pk=live.pk)
            if states[-1].sequential["certain"] and not body_live.verdict:
                state_payload(body_live)  # the page's poll records the verdict
    verdicts = [s.sequential["verdict"] for s in states]
    first = verdicts.index("pass")  # it became certain ...
    assert first < len(chunks) - 1  # ... before the program ended
    assert set(verdicts[first:]) == {"pass"}  # and stays so
    live.refresh_from_db()
    assert live.verdict == "pass" and live.verdict_at is not None
    look = live.sequential
    assert look["state"] == "pass" and look["t_s"] <= 0.5 * RUN_S
    # the offline decision on the whole stored log stops at the same look, same verdict
    path = media_root / "offline.csv"
    path.write_bytes(data)
    offline = _offline(path, live, program)
    assert offline.verdict == "pass"
    assert offline.stop_s == pytest.approx(look["t_s"])
    assert offline.design.fingerprint == live.decision["fingerprint"]
    # stopped, its page states the rule fixed at the start and where it became certain
    services.live_run_stop(live=live, user=qa, reason="verdict certain")
    client.force_login(F.make_user(role=roles.MANAGER))
    page = client.get(f"/runs/live/{live.pk}/").content.decode()
    assert "Stopping rule, fixed when the run was opened" in page
    assert f"pass — certain at {round(look['t_s'])} s" in page
    assert live.decision["fingerprint"][:16] in page and "verdict certain" in page


def test_a_device_far_over_its_tolerance_is_certain_to_fail(program, qa):
    _data, chunks, sim = _chunks(program, 10)
    live = _open(program, qa, sigma_limit_deg=0.25 * sim.sigma_analytic)
    monitor = LiveMonitor(LiveRun.objects.get(pk=live.pk))
    verdicts = []
    for seq, chunk in enumerate(chunks):
        services.live_chunk_append(live=live, seq=seq, data=chunk)
        verdicts.append(monitor.state().sequential["verdict"])
    assert "fail" in verdicts[:-1] and "pass" not in verdicts


def test_a_design_changed_after_the_start_is_not_used(program, qa):
    _data, chunks, sim = _chunks(program, 3)
    live = _open(program, qa, sigma_limit_deg=8 * sim.sigma_analytic)
    d = dict(live.decision)
    d["design"] = {**d["design"], "alpha": 0.2}  # a looser rule slipped in later
    LiveRun.objects.filter(pk=live.pk).update(decision=d)
    for seq, chunk in enumerate(chunks):
        services.live_chunk_append(live=live, seq=seq, data=chunk)
    seq_state = LiveMonitor(LiveRun.objects.get(pk=live.pk)).state().sequential
    assert seq_state["verdict"] == "continue" and seq_state["reason"] == "sequential_error"
    assert "fingerprint" in seq_state["text"]


def test_the_api_fixes_the_stopping_rule_when_it_opens_the_run(program, qa):
    from rest_framework.test import APIClient

    api = APIClient()
    api.force_authenticate(qa)
    device = F.make_device()
    body = {
        "device": device.serial,
        "bench": program.bench.code,
        "program": program.code,
        "sigma_limit_deg": 1.0,
        "duration_s": RUN_S,
    }
    opened = api.post("/api/v1/live-runs/", body, format="json")
    assert opened.status_code == 201, opened.content
    decision = opened.json()["decision"]
    assert decision["sigma_limit_deg"] == 1.0 and decision["duration_s"] == RUN_S
    assert LiveRun.objects.get(pk=opened.json()["id"]).decision == decision
    before = LiveRun.objects.count()
    bad = api.post("/api/v1/live-runs/", {**body, "sigma_limit_deg": 0.0}, format="json")
    assert bad.status_code == 400
    assert "decision_invalid" in bad.content.decode()
    assert LiveRun.objects.count() == before
