"""The certificate of a run streamed live with a tolerance states its stopping rule: the
design fixed when the run was opened (looks, α, fingerprint), where it stopped and on whose
stop; a run uploaded as a file stores no such key (its record hash is as before)."""

from __future__ import annotations

import io
import itertools

import numpy as np
import pytest
from pypdf import PdfReader

from analysis import simulate
from dynerr_web.certification import services as cert_services
from dynerr_web.certification.models import DecisionRule
from dynerr_web.core import roles
from dynerr_web.lab.seastates.services import analysis_program
from dynerr_web.testing.benchruns import services as run_services
from dynerr_web.testing.benchruns.live import services as live_services
from dynerr_web.testing.benchruns.live.models import LiveRun
from dynerr_web.testing.benchruns.live.views import state_payload
from tests.web import factories as F

from .factories import make_issued, make_tolerance

pytestmark = pytest.mark.django_db

RUN_S = 900.0


def _stopped_live_run(media_root):
    qa = F.make_user(role=roles.QA_OPERATOR)
    program = F.make_program(duration_s=60.0)
    sim = simulate.simulate_run(
        analysis_program(program),
        simulate.make_device("inclinometer"),
        fs=20.0,
        seed=11,
        duration_s=RUN_S,
    )
    limit = 8 * sim.sigma_analytic
    device = F.make_device()
    # the tolerance (and its decision rule) is chosen before the run
    tolerance = make_tolerance(
        device_model=device.device_model,
        profile=program.profile,
        sigma_limit_deg=limit,
        decision_rule=DecisionRule.GUARDED,
    )
    live = live_services.live_run_start(
        device=device,
        bench=program.bench,
        operator=qa,
        program=program,
        decision={"sigma_limit_deg": limit, "duration_s": RUN_S},
    )
    data = F.simulated_csv(sim).read()
    cuts = np.linspace(0, len(data), 11).astype(int)
    for seq, (a, b) in enumerate(itertools.pairwise(cuts)):
        live_services.live_chunk_append(live=live, seq=seq, data=data[a:b])
        body = state_payload(LiveRun.objects.get(pk=live.pk))
        if body.get("verdict"):
            break
    live.refresh_from_db()
    assert live.verdict == "pass"
    live = live_services.live_run_stop(live=live, user=qa, reason="verdict certain")
    run_services.bench_run_analyse(run_id=live.run_id)
    live.refresh_from_db()
    return live, tolerance


def _text(cert) -> str:
    with cert.pdf.open("rb") as fh:
        return "\n".join(p.extract_text() for p in PdfReader(io.BytesIO(fh.read())).pages)


def test_the_certificate_of_a_stopped_live_run_states_its_stopping_rule(media_root):
    live, tolerance = _stopped_live_run(media_root)
    run = live.run
    cert = make_issued(
        draft=cert_services.certificate_prepare(
            run=run, tolerance=tolerance, prepared_by=F.make_user(role=roles.QA_OPERATOR)
        )
    )
    seq = cert.figures["sequential"]
    assert seq["fingerprint"] == live.decision["fingerprint"]
    assert seq["looks_s"] == live.decision["design"]["looks_s"]
    assert seq["state"] == "pass" and seq["stop_s"] == live.sequential["t_s"]
    assert seq["alpha_spent"] == live.sequential["alpha_spent"] <= seq["alpha"]
    assert seq["fixed_at"] and seq["stop_reason"] == "verdict certain"
    # the stored log ends where the run stopped, before the planned duration
    assert run.result.duration_s < RUN_S
    text = _text(cert)
    assert "Stopping rule" in text and "fixed when the run was opened" in text
    assert seq["fingerprint"][:16] in text.replace("\n", "")
    assert "certain at" in text


def test_an_uploaded_runs_certificate_stores_no_stopping_rule():
    cert = make_issued(sigma_limit_deg=1.0)
    assert "sequential" not in cert.figures
    assert "Stopping rule" not in _text(cert)
